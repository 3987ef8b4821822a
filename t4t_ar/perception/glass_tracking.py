"""Glass tracking: glass planes kept in the world from frame to frame, so that glass stays where it stands.

A frame's fitted glass planes (`glass_planes`), put into the world by the camera's pose, are matched to the planes
already tracked: a compatible kind of glass (`COMPATIBLE`), normals within MATCH_DEG, the fit within MATCH_M of the
tracked plane where its region lies, and extents that overlap. A matched fit refines its plane: the plane is the
least-squares line on the floor plan through the points on every fit matched so far (each weighted by one over the
square of its depth noise), kept as sums, so that many points, near ones and far apart ones count most: a glass wall
seen across its width from afar pins its direction as well as a door seen close. A plane matched in CONFIRM_FRAMES
frames is confirmed, and from then on a region that lies on it is filled with it, put back into the camera frame.

A region sees a confirmed plane of a compatible kind when its rays meet the plane within the plane's extent. Such a
region uses the plane even when its own fit lies elsewhere (or it has none), and a fit that matches no confirmed
plane the region sees is taken for a wrong fit and ignored: it neither moves the plane nor starts another there. A
network's labels spill onto what stands before the glass, a sofa, a column, the floor, and a fit to those is as well
supported by depth as the glass's frame: depth alone cannot tell it from new glass before the old. Only where no
confirmed plane is seen does an unmatched fit start a new, tentative plane. At most MAX_PLANES are kept; a tentative
plane is dropped after TENTATIVE_FRAMES frames unseen, a confirmed one after FORGET_FRAMES. Everything follows the
order of the frames and of their regions, so the same frames give the same planes.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from t4t_ar.perception.glass_planes import Plane, PlaneEvidence, plane_inliers

COMPATIBLE: frozenset[frozenset[str]] = frozenset({
    frozenset({"glass door", "glass wall"}), frozenset({"window", "glass wall"})})
"""Kinds of glass that may share a plane besides their own: doors and windows are set into glass walls, and a
network calls either a glass wall now and then."""
MATCH_DEG = 5.0
MATCH_M = 0.15
"""A fit matches a tracked plane when their normals are within MATCH_DEG and the fit's region centre on its plane
lies within MATCH_M of the tracked plane."""
EXTENT_MARGIN_M = 0.5
"""Extents (along the plane and in height) overlap when they come within this of each other."""
CONFIRM_FRAMES = 3
MAX_PLANES = 32
TENTATIVE_FRAMES = 30
FORGET_FRAMES = 900
"""Frames unseen after which a tentative plane, and a confirmed one (30 s at 30 fps), are dropped."""
MAX_RAYS = 1000
"""A region's rays are thinned to at most this many for its extent on a plane."""
MAX_RANGE_M = 15.0


@dataclass(frozen=True)
class RegionGlass:
    """One glass region as the tracker takes it: kind of glass, rays of (some of) its pixels (camera frame, Nx3),
    evidence and its own fit."""

    kind: str
    rays: np.ndarray
    evidence: PlaneEvidence
    fit: Plane | None


@dataclass(frozen=True)
class _Sighting:
    """A fit in the world: floor-plan line normal . (x, y) + offset = 0, its region's extent (the floor-plan points
    at either end, 2x2, and the height span), its region's middle on the plane (x, y), and the weighted sums of its
    points on the floor plan: weight, sum of w p (2) and of w p p^T (2x2)."""

    normal: np.ndarray
    offset: float
    ends: np.ndarray
    height: tuple[float, float]
    centre: np.ndarray
    weight: float
    first: np.ndarray
    second: np.ndarray


@dataclass
class TrackedPlane:
    """A glass plane in the world: the vertical plane normal . (x, y) + offset = 0 (unit floor-plan normal), its
    extent along the plane (along (-normal_y, normal_x)) and in height, and the evidence behind it."""

    id: int
    kind: str
    normal: np.ndarray
    offset: float
    along: tuple[float, float]
    height: tuple[float, float]
    weight: float
    frames: int
    last_frame: int
    _first: np.ndarray = field(repr=False, default_factory=lambda: np.zeros(2))
    _second: np.ndarray = field(repr=False, default_factory=lambda: np.zeros((2, 2)))

    @property
    def confirmed(self) -> bool:
        """True once matched in CONFIRM_FRAMES frames."""
        return self.frames >= CONFIRM_FRAMES

    def in_camera(self, world_from_camera: np.ndarray) -> Plane:
        """The plane in the camera frame, its normal towards the camera."""
        rotation, translation = world_from_camera[:3, :3], world_from_camera[:3, 3]
        normal = np.array([self.normal[0], self.normal[1], 0.0])
        camera = rotation.T @ normal
        offset = self.offset + float(normal @ translation)
        sign = 1.0 if offset >= 0 else -1.0
        return (float(sign * camera[0]), float(sign * camera[1]), float(sign * camera[2]), sign * offset)

    def add(self, sighting: _Sighting, frame: int) -> None:
        """Refines the plane by a matching fit (the weighted least-squares line through all their points), and
        joins its extent."""
        self.weight += sighting.weight
        self._first += sighting.first
        self._second += sighting.second
        centre = self._first / self.weight
        scatter = self._second / self.weight - np.outer(centre, centre)
        normal = np.linalg.eigh(scatter)[1][:, 0]  # the direction of least spread
        if normal @ self.normal < 0:
            normal = -normal
        self.normal, self.offset = normal, -float(normal @ centre)
        along = _along(sighting.ends, self.normal)
        self.along = (min(self.along[0], float(along.min())), max(self.along[1], float(along.max())))
        self.height = (min(self.height[0], sighting.height[0]), max(self.height[1], sighting.height[1]))
        if frame != self.last_frame:
            self.frames += 1
        self.last_frame = frame


class GlassTracker:
    """The glass planes of one stream of frames, in the world; `update` once a frame, regions in a fixed order."""

    def __init__(self, max_planes: int = MAX_PLANES) -> None:
        self.max_planes = max_planes
        self.planes: list[TrackedPlane] = []
        self._frame = 0
        self._next_id = 0

    def update(self, regions: Sequence[RegionGlass],
               world_from_camera: np.ndarray) -> list[tuple[Plane | None, int | None]]:
        """Each region's plane to fill it with (camera frame) and the id of the tracked plane it is, if any."""
        self._frame += 1
        pose = np.asarray(world_from_camera, np.float64)
        chosen = [self._resolve(region, pose) for region in regions]
        self._forget()
        return chosen

    def _resolve(self, region: RegionGlass, pose: np.ndarray) -> tuple[Plane | None, int | None]:
        seen = [plane for plane in self.planes if plane.confirmed and _compatible(plane.kind, region.kind)
                and _sees(plane, region, pose)]
        sighting = None if region.fit is None else _sighting(region, pose)
        match = None if sighting is None else self._match(sighting, region.kind)
        if match is not None and sighting is not None and (match.confirmed or not seen):
            match.add(sighting, self._frame)
        elif sighting is not None and not seen:
            match = self._start(region.kind, sighting)
        if match is None or not match.confirmed:
            match = max(seen, key=lambda plane: plane.weight, default=None)
        if match is None:
            return region.fit, None
        match.last_frame = self._frame
        return match.in_camera(pose), match.id

    def _match(self, sighting: _Sighting, kind: str) -> TrackedPlane | None:
        """The tracked plane the fit lies in (the nearest of several), or None."""
        best, best_gap = None, MATCH_M
        for plane in self.planes:
            if not _compatible(plane.kind, kind):
                continue
            if abs(float(plane.normal @ sighting.normal)) < np.cos(np.radians(MATCH_DEG)):
                continue
            gap = abs(float(plane.normal @ sighting.centre) + plane.offset)
            along = _along(sighting.ends, plane.normal)
            if gap <= best_gap and _overlap(plane.along, (float(along.min()), float(along.max()))) \
                    and _overlap(plane.height, sighting.height):
                best, best_gap = plane, gap
        return best

    def _start(self, kind: str, sighting: _Sighting) -> TrackedPlane:
        along = _along(sighting.ends, sighting.normal)
        plane = TrackedPlane(self._next_id, kind, sighting.normal, sighting.offset,
                             (float(along.min()), float(along.max())), sighting.height, 0.0, 0, -1)
        self._next_id += 1
        plane.add(sighting, self._frame)
        self.planes.append(plane)
        if len(self.planes) > self.max_planes:
            # The least evidence goes first: tentative before confirmed, then the longest unseen, then the lightest.
            self.planes.remove(min(self.planes, key=lambda p: (p.confirmed, p.last_frame, p.weight, -p.id)))
        return plane

    def _forget(self) -> None:
        self.planes = [plane for plane in self.planes
                       if self._frame - plane.last_frame <= (FORGET_FRAMES if plane.confirmed else TENTATIVE_FRAMES)]


def _compatible(first: str, second: str) -> bool:
    return first == second or frozenset({first, second}) in COMPATIBLE


def _sighting(region: RegionGlass, pose: np.ndarray) -> _Sighting | None:
    """The region's own fit in the world with its extent and its points, None when its rays do not meet the plane
    or hardly any of its points lie on it."""
    fit = region.fit
    if fit is None:
        return None
    world = _on_plane(region.rays, fit, pose)
    if world is None:
        return None
    rotation, translation = pose[:3, :3], pose[:3, 3]
    normal = rotation @ np.asarray(fit[:3], np.float64)
    scale = float(np.linalg.norm(normal[:2]))
    if scale < 0.5:  # not vertical in the world: fitted with another pose's up
        return None
    offset = (fit[3] - float(normal @ translation)) / scale
    normal = normal[:2] / scale
    along = _along(world, normal)
    order = np.argsort(along, kind="stable")
    last = len(order) - 1
    ends = world[order[[int(0.02 * last), int(0.98 * last)]], :2]
    camera, tolerance = plane_inliers(region.evidence, fit)
    if len(camera) < 2:
        return None
    points = (camera @ rotation.T + translation)[:, :2]
    weights = 1.0 / np.square(tolerance.astype(np.float64))
    return _Sighting(normal, float(offset), ends, _span(world[:, 2]), np.median(world[:, :2], axis=0),
                     float(weights.sum()), weights @ points, (points * weights[:, None]).T @ points)


def _sees(plane: TrackedPlane, region: RegionGlass, pose: np.ndarray) -> bool:
    """Whether the region's rays meet the tracked plane within its extent."""
    world = _on_plane(region.rays, plane.in_camera(pose), pose)
    return world is not None and _overlap(plane.along, _span(_along(world, plane.normal))) \
        and _overlap(plane.height, _span(world[:, 2]))


def _on_plane(rays: np.ndarray, plane: Plane, pose: np.ndarray) -> np.ndarray | None:
    """World points where (thinned) rays meet the plane in front of the camera and within range, or None."""
    rays = rays[:: max(1, len(rays) // MAX_RAYS)]
    facing = rays @ np.asarray(plane[:3], np.float32)
    meets = facing < 0
    if not meets.any():
        return None
    depth = -np.float32(plane[3]) / facing[meets]
    near = depth < MAX_RANGE_M
    if not near.any():
        return None
    camera = rays[meets][near] * depth[near, None]
    return camera.astype(np.float64) @ pose[:3, :3].T + pose[:3, 3]


def _along(points: np.ndarray, normal: np.ndarray) -> np.ndarray:
    """Position along a floor-plan line of the given normal, of world points (or floor-plan points)."""
    return points[..., 0] * -normal[1] + points[..., 1] * normal[0]


def _span(values: np.ndarray) -> tuple[float, float]:
    """The 2nd to 98th percentile of values (nearest rank)."""
    ordered = np.sort(values)
    last = len(ordered) - 1
    return float(ordered[int(0.02 * last)]), float(ordered[int(0.98 * last)])


def _overlap(first: tuple[float, float], second: tuple[float, float]) -> bool:
    return first[0] - EXTENT_MARGIN_M <= second[1] and second[0] - EXTENT_MARGIN_M <= first[1]
