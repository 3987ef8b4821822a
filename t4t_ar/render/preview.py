"""Preview sheets: one frame's overlay as seen with normal vision, protan, deutan and tritan vision, and on an
optical see-through display, side by side with titles."""

from __future__ import annotations

from collections.abc import Mapping

import cv2
import numpy as np

from t4t_ar.render.contrast import DEFICIENCIES, simulate_cvd
from t4t_ar.render.overlay import OverlayRenderer
from t4t_ar.render.palette import Palette

TITLE_HEIGHT = 28
PANEL_WIDTH = 480


def preview_sheet(rgb: np.ndarray, labels: Mapping[str, np.ndarray], palette: Palette,
                  depth: np.ndarray | None = None) -> np.ndarray:
    """A row of five panels (uint8 RGB): normal vision, protan, deutan, tritan (video) and optical see-through."""
    video = OverlayRenderer(palette, "video").render(rgb, labels, depth)
    optical = OverlayRenderer(palette, "optical").seen(rgb, labels, depth)
    panels = [(video, "normal vision (video see-through)")]
    panels += [(simulate_cvd(video, deficiency).astype(np.uint8), f"{deficiency} (severity 1)")
               for deficiency in DEFICIENCIES]
    panels.append((optical, "optical see-through"))
    row = np.hstack([_titled(picture, title) for picture, title in panels])
    header = np.zeros((TITLE_HEIGHT, row.shape[1], 3), np.uint8)
    cv2.putText(header, f"palette {palette.name}: {palette.description}", (8, 20), cv2.FONT_HERSHEY_SIMPLEX, 0.6,
                (255, 255, 255), 1, cv2.LINE_AA)
    return np.vstack([header, row])


def _titled(picture: np.ndarray, title: str) -> np.ndarray:
    height = round(picture.shape[0] * PANEL_WIDTH / picture.shape[1])
    scaled = cv2.resize(picture, (PANEL_WIDTH, height), interpolation=cv2.INTER_AREA)
    band = np.zeros((TITLE_HEIGHT, PANEL_WIDTH, 3), np.uint8)
    cv2.putText(band, title, (8, 20), cv2.FONT_HERSHEY_SIMPLEX, 0.55, (255, 255, 0), 1, cv2.LINE_AA)
    return np.vstack([band, scaled])
