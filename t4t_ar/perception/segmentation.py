"""Segmentation: what a segmenter says about one frame, per head, at the frame's resolution."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np

from t4t_ar.classes import TRANSPARENT_STUFF

GENERAL_STUFF: frozenset[str] = frozenset({"floor", "wall", "ceiling"})
"""The general head's stuff classes (surfaces rather than objects)."""

STUFF: dict[str, frozenset[str]] = {"transparent": TRANSPARENT_STUFF, "general": GENERAL_STUFF}
"""The stuff classes of each head, whose per-pixel probabilities a Segmentation keeps."""


@dataclass(frozen=True)
class HeadSegmentation:
    """One head's output for a frame: class indices, confidence, and the probabilities of its stuff classes.

    `labels` is uint8 HxW (indices into classes.HEAD_CLASSES[head]); `confidence` is float32 HxW, the largest
    softmax probability; `stuff` maps each of the head's stuff class names to a float32 HxW probability.
    """

    labels: np.ndarray
    confidence: np.ndarray
    stuff: Mapping[str, np.ndarray] = field(default_factory=dict)


@dataclass(frozen=True)
class Segmentation:
    """Every head's output for one frame, and how long the segmenter took."""

    heads: Mapping[str, HeadSegmentation]
    seconds: float = 0.0

    @property
    def labels(self) -> dict[str, np.ndarray]:
        """Class indices per head, as RGBDFrame.labels and the overlay renderer take them."""
        return {head: output.labels for head, output in self.heads.items()}
