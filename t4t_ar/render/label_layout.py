"""Label placement: boxes for text labels near what they are about that never overlap one another, stay inside
the picture and keep chosen areas clear. Pure geometry, for the overlay renderer and the 3D viewer alike.

Labels are taken most urgent first (priority, then distance, then text). Each goes centred on its anchor when that
box is free; else to the free candidate nearest its anchor: steps above, below, left and right of the anchor, and
places just beside what the centred box hits, all clamped into the picture. A label whose text is already shown
near its anchor is merged into it. When no candidate is free, its text is stacked as a new line onto a label it
hits (merged, when that label already says the same) and the grown label is placed again the same way. A label
that still fits nowhere, or is larger than the picture, is dropped; as labels come most urgent first, the one
dropped is always the least urgent so far.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

Box = tuple[int, int, int, int]
"""x0, y0, x1, y1 in pixels, x1 and y1 exclusive."""
Measure = Callable[[tuple[str, ...]], tuple[int, int]]

MAX_STEPS = 6
"""Steps tried in each direction before a label is stacked: labels stay close to what they are about."""


@dataclass(frozen=True)
class LabelRequest:
    """A text to show near a pixel, with how urgent it is."""

    text: str
    anchor: tuple[float, float]
    priority: int = 1
    distance_m: float = math.inf


@dataclass(frozen=True)
class PlacedLabel:
    """A label's lines (most urgent, nearest first), its box, and the anchor of its first line."""

    lines: tuple[str, ...]
    box: Box
    anchor: tuple[float, float]


@dataclass(eq=False)
class _Label:
    """A label being placed: its lines, each with its request's anchor, and its box."""

    lines: list[str]
    anchors: list[tuple[float, float]]
    box: Box


def boxes_overlap(a: Box, b: Box, gap: int = 0) -> bool:
    """Whether two boxes intersect or come closer than `gap` pixels to each other."""
    return a[0] < b[2] + gap and b[0] < a[2] + gap and a[1] < b[3] + gap and b[1] < a[3] + gap


def place_labels(requests: Sequence[LabelRequest], measure: Measure, bounds: tuple[int, int],
                 keep_clear: Sequence[Box] = (), gap: int = 2) -> list[PlacedLabel]:
    """Boxes inside `bounds` (width, height), clear of `keep_clear` and `gap` apart, for as many labels as fit."""
    placed: list[_Label] = []
    for request in sorted(requests, key=_urgency):
        _place(request, placed, measure, bounds, tuple(keep_clear), gap)
    return [PlacedLabel(tuple(label.lines), label.box, label.anchors[0]) for label in placed]


def _urgency(request: LabelRequest) -> tuple:
    distance = request.distance_m if not math.isnan(request.distance_m) else math.inf
    return request.priority, distance, request.text, request.anchor


def _place(request: LabelRequest, placed: list[_Label], measure: Measure, bounds: tuple[int, int],
           keep_clear: tuple[Box, ...], gap: int) -> None:
    """Places one request, or merges, stacks or drops it (see the module's docstring)."""
    size = measure((request.text,))
    if any(_says_nearby(label, request.text, _centred(request.anchor, size), size, gap) for label in placed):
        return
    candidates = _candidates(request.anchor, size, [label.box for label in placed], keep_clear, bounds, gap)
    free = _first_free(candidates, [label.box for label in placed], keep_clear, gap)
    if free is not None:
        placed.append(_Label([request.text], [request.anchor], free))
        return
    for label in _labels_hit(candidates, placed, gap):
        if request.text in label.lines:
            return
        if _grow(label, request, placed, measure, bounds, keep_clear, gap):
            return


def _says_nearby(label: _Label, text: str, box: Box, size: tuple[int, int], gap: int) -> bool:
    """Whether the label already shows `text` for an anchor whose label would collide with `box`."""
    return any(line == text and boxes_overlap(_centred(anchor, size), box, gap)
               for line, anchor in zip(label.lines, label.anchors))


def _grow(label: _Label, request: LabelRequest, placed: list[_Label], measure: Measure, bounds: tuple[int, int],
          keep_clear: tuple[Box, ...], gap: int) -> bool:
    """Stacks the request's text onto the label if the grown label fits somewhere; whether it did."""
    others = [other.box for other in placed if other is not label]
    lines = (*label.lines, request.text)
    size = measure(lines)
    candidates = _candidates(label.anchors[0], size, others, keep_clear, bounds, gap)
    free = _first_free(candidates, others, keep_clear, gap)
    if free is None:
        return False
    label.lines.append(request.text)
    label.anchors.append(request.anchor)
    label.box = free
    return True


def _centred(anchor: tuple[float, float], size: tuple[int, int]) -> Box:
    x0, y0 = round(anchor[0] - size[0] / 2), round(anchor[1] - size[1] / 2)
    return x0, y0, x0 + size[0], y0 + size[1]


def _candidates(anchor: tuple[float, float], size: tuple[int, int], taken: Sequence[Box],
                keep_clear: Sequence[Box], bounds: tuple[int, int], gap: int) -> list[Box]:
    """Boxes of `size` inside `bounds`, nearest the anchor first; none when the size does not fit the bounds."""
    width, height = size
    if width > bounds[0] or height > bounds[1]:
        return []
    centred = _centred(anchor, size)
    start = _clamp(centred, bounds)
    step_x, step_y = width // 4 + gap, height // 2 + gap
    shifts = [(0, 0)]
    for k in range(1, MAX_STEPS + 1):
        shifts += [(0, -k * step_y), (0, k * step_y), (-k * step_x, 0), (k * step_x, 0)]
    boxes = [_shift(start, dx, dy) for dx, dy in shifts]
    for obstacle in [*taken, *keep_clear]:
        if boxes_overlap(start, obstacle, gap):
            boxes += _beside(start, obstacle, gap)
    unique = list(dict.fromkeys(_clamp(box, bounds) for box in boxes))
    return sorted(unique, key=lambda box: math.dist(box[:2], centred[:2]))


def _beside(box: Box, obstacle: Box, gap: int) -> list[Box]:
    """The box moved just above, below, left and right of an obstacle."""
    width, height = box[2] - box[0], box[3] - box[1]
    return [_shift(box, 0, obstacle[1] - gap - height - box[1]), _shift(box, 0, obstacle[3] + gap - box[1]),
            _shift(box, obstacle[0] - gap - width - box[0], 0), _shift(box, obstacle[2] + gap - box[0], 0)]


def _shift(box: Box, dx: int, dy: int) -> Box:
    return box[0] + dx, box[1] + dy, box[2] + dx, box[3] + dy


def _clamp(box: Box, bounds: tuple[int, int]) -> Box:
    """The box moved inside the bounds (it is no larger than they are)."""
    x0 = min(max(box[0], 0), bounds[0] - (box[2] - box[0]))
    y0 = min(max(box[1], 0), bounds[1] - (box[3] - box[1]))
    return _shift(box, x0 - box[0], y0 - box[1])


def _first_free(candidates: Sequence[Box], taken: Sequence[Box], keep_clear: Sequence[Box], gap: int) -> Box | None:
    for box in candidates:
        if not any(boxes_overlap(box, other, gap) for other in taken) and \
                not any(boxes_overlap(box, area) for area in keep_clear):
            return box
    return None


def _labels_hit(candidates: Sequence[Box], placed: Sequence[_Label], gap: int) -> list[_Label]:
    """The placed labels the candidates collide with, in the order the candidates first meet them."""
    hit: list[_Label] = []
    for box in candidates:
        hit += [label for label in placed if label not in hit and boxes_overlap(box, label.box, gap)]
    return hit
