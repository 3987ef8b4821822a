"""The label feed: which frames the network runs on, and the labels every other frame is drawn with."""

from __future__ import annotations

import time

import numpy as np
import pytest

from t4t_ar.perception.label_feed import LabelFeed
from t4t_ar.perception.scene import GLASS_INDICES
from t4t_ar.perception.segmenter import OracleSegmenter
from t4t_ar.sources.synthetic import SyntheticSource


class _NetworkLikeOracle(OracleSegmenter):
    """The oracle's labels, scheduled as a network is (not run on every frame)."""

    instant = False


@pytest.fixture(scope="module")
def turning_frames():
    source = SyntheticSource("office-windows", frames=90, seed=1_000_003, width=320, height=240)
    return [source.frame(index) for index in range(4, 11)]  # turning about 20 degrees a second past windows


def _glass_iou(labels: np.ndarray, truth: np.ndarray) -> float:
    predicted, true = np.isin(labels, GLASS_INDICES), np.isin(truth, GLASS_INDICES)
    return (predicted & true).sum() / max((predicted | true).sum(), 1)


def test_every_k_runs_the_network_on_every_kth_frame_and_reprojects_between(turning_frames):
    feed = LabelFeed(_NetworkLikeOracle(), every=3)
    sources = []
    for index, frame in enumerate(turning_frames):
        labels = feed.labels(frame, index, frame.pose.world_from_camera)
        sources.append((labels.source_index, labels.reprojected))
        if not labels.reprojected:
            assert np.array_equal(labels.segmentation.labels["transparent"], frame.labels["transparent"])
        assert labels.age_ns(frame) == frame.timestamp_ns - turning_frames[labels.source_index].timestamp_ns
    assert sources == [(0, False), (0, True), (0, True), (3, False), (3, True), (3, True), (6, False)]
    assert feed.segmented == 3 and feed.reprojected == 4
    feed.close()


def test_reprojected_labels_follow_the_glass_better_than_reused_ones(turning_frames):
    feed = LabelFeed(_NetworkLikeOracle(), every=len(turning_frames))
    first = turning_frames[0].labels["transparent"]
    last = turning_frames[-1]
    labels = None
    for index, frame in enumerate(turning_frames):
        labels = feed.labels(frame, index, frame.pose.world_from_camera)
    truth = last.labels["transparent"]
    reused, reprojected = _glass_iou(first, truth), _glass_iou(labels.segmentation.labels["transparent"], truth)
    assert labels.reprojected and labels.source_index == 0
    assert reprojected > reused and reprojected > 0.9


def test_auto_gives_every_frame_labels_from_the_newest_finished_network_frame(turning_frames):
    feed = LabelFeed(_NetworkLikeOracle(), every=None)
    try:
        first = feed.labels(turning_frames[0], 0, turning_frames[0].pose.world_from_camera)
        assert not first.reprojected and first.source_index == 0  # the first frame waits for its own labels
        behind = []
        for index, frame in enumerate(turning_frames[1:], start=1):
            time.sleep(0.05)  # a frame's other work: the worker finishes the frame it was given meanwhile
            labels = feed.labels(frame, index, frame.pose.world_from_camera)
            behind.append(index - labels.source_index)
        assert behind == [1] * len(behind)  # the frame before, reprojected: the network never holds a frame up
        assert feed.segmented == len(turning_frames) - 1
    finally:
        feed.close()


def test_the_oracle_runs_on_every_frame_whatever_is_asked(turning_frames):
    feed = LabelFeed(OracleSegmenter(), every=None)
    for index, frame in enumerate(turning_frames[:3]):
        labels = feed.labels(frame, index, frame.pose.world_from_camera)
        assert not labels.reprojected and labels.source_index == index
    feed.close()


def test_guidance_on_labels_older_than_a_second_says_so():
    from t4t_ar.pipeline import Pipeline, PipelineOptions
    from t4t_ar.render.overlay import OverlayRenderer
    from t4t_ar.render.palette import load_palette

    said = []
    pipeline = Pipeline(_NetworkLikeOracle(), OverlayRenderer(load_palette("high-contrast")),
                        options=PipelineOptions(segment_every=40), warn=said.append)
    source = SyntheticSource("corridor-glass-door", frames=33, width=160, height=120, sensor=False)
    for index, frame in enumerate(source):
        pipeline.process(frame, index)
        assert bool(said) == (index >= 31)  # 31 frames at 30 fps: the labels are 1.03 s old
    pipeline.close()
    assert said == ["the network fell 1.0 s behind the frames: labels were reprojected from older frames"]
    assert pipeline.summary.warnings == said
