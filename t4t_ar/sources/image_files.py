"""Reading colour images and label PNGs from disk, with errors that name the file."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np

from t4t_ar.sources.base import SourceError


def read_colour(path: Path) -> np.ndarray:
    """An RGB uint8 image (PNG, JPEG, ...)."""
    if not path.is_file():
        raise SourceError(f"{path}: missing")
    image = cv2.imread(str(path), cv2.IMREAD_COLOR)
    if image is None:
        raise SourceError(f"{path}: not a readable image")
    return np.ascontiguousarray(image[:, :, ::-1])


def read_labels(path: Path, shape: tuple[int, int], colour: Path, classes: int | None = None) -> np.ndarray:
    """An 8-bit class-index PNG of the size `shape` of the colour image `colour`, with fewer than `classes` classes."""
    if not path.is_file():
        raise SourceError(f"{path}: missing")
    image = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
    if image is not None and image.ndim == 3:
        image = _palette_indices(path, image)
    if image is None or image.ndim != 2 or image.dtype != np.uint8:
        raise SourceError(f"{path}: labels must be an 8-bit single-channel PNG of class indices")
    if image.shape != shape:
        raise SourceError(f"{path}: labels are {image.shape[1]}x{image.shape[0]} but {colour.name} is {shape[1]}x{shape[0]}")
    if classes is not None and image.max() >= classes:
        raise SourceError(f"{path}: holds class {image.max()}, but its head has {classes} classes")
    return image


def _palette_indices(path: Path, image: np.ndarray) -> np.ndarray:
    """The indices of a palette PNG (as Trans10K and Segmentron write masks), which OpenCV expands to colour."""
    from PIL import Image

    with Image.open(path) as opened:
        return np.array(opened) if opened.mode == "P" else image
