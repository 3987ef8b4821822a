"""Free floor and wall space of a generated room: what is taken, and the walker's path that must stay clear."""

from __future__ import annotations

import numpy as np

from t4t_ar.sources.synthetic.rooms import WALL_THICKNESS

SIDES = ("south", "north", "west", "east")
CLEARANCE = 0.55
"""Free space kept on each side of the walking path, metres."""


class Floorplan:
    """Free floor and wall space: circles already taken, and the walker's path that must stay clear."""

    def __init__(self, width: float, depth: float, path: np.ndarray) -> None:
        self.width, self.depth, self.path = width, depth, path
        self.taken: list[tuple[float, float, float]] = []
        self.blocked: set[str] = set()
        """Walls nothing may stand against (glass, or open to another room)."""
        self.wall_spans: dict[str, list[tuple[float, float]]] = {s: [] for s in SIDES}

    def _path_distance(self, x: float, y: float) -> float:
        a, b = self.path[:-1], self.path[1:]
        ab = b - a
        s = np.clip(((np.array([x, y]) - a) * ab).sum(1) / np.maximum((ab * ab).sum(1), 1e-9), 0, 1)
        return float(np.min(np.linalg.norm(a + ab * s[:, None] - (x, y), axis=1)))

    def free(self, x: float, y: float, radius: float, inside: bool = True) -> bool:
        """Whether a circle of `radius` at (x, y) is inside the room (unless told not to check), off the path and
        clear of other things."""
        inside = not inside or (radius < x < self.width - radius and radius < y < self.depth - radius)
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


def wall_point(plan: Floorplan, side: str, offset: float, inset: float) -> tuple[float, float, float]:
    """Floor point `inset` metres off a wall at `offset` along it, and the yaw that faces into the room."""
    t = WALL_THICKNESS / 2 + inset
    return {
        "south": (offset, t, 0.0), "north": (offset, plan.depth - t, np.pi),
        "west": (t, offset, -np.pi / 2), "east": (plan.width - t, offset, np.pi / 2),
    }[side]


def wall_length(plan: Floorplan, side: str) -> float:
    """The length of one of the room's walls."""
    return plan.width if side in ("south", "north") else plan.depth


def against_wall(rng: np.random.Generator, plan: Floorplan, width: float, depth: float, tries: int = 30
                  ) -> tuple[float, float, float] | None:
    """A free spot for something `width` wide and `depth` deep standing against a random wall."""
    radius = max(depth / 2, 0.15)
    for _ in range(tries):
        side = str(rng.choice(list(plan.wall_spans)))
        if wall_length(plan, side) < width + 0.4:
            continue
        offset = rng.uniform(width / 2 + 0.2, wall_length(plan, side) - width / 2 - 0.2)
        x, y, yaw = wall_point(plan, side, offset, depth / 2)
        if side in plan.blocked or not plan.wall_free(side, offset - width / 2, offset + width / 2):
            continue
        # The footprint as a row of circles along the wall, each clear of the path and of other things.
        stations = np.linspace(offset - width / 2 + radius, offset + width / 2 - radius, max(1, int(width / radius)))
        footprint = [wall_point(plan, side, float(s), depth / 2)[:2] for s in np.atleast_1d(stations)]
        if all(plan.free(fx, fy, radius, inside=False) for fx, fy in footprint):
            plan.wall_spans[side].append((offset - width / 2, offset + width / 2))
            for fx, fy in footprint:
                plan.take(fx, fy, radius)
            return x, y, yaw
    return None




def beside_path(rng: np.random.Generator, plan: Floorplan, radius: float, tries: int = 30
                ) -> tuple[float, float] | None:
    """A free floor spot for a circle of `radius` just clear of the walker's path, where it will be seen close up."""
    for _ in range(tries):
        segment = int(rng.integers(len(plan.path) - 1))
        a, b = plan.path[segment], plan.path[segment + 1]
        along = a + (b - a) * rng.uniform(0.1, 0.9)
        direction = (b - a) / max(float(np.linalg.norm(b - a)), 1e-9)
        normal = np.array([-direction[1], direction[0]]) * rng.choice([-1.0, 1.0])
        x, y = along + normal * (radius + CLEARANCE + rng.uniform(0.05, 0.5))
        if plan.free(float(x), float(y), radius):
            plan.take(float(x), float(y), radius)
            return float(x), float(y)
    return None
