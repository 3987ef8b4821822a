"""The `random` scene: a seeded room of random size and finish with a random mix of every kind of object."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from t4t_ar.sources.synthetic import objects as ob
from t4t_ar.sources.synthetic.rooms import WALL_THICKNESS, Opening, outdoors, room
from t4t_ar.sources.synthetic.scene import Light, Part, Scene
from t4t_ar.sources.synthetic.tabletop import glassware_on

FLOORS = ("tile floor", "dark tile floor", "wood floor", "carpet")
WALLS = ("painted wall", "blue wall", "warm wall")
CLEARANCE = 0.55
"""Free space kept on each side of the walking path, metres."""


class _Floorplan:
    """Free floor and wall space: circles already taken, and the walker's path that must stay clear."""

    def __init__(self, width: float, depth: float, path: np.ndarray) -> None:
        self.width, self.depth, self.path = width, depth, path
        self.taken: list[tuple[float, float, float]] = []
        self.wall_spans: dict[str, list[tuple[float, float]]] = {s: [] for s in ("south", "north", "west", "east")}

    def _path_distance(self, x: float, y: float) -> float:
        a, b = self.path[:-1], self.path[1:]
        ab = b - a
        s = np.clip(((np.array([x, y]) - a) * ab).sum(1) / np.maximum((ab * ab).sum(1), 1e-9), 0, 1)
        return float(np.min(np.linalg.norm(a + ab * s[:, None] - (x, y), axis=1)))

    def free(self, x: float, y: float, radius: float) -> bool:
        """Whether a circle of `radius` at (x, y) is inside the room, off the path and clear of other things."""
        inside = radius < x < self.width - radius and radius < y < self.depth - radius
        clear = all(np.hypot(x - tx, y - ty) > radius + tr for tx, ty, tr in self.taken)
        return inside and clear and self._path_distance(x, y) > radius + CLEARANCE

    def take(self, x: float, y: float, radius: float) -> None:
        """Marks a circle as used."""
        self.taken.append((x, y, radius))

    def wall_free(self, side: str, a: float, b: float) -> bool:
        """Whether the stretch [a, b] along a wall is unused."""
        return all(b < s0 or a > s1 for s0, s1 in self.wall_spans[side])

    def find(self, rng: np.random.Generator, radius: float, tries: int = 40) -> tuple[float, float] | None:
        """A random free floor position for a circle of `radius`, or None."""
        for _ in range(tries):
            x, y = rng.uniform(0, self.width), rng.uniform(0, self.depth)
            if self.free(x, y, radius):
                self.take(x, y, radius)
                return x, y
        return None


def _wall_point(plan: _Floorplan, side: str, offset: float, inset: float) -> tuple[float, float, float]:
    """Floor point `inset` metres off a wall at `offset` along it, and the yaw that faces into the room."""
    t = WALL_THICKNESS / 2 + inset
    return {
        "south": (offset, t, 0.0), "north": (offset, plan.depth - t, np.pi),
        "west": (t, offset, -np.pi / 2), "east": (plan.width - t, offset, np.pi / 2),
    }[side]


def _wall_length(plan: _Floorplan, side: str) -> float:
    return plan.width if side in ("south", "north") else plan.depth


def _against_wall(rng: np.random.Generator, plan: _Floorplan, width: float, depth: float, tries: int = 30
                  ) -> tuple[float, float, float] | None:
    """A free spot for something `width` wide and `depth` deep standing against a random wall."""
    for _ in range(tries):
        side = str(rng.choice(list(plan.wall_spans)))
        offset = rng.uniform(width / 2 + 0.2, _wall_length(plan, side) - width / 2 - 0.2)
        x, y, yaw = _wall_point(plan, side, offset, depth / 2)
        radius = max(width, depth) / 2
        if plan.wall_free(side, offset - width / 2, offset + width / 2) and plan.free(x, y, radius * 0.8):
            plan.wall_spans[side].append((offset - width / 2, offset + width / 2))
            plan.take(x, y, radius * 0.8)
            return x, y, yaw
    return None


def _table_with_glass(rng: np.random.Generator, plan: _Floorplan) -> list[Part]:
    size = (rng.uniform(1.0, 1.8), rng.uniform(0.7, 1.0), rng.uniform(0.72, 0.78))
    spot = plan.find(rng, np.hypot(size[0], size[1]) / 2 + 0.45)
    if spot is None:
        return []
    x, y = spot
    found = ob.table((x, y), 0.0, size, str(rng.choice(["oak", "walnut", "white laminate"])))
    found += glassware_on(rng, (x, y), (size[0] - 0.1, size[1] - 0.3), size[2], int(rng.integers(2, 6)))
    for sx in (-1, 1):
        if rng.random() < 0.7:
            found += ob.chair((x + sx * size[0] / 4, y + size[1] / 2 + 0.25), np.pi)
    return found


def _windows(rng: np.random.Generator, plan: _Floorplan, height: float) -> tuple[dict[str, list[Opening]], list[Part]]:
    openings: dict[str, list[Opening]] = {}
    frames: list[Part] = []
    for side in ("north", "east", "west"):
        if rng.random() < 0.4 and side != "north":
            continue
        length = _wall_length(plan, side)
        for offset in rng.uniform(1.2, length - 1.2, int(rng.integers(1, 3))):
            width, top = rng.uniform(1.0, 1.8), min(height - 0.3, rng.uniform(2.0, 2.4))
            if not plan.wall_free(side, offset - width / 2 - 0.1, offset + width / 2 + 0.1):
                continue
            bottom = rng.uniform(0.8, 1.1)
            plan.wall_spans[side].append((offset - width / 2, offset + width / 2))
            openings.setdefault(side, []).append(Opening(float(offset), width, bottom, top))
            x, y, yaw = _wall_point(plan, side, float(offset), -WALL_THICKNESS / 2)
            frames += ob.window((x, y, (bottom + top) / 2), yaw + np.pi, width, top - bottom, int(rng.integers(0, 3)))
    return openings, frames


def _glass_partition(rng: np.random.Generator, plan: _Floorplan, height: float) -> list[Part]:
    """A glass wall across the far end of the room with a glass door in it, clear of the path's end."""
    y = plan.path[-1, 1] + rng.uniform(0.9, 1.3)
    if y > plan.depth - 1.2:
        return []
    door_x = float(np.clip(plan.path[-1, 0] + rng.uniform(-0.3, 0.3), 1.2, plan.width - 1.2))
    for x in np.arange(0.2, plan.width, 0.4):
        plan.take(float(x), y, 0.25)
    return (ob.glass_wall((0.0, y), (plan.width, y), height, gaps=[(door_x - 0.5, 1.0)])
            + ob.glass_door((door_x, y), 0.0, 1.0, 2.2))


def _furnish(rng: np.random.Generator, plan: _Floorplan, height: float) -> list[Part]:
    """A random selection of everything the other scenes hold."""
    found: list[Part] = []
    wall_items: list[tuple[float, float, Callable[[float, float, float], list[Part]]]] = [
        (1.1, 0.36, lambda x, y, a: ob.bookcase((x, y), a, 1.0, rng.uniform(1.6, 2.2))),
        (0.8, 0.72, lambda x, y, a: ob.freezer((x, y), rng, a)),
        (1.0, 0.45, lambda x, y, a: ob.fish_tank((x, y), rng, a)),
        (0.9, 0.1, lambda x, y, a: ob.wooden_door((x, y), a)),
        (1.6, 0.05, lambda x, y, a: ob.board((x, y, 1.45), a, 1.5, 1.0, str(rng.choice(["whiteboard", "corkboard"])))),
        (1.0, 0.05, lambda x, y, a: ob.glass_shelf((x, y), a, 1.0, (1.2, 1.55))
         + glassware_on(rng, (x, y), (0.3, 0.05), 1.206, 1, [0])),
        (2.0, 0.9, lambda x, y, a: ob.sofa((x, y), a, 2.0, str(rng.choice(["fabric", "red fabric", "leather"])))),
    ]
    for index in rng.permutation(len(wall_items)):
        width, depth, build = wall_items[index]
        if rng.random() < 0.8 and (spot := _against_wall(rng, plan, width, depth)) is not None:
            found += build(*spot)
    for _ in range(int(rng.integers(1, 3))):
        found += _table_with_glass(rng, plan)
    floor_items: list[tuple[float, Callable[[float, float], list[Part]]]] = [
        (0.35, lambda x, y: ob.plant((x, y), rng)),
        (0.4, lambda x, y: ob.cartons((x, y), rng, rng.uniform(0, np.pi))),
        (0.2, lambda x, y: ob.waste_bin((x, y))),
        (0.35, lambda x, y: ob.chair((x, y), rng.uniform(-np.pi, np.pi))),
        (0.3, lambda x, y: ob.column((x, y), height, 0.4, round_=bool(rng.random() < 0.5))),
    ]
    for _ in range(int(rng.integers(4, 8))):
        radius, build = floor_items[int(rng.integers(len(floor_items)))]
        if (spot := plan.find(rng, radius)) is not None:
            found += build(*spot)
    for y in rng.uniform(1.0, plan.depth - 1.0, int(rng.integers(0, 3))):
        found += ob.beam((0.0, y), (plan.width, y), height)
    return found


def random_room(rng: np.random.Generator) -> Scene:
    """A room of random size and materials with a random mix of furniture, fittings and glass."""
    width, depth, height = rng.uniform(5.5, 9.0), rng.uniform(7.0, 10.0), rng.uniform(2.6, 3.3)
    start = (rng.uniform(1.5, width - 1.5), 0.7)
    end = (rng.uniform(1.5, width - 1.5), depth - rng.uniform(2.6, 3.4))
    path = np.array([start, ((start[0] + end[0]) / 2 + rng.uniform(-0.5, 0.5), (start[1] + end[1]) / 2), end])
    plan = _Floorplan(width, depth, path)
    scene = Scene("random", pitch_deg=float(rng.uniform(5, 14)), ambient=tuple(rng.uniform(0.29, 0.35, 3)))
    openings, frames = _windows(rng, plan, height)
    scene.add(room(0.0, 0.0, width, depth, height, str(rng.choice(FLOORS)), str(rng.choice(WALLS)), openings=openings))
    scene.add(frames)
    if openings:
        scene.backdrop.extend(outdoors(rng, (width / 2, depth / 2)))
    if rng.random() < 0.6:
        scene.add(_glass_partition(rng, plan, height))
    scene.add(_furnish(rng, plan, height))
    for x, y in ((width * 0.3, depth * 0.3), (width * 0.7, depth * 0.7), (width * 0.5, depth * 0.5)):
        scene.add(ob.ceiling_light((x, y), height, (0.6, 0.6)))
    scene.lights = [Light((width * 0.5, depth * 0.45, height - 0.3), strength=1.1),
                    Light((width * 0.3, depth * 0.8, height - 0.3), strength=0.6)]
    scene.path = path
    return scene
