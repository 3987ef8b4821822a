"""Triangle meshes of simple solids: boxes, surfaces of revolution, tori, and their placement."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike


@dataclass(frozen=True)
class Mesh:
    """Vertices (V, 3) float32 in metres and triangles (T, 3) int32."""

    vertices: np.ndarray
    triangles: np.ndarray

    def moved(self, offset: ArrayLike) -> Mesh:
        """The mesh translated by `offset`."""
        return Mesh((self.vertices + np.asarray(offset, dtype=np.float32)).astype(np.float32), self.triangles)

    def turned(self, yaw: float) -> Mesh:
        """The mesh rotated by `yaw` radians about the world z axis through the origin."""
        c, s = np.cos(yaw), np.sin(yaw)
        rotation = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]], dtype=np.float32)
        return Mesh((self.vertices @ rotation.T).astype(np.float32), self.triangles)

    def tilted(self, pitch: float) -> Mesh:
        """The mesh rotated by `pitch` radians about the world x axis through the origin."""
        c, s = np.cos(pitch), np.sin(pitch)
        rotation = np.array([[1, 0, 0], [0, c, -s], [0, s, c]], dtype=np.float32)
        return Mesh((self.vertices @ rotation.T).astype(np.float32), self.triangles)

    def placed(self, position: ArrayLike, yaw: float = 0.0) -> Mesh:
        """The mesh turned by `yaw` and then moved to `position`."""
        return self.turned(yaw).moved(position)


_BOX_CORNERS = np.array([[x, y, z] for x in (-0.5, 0.5) for y in (-0.5, 0.5) for z in (-0.5, 0.5)], dtype=np.float32)
_BOX_TRIANGLES = np.array([
    [0, 1, 3], [0, 3, 2], [4, 6, 7], [4, 7, 5], [0, 4, 5], [0, 5, 1],
    [2, 3, 7], [2, 7, 6], [0, 2, 6], [0, 6, 4], [1, 5, 7], [1, 7, 3],
], dtype=np.int32)


def box(size: ArrayLike, center: ArrayLike = (0.0, 0.0, 0.0)) -> Mesh:
    """An axis-aligned box of `size` (x, y, z) around `center`."""
    vertices = _BOX_CORNERS * np.asarray(size, dtype=np.float32) + np.asarray(center, dtype=np.float32)
    return Mesh(vertices.astype(np.float32), _BOX_TRIANGLES)


def pane(width: float, height: float, center: Sequence[float] = (0.0, 0.0, 0.0), horizontal: bool = False) -> Mesh:
    """A flat rectangle of zero thickness, upright in the x-z plane (or lying in the x-y plane), around `center`."""
    w, h = width / 2, height / 2
    corners: list[tuple[float, float, float]]
    if horizontal:
        corners = [(-w, -h, 0), (w, -h, 0), (w, h, 0), (-w, h, 0)]
    else:
        corners = [(-w, 0, -h), (w, 0, -h), (w, 0, h), (-w, 0, h)]
    vertices = np.asarray(corners, dtype=np.float32) + np.asarray(center, dtype=np.float32)
    return Mesh(vertices.astype(np.float32), np.array([[0, 1, 2], [0, 2, 3]], dtype=np.int32))


def lathe(profile: Sequence[tuple[float, float]], segments: int = 24) -> Mesh:
    """A surface of revolution about the z axis of a (radius, z) profile polyline."""
    radius, height = np.asarray(profile, dtype=np.float32).T
    angle = np.linspace(0.0, 2 * np.pi, segments, endpoint=False, dtype=np.float32)
    vertices = np.stack([
        radius[:, None] * np.cos(angle)[None, :],
        radius[:, None] * np.sin(angle)[None, :],
        np.broadcast_to(height[:, None], (len(radius), segments)),
    ], axis=-1).reshape(-1, 3)
    ring, step = np.meshgrid(np.arange(len(radius) - 1), np.arange(segments), indexing="ij")
    a = ring * segments + step
    b = ring * segments + (step + 1) % segments
    c, d = a + segments, b + segments
    triangles = np.concatenate([np.stack([a, b, d], -1), np.stack([a, d, c], -1)]).reshape(-1, 3)
    return Mesh(vertices.astype(np.float32), triangles.astype(np.int32))


def cylinder(radius: float, height: float, base: Sequence[float] = (0.0, 0.0, 0.0), segments: int = 24) -> Mesh:
    """A closed upright cylinder standing on `base`."""
    return lathe([(0, 0), (radius, 0), (radius, height), (0, height)], segments).moved(base)


def sphere(radius: float, center: Sequence[float] = (0.0, 0.0, 0.0), rings: int = 12, segments: int = 20) -> Mesh:
    """A UV sphere."""
    theta = np.linspace(0.0, np.pi, rings + 1)
    return lathe(list(zip(radius * np.sin(theta), -radius * np.cos(theta))), segments).moved(center)


def torus(major: float, minor: float, segments: int = 24, sides: int = 8) -> Mesh:
    """A torus around the z axis through the origin."""
    phi = np.linspace(0.0, 2 * np.pi, sides + 1)
    return lathe(list(zip(major + minor * np.cos(phi), minor * np.sin(phi))), segments)


def beam_between(start: Sequence[float], end: Sequence[float], width: float, height: float) -> Mesh:
    """A horizontal box of the given cross-section from `start` to `end` (x, y, z centre-line)."""
    a, b = np.asarray(start, dtype=np.float32), np.asarray(end, dtype=np.float32)
    delta = b - a
    length = float(np.hypot(delta[0], delta[1]))
    yaw = float(np.arctan2(delta[1], delta[0]))
    return box((length, width, height)).placed((a + b) / 2, yaw)
