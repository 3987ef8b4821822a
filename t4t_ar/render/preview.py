"""Preview sheets: one frame's overlay as seen with normal vision, protan, deutan and tritan vision, and on an
optical see-through display, side by side, each with the contrast of the glass edge hardest to see in it."""

from __future__ import annotations

from collections.abc import Mapping

import cv2
import numpy as np

from t4t_ar.render.contrast import DEFICIENCIES, boundary_contrast, simulate_cvd
from t4t_ar.render.overlay import OverlayRenderer
from t4t_ar.render.palette import Palette
from t4t_ar.render.palette_check import GLASS_STUFF

TITLE_HEIGHT = 28
PANEL_WIDTH = 480


def preview_sheet(rgb: np.ndarray, labels: Mapping[str, np.ndarray], palette: Palette,
                  depth: np.ndarray | None = None) -> np.ndarray:
    """A row of five panels (uint8 RGB): normal vision, protan, deutan, tritan (video) and optical see-through."""
    renderer = OverlayRenderer(palette, "video")
    video = renderer.render(rgb, labels, depth)
    optical_renderer = OverlayRenderer(palette, "optical")
    light = optical_renderer.render(rgb, labels, depth)
    region = renderer.regions(labels)
    panels = [(video, "normal vision (video see-through)", weakest_glass_edge(video, video, region, renderer))]
    for deficiency in DEFICIENCIES:
        seen = simulate_cvd(video, deficiency).astype(np.uint8)
        panels.append((seen, f"{deficiency} (severity 1)", weakest_glass_edge(seen, seen, region, renderer)))
    optical = optical_renderer.seen(rgb, labels, depth)
    panels.append((optical, "optical see-through",
                   weakest_glass_edge(light, rgb, region, optical_renderer, display="optical")))
    row = np.hstack([_titled(picture, title, readout) for picture, title, readout in panels])
    header = np.zeros((TITLE_HEIGHT, row.shape[1], 3), np.uint8)
    cv2.putText(header, f"palette {palette.name}: {palette.description}", (8, 20), cv2.FONT_HERSHEY_SIMPLEX, 0.6,
                (255, 255, 255), 1, cv2.LINE_AA)
    return np.vstack([header, row])


def weakest_glass_edge(shown: np.ndarray, surround: np.ndarray, region: np.ndarray, renderer: OverlayRenderer,
                       display: str = "video") -> str:
    """"glass door 5.2:1" for the glass class whose edge in this frame is hardest to see (5th percentile)."""
    names = renderer.tables.names
    results = {}
    for name in GLASS_STUFF:
        mask = region == names.index(name)
        if mask.sum() <= 50:
            continue
        reach = int(renderer.tables.casing_px[names.index(name)]) if display == "video" else 0
        if reach:  # the overlay reaches past the region by its outer casing: judge that against the scene
            # (the casing's extent: its first ring touches the region side-on, then `reach - 1` more any way)
            grown = cv2.dilate(mask.view(np.uint8), cv2.getStructuringElement(cv2.MORPH_CROSS, (3, 3)))
            mask = cv2.dilate(grown, np.ones((2 * reach - 1,) * 2, np.uint8)).astype(bool)
        results[name] = boundary_contrast(shown, surround, mask, display=display)
    results = {name: value for name, value in results.items() if np.isfinite(value)}
    if not results:
        return "no glass in view"
    name = min(results, key=results.__getitem__)
    return f"weakest glass edge: {name} {results[name]:.1f}:1"


def _titled(picture: np.ndarray, title: str, readout: str) -> np.ndarray:
    height = round(picture.shape[0] * PANEL_WIDTH / picture.shape[1])
    scaled = cv2.resize(picture, (PANEL_WIDTH, height), interpolation=cv2.INTER_AREA)
    band = np.zeros((TITLE_HEIGHT, PANEL_WIDTH, 3), np.uint8)
    cv2.putText(band, title, (8, 20), cv2.FONT_HERSHEY_SIMPLEX, 0.55, (255, 255, 0), 1, cv2.LINE_AA)
    footer = np.zeros((TITLE_HEIGHT, PANEL_WIDTH, 3), np.uint8)
    cv2.putText(footer, readout, (8, 20), cv2.FONT_HERSHEY_SIMPLEX, 0.5, (255, 255, 255), 1, cv2.LINE_AA)
    return np.vstack([band, scaled, footer])
