"""Reading a still image and its label maps (a Trans10K image finds its masks_12 mask by itself)."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np

from t4t_ar.classes import HEAD_CLASSES


def trans10k_mask(image: Path) -> Path:
    """Where Trans10K keeps an image's mask: images/NAME.jpg -> masks_12/NAME_mask.png."""
    return image.parent.parent / "masks_12" / f"{image.stem}_mask.png"


def read_image_with_labels(image: Path, transparent: str | None = None,
                           general: str | None = None) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """The RGB image and its labels by head; a ValueError names the file and what is wrong."""
    if not image.is_file():
        raise ValueError(f"{image}: no such image")
    bgr = cv2.imread(str(image), cv2.IMREAD_COLOR)
    if bgr is None:
        raise ValueError(f"{image}: not a readable image")
    rgb = np.ascontiguousarray(bgr[:, :, ::-1])
    paths = {"transparent": Path(transparent) if transparent else None, "general": Path(general) if general else None}
    if paths["transparent"] is None and paths["general"] is None and trans10k_mask(image).is_file():
        paths["transparent"] = trans10k_mask(image)
    labels = {head: _read_labels(path, head, rgb.shape[:2]) for head, path in paths.items() if path is not None}
    if not labels:
        raise ValueError(f"{image}: an image needs its labels; pass --labels MASK.png (class indices, 8-bit)")
    return rgb, labels


def _read_labels(path: Path, head: str, shape: tuple[int, int]) -> np.ndarray:
    if not path.is_file():
        raise ValueError(f"{path}: no such label image")
    labels = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
    if labels is None or labels.dtype != np.uint8 or labels.ndim != 2:
        raise ValueError(f"{path}: labels must be an 8-bit single-channel PNG of class indices")
    if labels.shape != shape:
        raise ValueError(f"{path}: labels are {labels.shape[1]}x{labels.shape[0]} but the image is {shape[1]}x{shape[0]}")
    if labels.max() >= len(HEAD_CLASSES[head]):
        raise ValueError(f"{path}: holds class {labels.max()}, but the {head} head has {len(HEAD_CLASSES[head])} classes")
    return labels
