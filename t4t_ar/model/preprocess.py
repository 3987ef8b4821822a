"""The model's input: RGB resized (bilinear) and normalised with the ImageNet mean and std, as docs/model.md says."""

from __future__ import annotations

import cv2
import numpy as np

IMAGENET_MEAN = np.array([0.485, 0.456, 0.406], dtype=np.float32)
IMAGENET_STD = np.array([0.229, 0.224, 0.225], dtype=np.float32)


def normalise(image: np.ndarray) -> np.ndarray:
    """HxWx3 RGB in [0, 1] minus the ImageNet mean, over its std."""
    return (image - IMAGENET_MEAN) / IMAGENET_STD


def model_input(rgb: np.ndarray, size: tuple[int, int]) -> np.ndarray:
    """A uint8 RGB image as the model's float32 1x3xHxW input at `size` (height, width)."""
    height, width = size
    resized = cv2.resize(rgb, (width, height), interpolation=cv2.INTER_LINEAR)
    image = normalise(resized.astype(np.float32) * np.float32(1 / 255))
    return np.ascontiguousarray(image.transpose(2, 0, 1))[None]
