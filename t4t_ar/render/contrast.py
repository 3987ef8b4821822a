"""Contrast science: WCAG 2.x luminance and contrast, colour-vision deficiency, CIEDE2000, and the two display models.

Colours are sRGB, 0-255 (arrays of shape (..., 3)). The display models say what the wearer sees:
- "video" see-through (a phone or a passthrough headset): the overlay is alpha-blended into the camera image,
  in sRGB values as the renderer does, and `dimming` darkens what is not highlighted;
- "optical" see-through (HoloLens-like): the world is seen through a visor that passes OPTICAL_TRANSMISSION of
  its light and the display adds its own light on top, OPTICAL_DISPLAY_GAIN times as bright as a white indoor
  surface seen without the visor at full drive. Light only adds: black is invisible and nothing can be dimmed.
"""

from __future__ import annotations

import warnings
from typing import Literal

import cv2
import numpy as np
from numpy.typing import ArrayLike

with warnings.catch_warnings():
    warnings.simplefilter("ignore")  # colour-science warns once about optional plotting and SciPy features
    import colour

Deficiency = Literal["protan", "deutan", "tritan"]
DEFICIENCIES: tuple[str, ...] = ("protan", "deutan", "tritan")
DISPLAY_MODELS: tuple[str, ...] = ("video", "optical")
OPTICAL_TRANSMISSION = 0.4
"""Share of the world's light an optical see-through visor passes (HoloLens-class visors are tinted)."""
OPTICAL_DISPLAY_GAIN = 2.0
"""The display's full-white luminance relative to a white indoor surface seen without the visor."""
_MACHADO_NAMES = {"protan": "Protanomaly", "deutan": "Deuteranomaly", "tritan": "Tritanomaly"}


def srgb_to_linear(rgb: ArrayLike) -> np.ndarray:
    """Linear-light values 0-1 of sRGB values 0-255 (the sRGB transfer function)."""
    c = np.asarray(rgb, dtype=np.float64) / 255.0
    return np.where(c <= 0.04045, c / 12.92, ((c + 0.055) / 1.055) ** 2.4)


def linear_to_srgb(linear: np.ndarray) -> np.ndarray:
    """sRGB values 0-255 (floats, clipped) of linear-light values."""
    c = np.clip(np.asarray(linear, dtype=np.float64), 0.0, 1.0)
    return 255.0 * np.where(c <= 0.0031308, c * 12.92, 1.055 * c ** (1 / 2.4) - 0.055)


def luminance_of_linear(linear: np.ndarray) -> np.ndarray:
    """WCAG relative luminance of linear-light RGB (may exceed 1 for light added by a display)."""
    linear = np.asarray(linear, dtype=np.float64)
    return 0.2126 * linear[..., 0] + 0.7152 * linear[..., 1] + 0.0722 * linear[..., 2]


def relative_luminance(rgb: ArrayLike) -> np.ndarray:
    """WCAG 2.x relative luminance (0-1) of sRGB colours 0-255.

    WCAG 2.x prints 0.03928 as the transfer function's threshold; the sRGB standard's 0.04045 is used here, which
    WCAG's editors note is the correct value; no 8-bit value falls between the two.
    """
    return luminance_of_linear(srgb_to_linear(rgb))


def contrast_of_luminances(first: np.ndarray, second: np.ndarray) -> np.ndarray:
    """WCAG contrast ratio (1-21 for surface colours) of two relative luminances, in either order."""
    first, second = np.asarray(first, dtype=np.float64), np.asarray(second, dtype=np.float64)
    return (np.maximum(first, second) + 0.05) / (np.minimum(first, second) + 0.05)


def contrast_ratio(first: ArrayLike, second: ArrayLike) -> np.ndarray:
    """WCAG 2.x contrast ratio of two sRGB colours 0-255 (e.g. 21 for black on white)."""
    return contrast_of_luminances(relative_luminance(first), relative_luminance(second))


def machado_matrix(deficiency: str, severity: float = 1.0) -> np.ndarray:
    """The 3x3 linear-RGB matrix of Machado et al. (2009) for protan, deutan or tritan at severity 0-1."""
    if deficiency not in _MACHADO_NAMES:
        raise ValueError(f"unknown colour-vision deficiency {deficiency!r}; choose one of {', '.join(DEFICIENCIES)}")
    if not 0.0 <= severity <= 1.0:
        raise ValueError(f"severity must be between 0 and 1, got {severity}")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # colour-science notes that its tritan model is an approximation
        return np.asarray(colour.blindness.matrix_cvd_Machado2009(_MACHADO_NAMES[deficiency], severity))


def simulate_cvd(rgb: ArrayLike, deficiency: str, severity: float = 1.0) -> np.ndarray:
    """sRGB colours 0-255 (float) as seen with a colour-vision deficiency (Machado et al. 2009, in linear light)."""
    matrix = machado_matrix(deficiency, severity)
    return linear_to_srgb(srgb_to_linear(rgb) @ matrix.T)


def srgb_to_lab(rgb: ArrayLike) -> np.ndarray:
    """CIE L*a*b* (D65) of sRGB colours 0-255."""
    xyz = colour.RGB_to_XYZ(srgb_to_linear(rgb), colour.RGB_COLOURSPACES["sRGB"], apply_cctf_decoding=False)
    return colour.XYZ_to_Lab(xyz, colour.CCS_ILLUMINANTS["CIE 1931 2 Degree Standard Observer"]["D65"])


def delta_e_2000_lab(first: np.ndarray, second: np.ndarray) -> np.ndarray:
    """CIEDE2000 colour difference of two CIE L*a*b* colours."""
    return np.asarray(colour.delta_E(np.asarray(first, float), np.asarray(second, float), method="CIE 2000"))


def delta_e_2000(first: ArrayLike, second: ArrayLike, deficiency: str | None = None) -> np.ndarray:
    """CIEDE2000 difference of two sRGB colours, as seen with `deficiency` at severity 1 (None: normal vision)."""
    if deficiency is not None:
        first, second = simulate_cvd(first, deficiency), simulate_cvd(second, deficiency)
    return delta_e_2000_lab(srgb_to_lab(first), srgb_to_lab(second))


def video_blend(background: ArrayLike, overlay: ArrayLike, opacity: float | np.ndarray) -> np.ndarray:
    """What video see-through shows: the overlay alpha-blended onto the background in sRGB values."""
    opacity = np.asarray(opacity, dtype=np.float64)[..., None] if np.ndim(opacity) else float(opacity)
    return np.asarray(background, float) * (1.0 - opacity) + np.asarray(overlay, float) * opacity


def optical_luminance(world: np.ndarray, light: np.ndarray | None = None, opacity: float = 1.0) -> np.ndarray:
    """Relative luminance the wearer of an optical see-through display sees: the world through the visor plus light."""
    seen = OPTICAL_TRANSMISSION * luminance_of_linear(srgb_to_linear(world))
    if light is None:
        return seen
    return seen + OPTICAL_DISPLAY_GAIN * opacity * luminance_of_linear(srgb_to_linear(light))


def optical_view(world: np.ndarray, light: np.ndarray) -> np.ndarray:
    """sRGB picture of what the wearer sees: the world through the visor plus the display's light, clipped at white."""
    linear = OPTICAL_TRANSMISSION * srgb_to_linear(world) + OPTICAL_DISPLAY_GAIN * srgb_to_linear(light)
    return linear_to_srgb(linear)


def boundary_contrast(shown: np.ndarray, surround: np.ndarray, mask: np.ndarray, percentile: float = 5.0,
                      display: str = "video") -> float:
    """Contrast of a highlighted region against what lies around it in a frame, where its boundary is weakest.

    `shown` is the displayed image (video: the composite; optical: the display's light), `surround` what the eye
    sees beside the region (video: the composite too; optical: the camera image of the world). Each pixel on
    the region's inner boundary is compared with its neighbours just outside, and the `percentile` of those
    contrasts is returned: a glass door's outline is judged where it is hardest to see.
    """
    mask = np.asarray(mask, bool)
    if not mask.any() or mask.all():
        return float("nan")
    kernel = np.ones((3, 3), np.uint8)
    inner = mask & ~cv2.erode(mask.astype(np.uint8), kernel, borderType=cv2.BORDER_REPLICATE).astype(bool)
    outside = cv2.dilate(mask.astype(np.uint8), kernel).astype(bool) & ~mask
    # Each inner-boundary pixel meets the mean of the outside pixels in its 3x3 neighbourhood.
    outside_sum = cv2.boxFilter(np.where(outside[..., None], surround, 0).astype(np.float32), -1, (3, 3),
                                normalize=False)
    outside_count = cv2.boxFilter(outside.astype(np.float32), -1, (3, 3), normalize=False)
    touching = inner & (outside_count > 0)
    if not touching.any():
        return float("nan")
    beside = outside_sum[touching] / outside_count[touching][:, None]
    if display == "optical":
        inside = optical_luminance(surround[touching], shown[touching])
        around = optical_luminance(beside)
    else:
        inside, around = relative_luminance(shown[touching]), relative_luminance(beside)
    return float(np.percentile(contrast_of_luminances(inside, around), percentile))


_LINEAR_OF_BYTE = srgb_to_linear(np.arange(256)).astype(np.float32)
_LINEAR_STEPS = 4096
_BYTE_OF_LINEAR = np.rint(linear_to_srgb(np.linspace(0.0, 1.0, _LINEAR_STEPS))).astype(np.uint8)


def _to_bytes(linear: np.ndarray) -> np.ndarray:
    steps = np.clip(linear * np.float32(_LINEAR_STEPS - 1) + np.float32(0.5), 0, _LINEAR_STEPS - 1).astype(np.int32)
    return _BYTE_OF_LINEAR[steps]


def simulate_cvd_image(rgb: np.ndarray, deficiency: str) -> np.ndarray:
    """A uint8 picture as seen with a deficiency at severity 1: `simulate_cvd` by lookup tables, for video rates."""
    matrix = machado_matrix(deficiency).astype(np.float32)
    return _to_bytes(cv2.transform(_LINEAR_OF_BYTE[rgb], matrix))


def optical_view_image(world: np.ndarray, light: np.ndarray) -> np.ndarray:
    """`optical_view` of uint8 pictures by lookup tables, for video rates (uint8)."""
    linear = cv2.addWeighted(_LINEAR_OF_BYTE[world], OPTICAL_TRANSMISSION, _LINEAR_OF_BYTE[light],
                             OPTICAL_DISPLAY_GAIN, 0.0)
    return _to_bytes(linear)
