"""Fixtures: recordings made by the real command (a run with guidance and audio, a raw synthetic walk) and one
without labels or poses, written frame by frame."""

from __future__ import annotations

import json
import socket
from pathlib import Path

import numpy as np
import pytest

from cli_runner import t4t_ar
from t4t_ar.frames import CameraIntrinsics, RGBDFrame
from t4t_ar.record import RecordingWriter

RUN_FRAMES = 30


@pytest.fixture(scope="session")
def run_recording(tmp_path_factory) -> tuple[Path, dict]:
    """A `t4t-ar run` recording of the corridor walk (oracle labels) and its JSON summary."""
    path = tmp_path_factory.mktemp("viewer") / "corridor.mcap"
    result = t4t_ar("run", "synthetic:corridor-glass-door", "--frames", str(RUN_FRAMES), "--segmenter", "oracle",
                    "--json", "-o", str(path))
    assert result.returncode == 0, result.stderr
    return path, json.loads(result.stdout)


@pytest.fixture(scope="session")
def raw_recording(tmp_path_factory) -> Path:
    """A raw `t4t-ar synth` walk: RGB-D, labels and poses, nothing of the pipeline."""
    path = tmp_path_factory.mktemp("viewer") / "raw.mcap"
    result = t4t_ar("synth", "corridor-glass-door", "--frames", "8", "--size", "320x240", "-o", str(path))
    assert result.returncode == 0, result.stderr
    return path


@pytest.fixture(scope="session")
def plain_recording(tmp_path_factory) -> Path:
    """Colour and depth only: no labels, no poses."""
    path = tmp_path_factory.mktemp("viewer") / "plain.mcap"
    camera = CameraIntrinsics.realsense_d435(160, 120)
    with RecordingWriter(path) as writer:
        for i in range(5):
            rgb = np.full((120, 160, 3), (30 * i, 90, 160), np.uint8)
            depth = np.full((120, 160), 1.5 + 0.1 * i, np.float32)
            writer.write_frame(RGBDFrame(rgb=rgb, depth=depth, intrinsics=camera,
                                         timestamp_ns=1_000_000_000 + i * 33_333_333))
    return path


@pytest.fixture
def free_port() -> int:
    """A TCP port free on loopback just now."""
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return probe.getsockname()[1]
