"""Room shells: floor, ceiling and walls with openings, and the outdoor backdrop seen through windows."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from t4t_ar.sources.synthetic.primitives import box, sphere
from t4t_ar.sources.synthetic.scene import Part, parts

WALL_THICKNESS = 0.12


@dataclass(frozen=True)
class Opening:
    """A hole in a wall: `offset` of its centre along the wall, its width, and its bottom and top heights."""

    offset: float
    width: float
    bottom: float
    top: float


def wall(start: Sequence[float], end: Sequence[float], height: float, material: str = "painted wall",
         openings: Sequence[Opening] = ()) -> list[Part]:
    """A straight wall between two floor points (x, y), with rectangular openings cut out."""
    a, b = np.asarray(start, dtype=float), np.asarray(end, dtype=float)
    length = float(np.linalg.norm(b - a))
    yaw = float(np.arctan2(b[1] - a[1], b[0] - a[0]))
    t = WALL_THICKNESS
    pieces, cursor = [], -t / 2
    for hole in sorted(openings, key=lambda o: o.offset):
        left, right = hole.offset - hole.width / 2, hole.offset + hole.width / 2
        pieces.append((cursor, left, 0.0, height))
        pieces.append((left, right, 0.0, hole.bottom))
        pieces.append((left, right, hole.top, height))
        cursor = right
    pieces.append((cursor, length + t / 2, 0.0, height))
    meshes = [box((a1 - a0, t, z1 - z0), ((a0 + a1) / 2, 0, (z0 + z1) / 2)).placed((*a, 0.0), yaw)
              for a0, a1, z0, z1 in pieces if a1 - a0 > 1e-3 and z1 - z0 > 1e-3]
    return parts(meshes, material, "wall")


def room(x0: float, y0: float, x1: float, y1: float, height: float, floor: str, walls: str = "painted wall",
         ceiling: str = "ceiling", openings: Mapping[str, Sequence[Opening]] | None = None,
         omit: Sequence[str] = ()) -> list[Part]:
    """A box room; `openings` keys "south" (y0), "north" (y1), "west" (x0), "east" (x1) list wall holes.

    Walls named in `omit` are left out, for rooms that share a wall with a neighbour.
    """
    openings = openings or {}
    width, depth = x1 - x0, y1 - y0
    # Slabs end under the walls' middles, so neighbouring rooms' floors meet without overlapping.
    margin = WALL_THICKNESS / 2
    slab = [box((width + 2 * margin, depth + 2 * margin, 0.1), ((x0 + x1) / 2, (y0 + y1) / 2, z))
            for z in (-0.05, height + 0.05)]
    ends = {"south": ((x0, y0), (x1, y0)), "north": ((x0, y1), (x1, y1)),
            "west": ((x0, y0), (x0, y1)), "east": ((x1, y0), (x1, y1))}
    shell = parts(slab[0], floor, "floor") + parts(slab[1], ceiling, "ceiling")
    for side, (a, b) in ends.items():
        if side not in omit:
            shell += wall(a, b, height, walls, openings.get(side, ()))
    return shell


def outdoors(rng: np.random.Generator, centre: Sequence[float], radius: float = 60.0) -> list[Part]:
    """Ground, buildings, trees and a sky dome around `centre`, for views out of windows."""
    cx, cy = centre
    ground = box((2 * radius, 2 * radius, 0.1), (cx, cy, -0.4))
    sky = [box((2 * radius, 1.0, radius), (cx, cy + s * radius, radius / 2 - 1)) for s in (-1, 1)]
    sky += [box((1.0, 2 * radius, radius), (cx + s * radius, cy, radius / 2 - 1)) for s in (-1, 1)]
    sky.append(box((2 * radius, 2 * radius, 1.0), (cx, cy, radius - 1)))
    buildings, trees, crowns = [], [], []
    for angle in rng.uniform(0, 2 * np.pi, 14):
        distance = rng.uniform(25, 45)
        size = rng.uniform((8, 8, 8), (20, 20, 35))
        x, y = cx + distance * np.cos(angle), cy + distance * np.sin(angle)
        buildings.append(box(size, (x, y, size[2] / 2 - 0.4)))
    for angle in rng.uniform(0, 2 * np.pi, 24):
        distance = rng.uniform(10, 20)
        x, y = cx + distance * np.cos(angle), cy + distance * np.sin(angle)
        trunk = rng.uniform(2.5, 4)
        trees.append(box((0.3, 0.3, trunk), (x, y, trunk / 2 - 0.4)))
        crowns.append(sphere(rng.uniform(1.2, 2.2), (x, y, trunk + 0.6), 8, 12))
    return (parts(ground, "grass", "wall") + parts(sky, "sky", "wall") + parts(buildings, "facade", "wall")
            + parts(trees, "walnut", "wall") + parts(crowns, "plant", "wall", smooth=True))
