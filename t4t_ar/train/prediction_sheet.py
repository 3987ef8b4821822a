"""A PNG sheet of a model's predictions beside the ground truth, a row an image, for people to look at."""

from __future__ import annotations

from collections.abc import Sequence

import cv2
import numpy as np
import torch

from t4t_ar.classes import HEAD_CLASSES
from t4t_ar.render.label_maps import label_picture, legend
from t4t_ar.train.datasets import LabelledDataset, SegmentationSamples
from t4t_ar.train.evaluate import labels_at

TILE = (256, 192)


@torch.no_grad()
def prediction_sheet(model: torch.nn.Module, dataset: LabelledDataset, heads: Sequence[str], size: tuple[int, int],
                     count: int = 6, title: str = "") -> np.ndarray:
    """RGB sheet: colour, then truth and prediction for each head, for `count` images spread over `dataset`."""
    samples = SegmentationSamples(dataset, heads, size, resize_labels=False)
    picks = np.unique(np.linspace(0, len(dataset) - 1, min(count, len(dataset))).round().astype(int))
    model.eval()
    rows = []
    for index in picks:
        rgb = dataset[int(index)][0]
        image, targets = samples[int(index)]
        outputs = model(image[None])
        tiles = [rgb]
        for head in heads:
            dark = head == "transparent"
            predicted = labels_at(outputs[head][0], targets[head].shape)
            tiles += [label_picture(targets[head].numpy().astype(np.uint8), len(HEAD_CLASSES[head]), dark),
                      label_picture(predicted, len(HEAD_CLASSES[head]), dark)]
        rows.append(np.hstack([cv2.resize(tile, TILE, interpolation=cv2.INTER_NEAREST) for tile in tiles]))
    width = rows[0].shape[1]
    header = np.zeros((26, width, 3), np.uint8)
    titles = ["colour"] + [f"{head} {kind}" for head in heads for kind in ("truth", "predicted")]
    for column, name in enumerate(titles):
        cv2.putText(header, name, (column * TILE[0] + 6, 18), cv2.FONT_HERSHEY_SIMPLEX, 0.5, (255, 255, 255), 1,
                    cv2.LINE_AA)
    parts = [header, *rows, *(legend(head, width, head == "transparent") for head in heads)]
    if title:
        banner = np.zeros((28, width, 3), np.uint8)
        cv2.putText(banner, title, (6, 20), cv2.FONT_HERSHEY_SIMPLEX, 0.55, (255, 255, 0), 1, cv2.LINE_AA)
        parts.insert(0, banner)
    return np.vstack(parts)
