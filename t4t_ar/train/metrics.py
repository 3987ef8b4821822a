"""Pixel accuracy and mIoU accumulated over a whole split (docs/model.md), from a confusion matrix."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from t4t_ar.train.datasets import IGNORE_INDEX


class ConfusionMatrix:
    """Counts of (ground truth, prediction) pixel pairs over a split; ignored pixels are not counted."""

    def __init__(self, classes: Sequence[str]) -> None:
        self.classes = tuple(classes)
        self.counts = np.zeros((len(self.classes), len(self.classes)), dtype=np.int64)

    def update(self, prediction: np.ndarray, target: np.ndarray) -> None:
        """Add one label map's pixels; `target` pixels equal to `IGNORE_INDEX` are skipped."""
        if prediction.shape != target.shape:
            raise ValueError(f"prediction {prediction.shape} and target {target.shape} differ in shape")
        size = len(self.classes)
        valid = target != IGNORE_INDEX
        truth = target[valid].astype(np.int64)
        guess = prediction[valid].astype(np.int64)
        if truth.size and (truth.max() >= size or guess.max() >= size or min(truth.min(), guess.min()) < 0):
            raise ValueError(f"labels outside 0..{size - 1}")
        self.counts += np.bincount(truth * size + guess, minlength=size * size).reshape(size, size)

    def merge(self, other: ConfusionMatrix) -> None:
        """Add another matrix's counts (e.g. from another process)."""
        self.counts += other.counts

    def pixel_accuracy(self) -> float:
        """Correct pixels / labelled pixels (0 when nothing is labelled)."""
        total = self.counts.sum()
        return float(np.trace(self.counts) / total) if total else 0.0

    def iou(self) -> dict[str, float]:
        """IoU per class that occurs in the ground truth or the predictions of the split."""
        intersection = np.diag(self.counts)
        union = self.counts.sum(axis=0) + self.counts.sum(axis=1) - intersection
        return {name: float(intersection[i] / union[i]) for i, name in enumerate(self.classes) if union[i] > 0}

    def mean_iou(self) -> float:
        """The mean of `iou()` over the classes present (absent classes are left out, as docs/model.md says)."""
        ious = self.iou()
        return float(np.mean(list(ious.values()))) if ious else 0.0

    def summary(self) -> dict[str, Any]:
        """`{"pixAcc", "mIoU", "per_class": {name: iou}}`, the JSON of `t4t-ar eval` per head."""
        return {"pixAcc": self.pixel_accuracy(), "mIoU": self.mean_iou(), "per_class": self.iou()}
