"""Walking trajectories: a head-height camera moving along a floor path at walking pace, with gait bob and sway."""

from __future__ import annotations

import numpy as np

WALKING_SPEED = 1.3
"""Metres per second."""
EYE_HEIGHT = 1.6
STEP_FREQUENCY = 1.8
"""Steps per second; the head rises and falls once per step."""
BOB = 0.012
"""Vertical head bob amplitude, metres."""
SWAY_YAW = np.radians(1.2)
"""Yaw sway amplitude; the head swings once per stride (two steps)."""
BRAKING = 0.6
"""Metres over which the walker slows to a stop at the end of the path."""
MIN_WALK = 0.05
"""The shortest walk, metres: a one-frame walk still has a heading."""
HEAD_TURN_RATE = np.radians(60.0)
"""The fastest a wearer turns the head when looking around, radians a second."""


def distance_walked(times: np.ndarray, length: float, speed: float = WALKING_SPEED) -> np.ndarray:
    """Distance along a path of `length` at each time: constant speed, then an even stop exactly at the end."""
    braking = min(BRAKING, length / 2)
    deceleration = speed * speed / (2 * braking) if braking > 0 else np.inf
    start_braking = (length - braking) / speed
    tau = np.clip(times - start_braking, 0.0, speed / deceleration if braking > 0 else 0.0)
    cruising = np.minimum(times, start_braking) * speed
    return np.minimum(cruising + speed * tau - 0.5 * deceleration * tau * tau, length)


def _along(path: np.ndarray, distance: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Floor positions (N, 2) and unit headings (N, 2) at distances along a polyline."""
    segments = np.diff(path, axis=0)
    lengths = np.linalg.norm(segments, axis=1)
    ends = np.concatenate([[0.0], np.cumsum(lengths)])
    index = np.clip(np.searchsorted(ends, distance, side="right") - 1, 0, len(segments) - 1)
    fraction = (distance - ends[index]) / np.maximum(lengths[index], 1e-9)
    position = path[index] + segments[index] * fraction[:, None]
    heading = segments[index] / np.maximum(lengths[index], 1e-9)[:, None]
    return position, heading


def _smoothed_headings(path: np.ndarray, distance: np.ndarray, length: float) -> np.ndarray:
    # Walkers turn their head before a corner: average the heading over the next metre or so.
    samples = [np.clip(distance + offset, 0.0, length) for offset in (-0.3, 0.0, 0.4, 0.8)]
    heading = sum(_along(path, s)[1] for s in samples)
    return heading / np.maximum(np.linalg.norm(heading, axis=1, keepdims=True), 1e-9)


def look_at(eye: np.ndarray, forward: np.ndarray) -> np.ndarray:
    """world_from_camera (4x4) of an OpenCV camera at `eye` looking along `forward`, with world z up."""
    forward = forward / np.linalg.norm(forward)
    right = np.cross(forward, (0.0, 0.0, 1.0))
    right /= np.linalg.norm(right)
    down = np.cross(forward, right)
    pose = np.eye(4)
    pose[:3, :3] = np.stack([right, down, forward], axis=1)
    pose[:3, 3] = eye
    return pose


def trim_start(path: np.ndarray, length: float) -> np.ndarray:
    """The last `length` metres of a polyline `path` (K, 2), or all of it when it is shorter."""
    total = float(np.linalg.norm(np.diff(path, axis=0), axis=1).sum())
    if total <= length:
        return path
    start, _ = _along(path, np.array([total - length]))
    ends = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(path, axis=0), axis=1))])
    return np.concatenate([start, path[ends > total - length]])


def walk(path: np.ndarray, frames: int, fps: float, pitch_deg: float = 8.0, phase: float = 0.0) -> list[np.ndarray]:
    """Poses (world_from_camera) of a walker following `path` (K, 2) for `frames` frames, stopping at its end.

    A walk too short for the whole path starts part-way along it, so that every walk arrives at the path's end
    (the glass door, the glass wall): the end is what a scene is about.
    """
    duration = (frames - 1) / fps
    path = trim_start(np.asarray(path, dtype=np.float64), max(WALKING_SPEED * duration - BRAKING, MIN_WALK))
    length = float(np.linalg.norm(np.diff(path, axis=0), axis=1).sum())
    times = np.arange(frames) / fps
    distance = distance_walked(times, length)
    position, _ = _along(path, distance)
    heading = _smoothed_headings(path, distance, length)
    # Gait motion fades with speed, so a walker who has stopped stands still.
    pace = np.gradient(distance, times, edge_order=1) / WALKING_SPEED if frames > 1 else np.ones(1)
    step = 2 * np.pi * STEP_FREQUENCY * times + phase
    height = EYE_HEIGHT + BOB * np.sin(step) * np.clip(pace, 0, 1)
    yaw = np.arctan2(heading[:, 1], heading[:, 0]) + SWAY_YAW * np.sin(step / 2) * np.clip(pace, 0, 1)
    pitch = np.radians(pitch_deg)
    poses = []
    for (x, y), z, angle in zip(position, height, yaw):
        forward = np.array([np.cos(angle) * np.cos(pitch), np.sin(angle) * np.cos(pitch), -np.sin(pitch)])
        poses.append(look_at(np.array([x, y, z]), forward))
    return poses


def look_around(poses: list[np.ndarray], fps: float, amplitude_deg: float) -> list[np.ndarray]:
    """The poses with the head turned left, then right, about world up by up to `amplitude_deg` (a sine whose
    fastest turn is HEAD_TURN_RATE), as a wearer looks around while walking; 0 leaves them as they are."""
    if amplitude_deg == 0:
        return poses
    amplitude = np.radians(amplitude_deg)
    angles = amplitude * np.sin(HEAD_TURN_RATE / amplitude * np.arange(len(poses)) / fps)
    turned = []
    for pose, angle in zip(poses, angles):
        c, s = np.cos(angle), np.sin(angle)
        new = pose.copy()
        new[:3, :3] = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]) @ pose[:3, :3]
        turned.append(new)
    return turned
