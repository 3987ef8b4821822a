"""Placing things in the world view: guidance events along their bearing, the world's up, and the map's sample
that is sent to the browser."""

from __future__ import annotations

import math

import numpy as np

from t4t_ar.perception.fusion import PointCloud
from t4t_ar.perception.guidance import FeedbackEvent

MAX_MAP_POINTS = 150_000
"""At most this many map points go to the browser (an even, seeded sample of the capped voxel map)."""
UNPLACED_EVENT_M = 1.5
"""An event without a distance is labelled this far along its bearing."""


def event_position(event: FeedbackEvent, world_from_camera: np.ndarray) -> np.ndarray:
    """Where an event points in the world: along its bearing, level in the camera frame, at its distance."""
    bearing = math.radians(event.bearing_deg or 0.0)
    distance = event.distance_m if event.distance_m and math.isfinite(event.distance_m) else UNPLACED_EVENT_M
    camera = np.array([math.sin(bearing), 0.0, math.cos(bearing)]) * distance
    return world_from_camera[:3, :3] @ camera + world_from_camera[:3, 3]


def world_up(world_from_camera: np.ndarray | None) -> tuple[float, float, float]:
    """The world axis nearest the camera's up (-y in OpenCV's camera frame); -y without a pose."""
    if world_from_camera is None:
        return (0.0, -1.0, 0.0)
    up = -np.asarray(world_from_camera)[:3, 1]
    axis = int(np.argmax(np.abs(up)))
    out = [0.0, 0.0, 0.0]
    out[axis] = float(np.sign(up[axis]))
    return (out[0], out[1], out[2])


def map_sample(cloud: PointCloud, limit: int = MAX_MAP_POINTS) -> PointCloud:
    """At most `limit` points of a cloud, an even seeded sample."""
    if len(cloud) <= limit:
        return cloud
    keep = np.sort(np.random.default_rng(0).choice(len(cloud), limit, replace=False))
    return PointCloud(cloud.points[keep], cloud.colours[keep], cloud.labels[keep])
