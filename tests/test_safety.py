"""The guidance safety trials, on one seed of each walk with the oracle: the benchmark's checks hold."""

from __future__ import annotations

import numpy as np
import pytest

from t4t_ar.perception.segmenter import OracleSegmenter
from t4t_ar.safety import SCENARIOS, _distance_to_segment, _ray_hit, run_trials, summarise


def test_floor_plan_geometry():
    door = ((-0.8, 10.0), (0.8, 10.0))
    assert _distance_to_segment(np.array([0.0, 8.5]), door) == pytest.approx(1.5)
    assert _distance_to_segment(np.array([2.0, 10.0]), door) == pytest.approx(1.2)
    assert _ray_hit(np.array([0.0, 9.0]), np.array([0.0, 1.0]), door) == pytest.approx(1.0)
    assert _ray_hit(np.array([0.0, 9.0]), np.array([1.0, 0.0]), door) == np.inf  # parallel
    assert _ray_hit(np.array([0.0, 9.0]), np.array([0.0, -1.0]), door) == np.inf  # behind


def test_one_walk_of_each_kind_with_the_oracle_is_safe():
    results = run_trials(OracleSegmenter(), runs=1, first_seed=1_000_000)
    summary = summarise(results)
    assert summary["runs"] == len(SCENARIOS) == 3 and summary["door_runs"] == 2
    assert summary["announce_rate"] == 1.0 and summary["forward_into_glass"] == 0 and summary["passed"]
    for result in results:
        if result.closest_m is not None:
            assert result.closest_m < 1.0  # every door walk ends right at the door
            assert result.announced_at_m > 3.0  # and hears of it well before
