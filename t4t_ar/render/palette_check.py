"""Judging a palette: contrast of every highlighted class on indoor backgrounds, and glass classes told apart.

A class's contrast against a background is that of the most visible of the tones it draws there: the fill as
blended onto the background, the hatching and outline in the class colour, the outline's casing, and (when the
palette dims the rest) the undimmed region itself; the eye finds the region by whichever stands out. The
background is seen dimmed on video when the palette dims, and through the visor on optical see-through, where
a casing, being dark, adds no light and counts for nothing.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from itertools import combinations

import numpy as np
from numpy.typing import ArrayLike

from t4t_ar.render.contrast import (
    DEFICIENCIES,
    DISPLAY_MODELS,
    OPTICAL_DISPLAY_GAIN,
    OPTICAL_TRANSMISSION,
    contrast_of_luminances,
    delta_e_2000,
    relative_luminance,
    video_blend,
)
from t4t_ar.render.palette import ClassStyle, Palette

BACKGROUNDS: dict[str, tuple[int, int, int]] = {
    "white wall": (240, 240, 235),
    "beige wall": (215, 200, 175),
    "daylight window": (235, 242, 250),
    "light wood": (190, 150, 100),
    "grey floor": (128, 128, 128),
    "red brick": (150, 70, 55),
    "green plant": (60, 110, 50),
    "blue carpet": (70, 85, 120),
    "dark wood": (80, 52, 35),
    "dark corridor": (35, 35, 40),
}
"""The fixed indoor surfaces (sRGB) every highlighted class is judged against."""
MIN_CONTRAST = {"video": 4.5, "optical": 3.0}
"""WCAG 2.x's 4.5:1 for video see-through; 3:1 (WCAG's figure for large shapes) for additive displays."""
GLASS_STUFF: tuple[str, ...] = ("window", "glass door", "glass wall")
MIN_DELTA_E = 20.0
"""CIEDE2000 the three glass classes must keep between one another under every colour-vision deficiency."""
VISIONS: tuple[str, ...] = ("normal", *DEFICIENCIES)


@dataclass(frozen=True)
class DisplayReport:
    """One display model: each highlighted class's weakest contrast and where."""

    display: str
    classes: dict[str, tuple[float, str]]
    threshold: float

    @property
    def min_contrast(self) -> float:
        """The weakest contrast of any highlighted class."""
        return min((value for value, _ in self.classes.values()), default=float("nan"))

    @property
    def passed(self) -> bool:
        """Every highlighted class reaches the threshold on every background."""
        return bool(self.classes) and self.min_contrast >= self.threshold

    def as_dict(self) -> dict:
        """Plain values, for JSON."""
        return {
            "min_contrast": round(self.min_contrast, 3), "threshold": self.threshold, "pass": self.passed,
            "classes": {name: {"contrast": round(value, 3), "background": where}
                        for name, (value, where) in self.classes.items()},
        }


@dataclass(frozen=True)
class PaletteReport:
    """A palette judged on the display models asked for, and its glass classes' distinctness."""

    palette: Palette
    displays: dict[str, DisplayReport]
    judged: tuple[str, ...]
    delta_e: dict[str, float]
    problems: list[str] = field(default_factory=list)

    @property
    def min_contrast(self) -> float:
        """The weakest contrast over the judged display models."""
        return min(self.displays[d].min_contrast for d in self.judged)

    @property
    def min_delta_e(self) -> float:
        """The smallest CIEDE2000 between two glass classes under any vision."""
        return min(self.delta_e.values())

    @property
    def passed(self) -> bool:
        """Contrast met on every judged display and the glass classes told apart under every deficiency."""
        return (not self.problems and all(self.displays[d].passed for d in self.judged)
                and self.min_delta_e >= MIN_DELTA_E)

    def as_dict(self) -> dict:
        """Plain values, for JSON: at least pass, min_contrast, min_delta_e."""
        return {
            "name": self.palette.name, "path": str(self.palette.path) if self.palette.path else None,
            "display": self.palette.display, "judged_on": list(self.judged), "pass": self.passed,
            "min_contrast": round(self.min_contrast, 3), "min_delta_e": round(self.min_delta_e, 2),
            "delta_e": {vision: round(value, 2) for vision, value in self.delta_e.items()},
            "displays": {name: report.as_dict() for name, report in self.displays.items()},
            "problems": self.problems,
        }


def class_contrast(style: ClassStyle, background: tuple[int, int, int], display: str, dimming: float = 0.0) -> float:
    """The contrast one class reaches on one background (the most visible of its tones)."""
    under = np.asarray(background, float)
    if display == "optical":
        seen = OPTICAL_TRANSMISSION * relative_luminance(under)
        lights = []
        if style.fills:
            lights.append(style.opacity)
        if style.outlines or style.hatches:
            lights.append(1.0)
        added = [OPTICAL_DISPLAY_GAIN * share * relative_luminance(style.colour) for share in lights]
        return float(max((contrast_of_luminances(seen + light, seen) for light in added), default=1.0))
    seen = relative_luminance(under * (1.0 - dimming))
    tones: list[ArrayLike] = []
    if style.fills:
        tones.append(video_blend(under, style.colour, style.opacity))
    if style.outlines or style.hatches:
        tones.append(style.colour)
    if style.outlines and style.casing is not None:
        tones.append(style.casing)
    if dimming > 0:
        tones.append(under)
    return float(max((contrast_of_luminances(relative_luminance(tone), seen) for tone in tones), default=1.0))


def display_report(palette: Palette, display: str) -> DisplayReport:
    """Each highlighted class's weakest contrast over BACKGROUNDS on one display model."""
    classes = {}
    for name in palette.highlighted:
        style = palette.classes[name]
        values = {where: class_contrast(style, colour, display, palette.dimming)
                  for where, colour in BACKGROUNDS.items()}
        worst = min(values, key=values.__getitem__)
        classes[name] = (values[worst], worst)
    return DisplayReport(display, classes, MIN_CONTRAST[display])


def glass_delta_e(palette: Palette) -> dict[str, float]:
    """The smallest CIEDE2000 between window, glass door and glass wall, under normal vision and each deficiency."""
    colours = [palette.classes[name].colour for name in GLASS_STUFF]
    result = {}
    for vision in VISIONS:
        deficiency = None if vision == "normal" else vision
        result[vision] = float(min(delta_e_2000(a, b, deficiency) for a, b in combinations(colours, 2)))
    return result


def check_palette(palette: Palette, displays: str = "own") -> PaletteReport:
    """A palette's report; `displays` says what decides pass: "own" (its display model), "all", or one model."""
    judged = (palette.display,) if displays == "own" else DISPLAY_MODELS if displays == "all" else (displays,)
    problems = [f"{name} is not highlighted" for name in GLASS_STUFF if not palette.classes[name].show]
    reports = {display: display_report(palette, display) for display in DISPLAY_MODELS}
    return PaletteReport(palette, reports, tuple(judged), glass_delta_e(palette), problems)


@dataclass(frozen=True)
class FrameReadout:
    """A class's contrast in one frame: against the median colour of what lies under it there."""

    name: str
    share: float
    background: tuple[int, int, int]
    contrast: float
    needed: float

    @property
    def passed(self) -> bool:
        """Whether the contrast reaches what the display needs."""
        return self.contrast >= self.needed


def frame_readouts(palette: Palette, regions: np.ndarray, rgb: np.ndarray, display: str,
                   names: tuple[str, ...], step: int = 4) -> list[FrameReadout]:
    """Per highlighted class present in a frame (largest first), its contrast on `display` against the scene
    under it; `regions` holds the renderer's class id per pixel and `names` the class name of each id. Every
    `step`-th pixel each way is counted, which keeps this fast enough to follow playback."""
    regions, rgb = regions[::step, ::step], rgb[::step, ::step]
    counts = np.bincount(regions.ravel(), minlength=len(names))
    readouts = []
    for region_id in np.flatnonzero(counts[1:]) + 1:
        name = names[region_id]
        under = rgb[regions == region_id]
        red, green, blue = (int(v) for v in np.median(under, axis=0))
        background = (red, green, blue)
        contrast = class_contrast(palette.classes[name], background, display, palette.dimming)
        readouts.append(FrameReadout(name, float(counts[region_id] / regions.size), background, contrast,
                                     MIN_CONTRAST[display]))
    return sorted(readouts, key=lambda readout: -readout.share)
