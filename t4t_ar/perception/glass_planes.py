"""Glass planes: the vertical plane a window, glass door or glass wall region lies in, from the depth measured
around its border and on its frame.

A depth camera sees through glass, so a region's own depth is mostly what lies behind it (a wall, furniture);
what lies in the glass's plane is its frame, posts and mullions, and the wall or floor it is set into. The fit is
RANSAC over vertical planes only, each one a line on the floor plan through two sampled points, and a plane wins
by its support among those points and the region's, provided hardly anything of the region is measured in front
of it (the glass is the first surface) and it faces the camera (not one image column's rays, seen edge-on).
open3d's `segment_plane` fits any plane by inlier count alone and runs on several threads, so the same frame
could get different planes; this RANSAC is seeded and gives the same plane for the same frame.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

Plane = tuple[float, float, float, float]
"""(a, b, c, d) in the camera frame, unit normal towards the camera (d > 0): a·x + b·y + c·z + d = 0."""

BAND_PX = 2
"""Width, in grid cells, of the band on each side of a region's border that its plane is fitted to."""
TOLERANCE_M = 0.03
NOISE_PER_M2 = 0.0015
"""A RealSense-like sensor's depth noise: sigma = 0.0015 z^2 metres; a point may lie 3 sigma off its plane."""
HYPOTHESES = 128
MAX_POINTS = 1000
"""Fit and check points are thinned to at most this many each, evenly spaced."""
NEAR_PERCENTILE = 40
"""Only the nearest 40% of a region's own points join the fit: its frame is among them, most of what is seen
through the glass is not."""
MIN_SUPPORT = 30
MIN_ON_GLASS = 10
MAX_IN_FRONT = 0.02
"""At most this share of a region's measured points may lie in front of its glass plane."""
MIN_FACING = 0.2
"""The plane's distance from the camera over that of its points' centre: below it the plane is seen edge-on."""
MIN_BASELINE_M = 0.05


@dataclass(frozen=True)
class PlaneEvidence:
    """A region's measured points on the floor plan (horizontal axes `across`, `along`), with their tolerances:
    `fit` the border band and nearest region points to draw planes through, `region` the region's own points."""

    across: np.ndarray
    along: np.ndarray
    fit: np.ndarray
    fit_tolerance: np.ndarray
    region: np.ndarray
    region_tolerance: np.ndarray


def plane_evidence(small: np.ndarray, depth: np.ndarray, rays: np.ndarray, up: np.ndarray) -> PlaneEvidence:
    """The evidence for one region: `small` its grid mask, `depth` and `rays` (HxWx3) on the same grid."""
    kernel = np.ones((2 * BAND_PX + 1, 2 * BAND_PX + 1), np.uint8)
    region = small.view(np.uint8)
    band = (cv2.dilate(region, kernel) > 0) & ~(cv2.erode(region, kernel) > 0) & (depth > 0)
    inside = small & (depth > 0)
    region_depth = depth[inside]
    near = inside.copy()
    if region_depth.size:
        near &= depth <= np.percentile(region_depth, NEAR_PERCENTILE)
    fit_mask = band | near
    across, along = _floor_axes(np.asarray(up, np.float64))
    fit, fit_depth = _thinned(fit_mask, depth, rays, across, along)
    checked, checked_depth = _thinned(inside, depth, rays, across, along)
    return PlaneEvidence(across, along, fit, _tolerance(fit_depth), checked, _tolerance(checked_depth))


def fit_glass_plane(evidence: PlaneEvidence) -> Plane | None:
    """The best-supported glass plane of a region, refined by least squares, or None."""
    fit = evidence.fit
    if len(fit) < MIN_SUPPORT:
        return None
    rng = np.random.default_rng(0)  # the same frame gives the same plane
    first, second = rng.integers(0, len(fit), (2, HYPOTHESES))
    direction = fit[second] - fit[first]
    length = np.linalg.norm(direction, axis=1)
    keep = length >= MIN_BASELINE_M
    if not keep.any():
        return None
    normals = (np.stack([-direction[keep, 1], direction[keep, 0]], axis=1) / length[keep, None]).astype(np.float32)
    offsets = -np.einsum("ij,ij->i", normals, fit[first[keep]])
    flip = offsets < 0
    normals[flip], offsets[flip] = -normals[flip], -offsets[flip]
    centres = (fit[first[keep]] + fit[second[keep]]) / 2
    scores, inliers = _scores(normals, offsets, centres, evidence)
    best = int(np.argmax(scores))
    if scores[best] <= 0:
        return None
    normal, offset = _refined(fit[inliers[best]])
    return _to_camera(normal, offset, evidence)


def shared_plane(evidence: PlaneEvidence, planes: list[Plane]) -> Plane | None:
    """Of other regions' planes, the one this region supports best as its glass, or None."""
    if not planes or len(evidence.fit) == 0:
        return None
    normals = np.array([[np.dot(plane[:3], evidence.across), np.dot(plane[:3], evidence.along)] for plane in planes],
                       np.float32)
    offsets = np.array([plane[3] for plane in planes], np.float32)
    on_plane = np.abs(normals @ evidence.fit.T + offsets[:, None]) <= evidence.fit_tolerance[None, :]
    centres = (on_plane @ evidence.fit) / np.maximum(on_plane.sum(axis=1), 1)[:, None]
    scores, _ = _scores(normals, offsets, centres, evidence, min_support=0)
    best = int(np.argmax(scores))
    return planes[best] if scores[best] > 0 else None


def plane_inliers(evidence: PlaneEvidence, plane: Plane) -> tuple[np.ndarray, np.ndarray]:
    """A region's fit points on `plane`, as camera-frame points at the camera's height (Nx3), and their tolerances."""
    normal = np.array([np.dot(plane[:3], evidence.across), np.dot(plane[:3], evidence.along)], np.float32)
    on = np.abs(evidence.fit @ normal + np.float32(plane[3])) <= evidence.fit_tolerance
    points = evidence.fit[on].astype(np.float64)
    return np.outer(points[:, 0], evidence.across) + np.outer(points[:, 1], evidence.along), evidence.fit_tolerance[on]


def _scores(normals: np.ndarray, offsets: np.ndarray, centres: np.ndarray, evidence: PlaneEvidence,
            min_support: int = MIN_SUPPORT) -> tuple[np.ndarray, np.ndarray]:
    """Each floor-plan line's support (0 where it cannot be the glass) and its fit inliers (K x N); `centres` are
    points of each line (its sampled pair's middle) for the facing test."""
    fit_signed = normals @ evidence.fit.T + offsets[:, None]
    inliers = np.abs(fit_signed) <= evidence.fit_tolerance[None, :]
    support = inliers.sum(axis=1)
    region_signed = normals @ evidence.region.T + offsets[:, None]
    tolerance = evidence.region_tolerance[None, :]
    in_front = (region_signed > tolerance).mean(axis=1) if evidence.region.size else np.zeros(len(normals))
    on_glass = (np.abs(region_signed) <= tolerance).sum(axis=1)
    facing = offsets >= MIN_FACING * np.linalg.norm(centres, axis=1)
    valid = (support >= min_support) & (in_front <= MAX_IN_FRONT) & (on_glass >= MIN_ON_GLASS) & facing
    return np.where(valid, support + on_glass, 0), inliers


def _refined(points: np.ndarray) -> tuple[np.ndarray, float]:
    """The least-squares floor-plan line through inliers, as (unit normal, offset) with the camera on its + side."""
    points = points.astype(np.float64)
    centre = points.mean(axis=0)
    normal = np.linalg.svd(points - centre, full_matrices=False)[2][-1]
    offset = -float(normal @ centre)
    return (normal, offset) if offset > 0 else (-normal, -offset)


def _to_camera(normal: np.ndarray, offset: float, evidence: PlaneEvidence) -> Plane:
    a, b, c = (float(v) for v in normal[0] * evidence.across + normal[1] * evidence.along)
    return (a, b, c, float(offset))


def _floor_axes(up: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Two horizontal unit axes in the camera frame: the camera's x levelled, and the level forward."""
    across = np.array([1.0, 0.0, 0.0]) - up[0] * up
    across /= np.linalg.norm(across)
    return across, np.cross(up, across)


def _thinned(mask: np.ndarray, depth: np.ndarray, rays: np.ndarray, across: np.ndarray,
             along: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Floor-plan coordinates and depths of at most MAX_POINTS of the masked pixels, evenly spaced."""
    rows, columns = np.nonzero(mask)
    step = max(1, len(rows) // MAX_POINTS)
    rows, columns = rows[::step], columns[::step]
    z = depth[rows, columns].astype(np.float32)
    points = rays[rows, columns] * z[:, None]
    axes = np.stack([across, along], axis=1).astype(np.float32)
    return points @ axes, z


def _tolerance(depth: np.ndarray) -> np.ndarray:
    return TOLERANCE_M + 3 * NOISE_PER_M2 * np.square(depth)
