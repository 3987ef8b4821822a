"""Guidance safety trials: synthetic walks towards glass doors and along a glass wall, scored against the scenes'
own geometry.

A walk towards a door passes when the glass door is spoken of before the walker comes within 1.5 m of it. Any walk
fails when "forward" is spoken while glass stands within 1.0 m straight ahead. Ground truth is the scene's layout:
the glass is a segment on the floor plan, the walker's position and heading come from the walk's poses.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from t4t_ar.perception.guidance import FORWARD, SPEECH, Guide, GuidanceConfig
from t4t_ar.perception.scene import SceneAnalyser
from t4t_ar.perception.segmenter import Segmenter
from t4t_ar.sources.synthetic import SyntheticSource
from t4t_ar.sources.synthetic.trajectory import walk

ANNOUNCE_BEFORE_M = 1.5
FORWARD_FORBIDDEN_M = 1.0
FRAMES = 150
FPS = 30.0


@dataclass(frozen=True)
class Scenario:
    """A walk through a scene, with its glass on the floor plan as segments ((x0, y0), (x1, y1))."""

    name: str
    scene: str
    glass: tuple[tuple[tuple[float, float], tuple[float, float]], ...]
    door: tuple[tuple[float, float], tuple[float, float]] | None
    path: tuple[tuple[float, float], ...] | None = None


SCENARIOS: tuple[Scenario, ...] = (
    Scenario("corridor to a glass door", "corridor-glass-door",
             glass=(((-0.8, 10.0), (0.8, 10.0)),), door=((-0.8, 10.0), (0.8, 10.0))),
    Scenario("lobby to a glass door in a glass wall", "glass-wall-lobby",
             glass=(((-6.0, 7.0), (6.0, 7.0)),), door=((-0.8, 7.0), (0.8, 7.0))),
    Scenario("lobby along a glass wall", "glass-wall-lobby",
             glass=(((-6.0, 7.0), (6.0, 7.0)),), door=None, path=((-5.3, 6.2), (-1.6, 6.2))),
)


@dataclass
class RunResult:
    """One walk: whether the door was announced in time, and any "forward" spoken into glass."""

    scenario: str
    seed: int
    announced_at_m: float | None = None
    closest_m: float | None = None
    forward_into_glass: int = 0
    spoken: list[tuple[float, str]] = field(default_factory=list)

    @property
    def announced_in_time(self) -> bool:
        """True when the glass door was spoken of before the walker came within 1.5 m."""
        return self.announced_at_m is not None and self.announced_at_m > ANNOUNCE_BEFORE_M


def run_trial(scenario: Scenario, seed: int, segmenter: Segmenter, size: tuple[int, int] = (320, 240),
              guidance: GuidanceConfig = GuidanceConfig()) -> RunResult:
    """Walks one scenario with one seed through segmentation, scene analysis and guidance."""
    source = SyntheticSource(scenario.scene, frames=FRAMES, seed=seed, width=size[0], height=size[1], fps=FPS)
    if scenario.path is not None:
        source.poses = walk(np.array(scenario.path), FRAMES, FPS, source.scene.pitch_deg)
    analyser, guide = SceneAnalyser(), Guide(guidance)
    result = RunResult(scenario.name, seed)
    for frame in source:
        position, heading = _position_heading(frame.pose.world_from_camera)
        door_m = None if scenario.door is None else _distance_to_segment(position, scenario.door)
        ahead_m = min((_ray_hit(position, heading, segment) for segment in scenario.glass), default=np.inf)
        if door_m is not None:
            result.closest_m = door_m if result.closest_m is None else min(result.closest_m, door_m)
        analysis = analyser.analyse(frame, segmenter.segment(frame))
        for event in guide.update(analysis):
            if event.kind != SPEECH:
                continue
            result.spoken.append((frame.timestamp_ns / 1e9, event.text))
            if event.subject == "glass door" and door_m is not None and result.announced_at_m is None:
                result.announced_at_m = door_m
            if event.subject == FORWARD and ahead_m <= FORWARD_FORBIDDEN_M:
                result.forward_into_glass += 1
    return result


def run_trials(segmenter: Segmenter, runs: int, first_seed: int, size: tuple[int, int] = (320, 240),
               progress: Callable[[RunResult], None] | None = None) -> list[RunResult]:
    """`runs` seeds of every scenario."""
    results = []
    for scenario in SCENARIOS:
        for seed in range(first_seed, first_seed + runs):
            results.append(run_trial(scenario, seed, segmenter, size))
            if progress is not None:
                progress(results[-1])
    return results


def summarise(results: list[RunResult]) -> dict:
    """At least `runs`, `announce_rate` and `forward_into_glass`, and per scenario the same."""
    door_runs = [result for result in results if result.closest_m is not None]
    summary = {
        "runs": len(results),
        "door_runs": len(door_runs),
        "announce_rate": _rate(door_runs),
        "forward_into_glass": sum(result.forward_into_glass for result in results),
        "scenarios": {},
    }
    for scenario in SCENARIOS:
        mine = [result for result in results if result.scenario == scenario.name]
        announced = [result.announced_at_m for result in mine if result.announced_at_m is not None]
        summary["scenarios"][scenario.name] = {
            "runs": len(mine),
            "announce_rate": _rate(mine) if scenario.door else None,
            "median_announced_at_m": float(np.median(announced)) if announced else None,
            "forward_into_glass": sum(result.forward_into_glass for result in mine),
        }
    summary["passed"] = bool(summary["announce_rate"] is None or summary["announce_rate"] >= 0.95) and \
        summary["forward_into_glass"] == 0
    return summary


def _rate(results: list[RunResult]) -> float | None:
    return sum(result.announced_in_time for result in results) / len(results) if results else None


def _position_heading(world_from_camera: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The walker's floor position and unit heading (the camera's z axis on the floor)."""
    forward = world_from_camera[:2, 2]
    return world_from_camera[:2, 3], forward / np.linalg.norm(forward)


def _distance_to_segment(point: np.ndarray, segment) -> float:
    start, end = np.asarray(segment[0], float), np.asarray(segment[1], float)
    along = np.clip(np.dot(point - start, end - start) / np.dot(end - start, end - start), 0.0, 1.0)
    return float(np.linalg.norm(point - (start + along * (end - start))))


def _ray_hit(origin: np.ndarray, direction: np.ndarray, segment) -> float:
    """Distance along the ray to the segment, inf when it misses."""
    start, end = np.asarray(segment[0], float), np.asarray(segment[1], float)
    edge = end - start
    matrix = np.array([[direction[0], -edge[0]], [direction[1], -edge[1]]])
    if abs(np.linalg.det(matrix)) < 1e-9:
        return np.inf
    t, s = np.linalg.solve(matrix, start - origin)
    return float(t) if t >= 0 and 0 <= s <= 1 else np.inf
