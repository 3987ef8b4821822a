"""Softened median-frequency class weights, and the weighted loss they feed."""

from __future__ import annotations

import numpy as np
import pytest
import torch
import torch.nn.functional as F

from t4t_ar.train.class_weights import class_weights, median_frequency_weights
from t4t_ar.train.datasets import IGNORE_INDEX
from t4t_ar.train.engine import segmentation_loss


def test_weights_by_hand():
    # class 0: 300 of 400 pixels (in 4 images of 100); class 1: 20 of 200; class 2: 5 of 100; class 3 absent
    pixels = np.array([300, 20, 5, 0])
    image_pixels = np.array([400, 200, 100, 0])
    frequency = np.array([0.75, 0.1, 0.05])
    median = 0.1
    assert median_frequency_weights(pixels, image_pixels, 1.0) == pytest.approx([*median / frequency, 1.0])
    assert median_frequency_weights(pixels, image_pixels, 0.5) == pytest.approx([*np.sqrt(median / frequency), 1.0])


class _Labels:
    heads = ("transparent",)

    def __init__(self, maps):
        self.maps = maps

    def __len__(self):
        return len(self.maps)

    def __getitem__(self, index):
        return np.zeros((*self.maps[index].shape, 3), np.uint8), {"transparent": self.maps[index]}


def test_counted_over_datasets_with_ignored_pixels_left_out():
    first = np.zeros((4, 5), np.uint8)
    first[0, :2] = 5  # 2 glass-door pixels in an image of 20
    second = np.full((4, 5), IGNORE_INDEX, np.uint8)
    second[:2] = 0  # 10 labelled background pixels, the rest unknown
    weights = class_weights([_Labels([first]), _Labels([second])], ["transparent"], "median-frequency",
                            progress=False)["transparent"]
    # background: 28 of 30 labelled pixels; glass door: 2 of 20
    frequency = {0: 28 / 30, 5: 2 / 20}
    median = np.median(list(frequency.values()))
    assert weights[0] == pytest.approx(median / frequency[0]) and weights[5] == pytest.approx(median / frequency[5])
    assert weights[1] == 1.0
    assert class_weights([_Labels([first])], ["transparent"], "none") is None


def test_the_weighted_loss_is_torchs_weighted_mean():
    torch.manual_seed(0)
    logits = torch.randn(2, 12, 8, 8)
    target = torch.randint(0, 12, (2, 8, 8))
    target[0, 0] = IGNORE_INDEX
    weight = torch.rand(12) + 0.1
    loss = segmentation_loss({"transparent": logits}, {"transparent": target}, {"transparent": weight})
    expected = F.cross_entropy(logits, target, weight=weight, ignore_index=IGNORE_INDEX)
    assert float(loss["transparent"]) == pytest.approx(float(expected), rel=1e-5)
    unweighted = segmentation_loss({"transparent": logits}, {"transparent": target})
    assert float(unweighted["transparent"]) == pytest.approx(
        float(F.cross_entropy(logits, target, ignore_index=IGNORE_INDEX)), rel=1e-5)
