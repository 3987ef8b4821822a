"""The sample recordings shipped in recordings/ stay small, readable, and described by recordings/README.md."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from t4t_ar.record import RecordingReader

RECORDINGS = Path(__file__).resolve().parents[1] / "recordings"
SAMPLES = sorted(RECORDINGS.glob("*.mcap"))
RERUN = Path(sys.executable).with_name("rerun")


def test_there_is_at_least_one_sample():
    assert SAMPLES


@pytest.mark.parametrize("sample", SAMPLES, ids=lambda path: path.name)
def test_a_sample_is_small_intact_and_documented(sample):
    assert sample.stat().st_size <= 8 * 2**20
    with RecordingReader(sample) as reader:
        info = reader.info()
        assert not info.recovered and info.frames >= 30
        assert set(info.labels) == {"transparent", "general"} and info.topics["/tf"] == info.frames
        last = reader.frame(-1)
        assert last.labels["transparent"].any() and (last.depth > 0).mean() > 0.5
    readme = (RECORDINGS / "README.md").read_text()
    assert f"-o recordings/{sample.name}" in readme
    check = subprocess.run([str(RERUN), "mcap", "check", str(sample)], capture_output=True, text=True, timeout=120)
    assert check.returncode == 0, check.stdout + check.stderr
