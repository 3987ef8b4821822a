"""Reprojection on real synthetic frames: labels stay on the glass while the head turns, and stay put without motion."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from t4t_ar.perception.reprojection import reproject
from t4t_ar.perception.scene import GLASS_INDICES, SceneAnalyser
from t4t_ar.perception.segmentation import Segmentation
from t4t_ar.perception.segmenter import OracleSegmenter
from t4t_ar.sources.synthetic import SyntheticSource

EVERY = 6
"""The network's result comes every 6th frame; the frames between are reprojected."""
FRAMES = 2 * EVERY


@pytest.fixture(scope="module")
def turning() -> SyntheticSource:
    """The office walk with the head turning left past the windows at about 60 degrees a second."""
    return SyntheticSource("office-windows", frames=120, width=320, height=240, look_around_deg=40.0)


@pytest.fixture(scope="module")
def frames(turning):
    return [turning.frame(index) for index in range(FRAMES)]


def _network(frame):
    segmentation = OracleSegmenter().segment(frame)
    return segmentation, SceneAnalyser().analyse(frame, segmentation).depth


def _into(segmentation: Segmentation, depth, network, frame) -> Segmentation:
    return reproject(segmentation, depth, network.intrinsics, network.pose.world_from_camera, frame.intrinsics,
                     frame.pose.world_from_camera)


def _overlap(labels: np.ndarray, truth: np.ndarray) -> np.ndarray:
    glass, true_glass = np.isin(labels, GLASS_INDICES), np.isin(truth, GLASS_INDICES)
    return np.array([(glass & true_glass).sum(), (glass | true_glass).sum()])


def test_the_head_turns_40_degrees_either_way_at_up_to_60_degrees_a_second(turning):
    plain = SyntheticSource("office-windows", frames=120, width=320, height=240)
    assert all(np.array_equal(a[:3, 3], b[:3, 3]) for a, b in zip(plain.poses, turning.poses))

    def yaw(poses):
        return np.degrees(np.unwrap([np.arctan2(pose[1, 2], pose[0, 2]) for pose in poses]))

    turn = yaw(turning.poses) - yaw(plain.poses)
    assert turn.max() == pytest.approx(40, abs=0.5) and turn.min() == pytest.approx(-40, abs=0.5)
    assert np.abs(np.diff(turn)).max() * turning.fps == pytest.approx(60, abs=1)


def test_reprojected_glass_stays_on_the_glass_while_the_head_turns(frames):
    reprojected, reused = np.zeros(2), np.zeros(2)
    for start in range(0, FRAMES, EVERY):
        network = frames[start]
        segmentation, solid = _network(network)
        for frame in frames[start + 1: start + EVERY]:
            truth = frame.labels["transparent"]
            reprojected += _overlap(_into(segmentation, solid, network, frame).heads["transparent"].labels, truth)
            reused += _overlap(network.labels["transparent"], truth)
    # Measured at 320x240: 0.982 reprojected, 0.470 reused.
    assert reprojected[0] / reprojected[1] > 0.95
    assert reused[0] / reused[1] < 0.6


def test_the_same_pose_gives_back_every_array(frames):
    frame = frames[3]
    segmentation, solid = _network(frame)
    same = _into(segmentation, solid, frame, frame)
    for head, output in segmentation.heads.items():
        again = same.heads[head]
        assert again.labels.dtype == np.uint8 and again.confidence.dtype == np.float32
        assert np.array_equal(again.labels, output.labels)
        assert np.array_equal(again.confidence, output.confidence)
        assert again.stuff.keys() == output.stuff.keys()
        assert all(np.array_equal(again.stuff[name], output.stuff[name]) for name in output.stuff)


def test_without_depth_the_labels_come_back_unchanged(frames):
    network, frame = frames[0], frames[EVERY - 1]
    segmentation, _ = _network(network)
    for depth in (None, np.zeros_like(network.depth)):
        moved = _into(segmentation, depth, network, frame)
        assert all(np.array_equal(moved.heads[head].labels, output.labels)
                   for head, output in segmentation.heads.items())


def test_another_camera_gets_labels_at_its_own_size(frames):
    network, index = frames[0], EVERY - 1
    big = SyntheticSource("office-windows", frames=120, width=640, height=480, look_around_deg=40.0)
    target = big.frame(index)
    assert np.array_equal(target.pose.world_from_camera, frames[index].pose.world_from_camera)
    segmentation, solid = _network(network)
    moved = _into(segmentation, solid, network, target)
    labels = moved.heads["transparent"].labels
    assert labels.shape == (480, 640) and moved.heads["general"].confidence.shape == (480, 640)
    intersection, union = _overlap(labels, target.labels["transparent"])
    assert intersection / union > 0.93  # measured: 0.960


def test_a_view_turned_away_keeps_the_labels(frames):
    network = frames[0]
    segmentation, solid = _network(network)
    behind = network.pose.world_from_camera @ np.diag([-1.0, 1.0, -1.0, 1.0])  # turned 180 degrees
    moved = reproject(segmentation, solid, network.intrinsics, network.pose.world_from_camera, network.intrinsics,
                      behind)
    assert np.array_equal(moved.heads["transparent"].labels, network.labels["transparent"])


def test_labels_of_another_size_are_refused(frames):
    network = frames[0]
    segmentation, solid = _network(network)
    small = network.intrinsics.scaled(160, 120)
    with pytest.raises(ValueError, match="source camera"):
        reproject(segmentation, solid, small, np.eye(4), small, np.eye(4))
    cropped = dataclasses.replace(segmentation, heads={})
    with pytest.raises(ValueError, match="depth"):
        reproject(cropped, solid, small, np.eye(4), small, np.eye(4))
