"""Recordings written under faults, by real processes on real files: a disk that fills up (a small tmpfs) or a
file size limit (RLIMIT_FSIZE, EFBIG) ends in one line and exit 1 and keeps every complete frame; SIGKILL loses
at most the frame being written."""

from __future__ import annotations

import os
import re
import resource
import signal
import subprocess
import time
from pathlib import Path

import numpy as np
import pytest

from cli_runner import SCRIPT, t4t_ar
from hostile_files import assert_one_line
from t4t_ar.record import RecordingReader
from t4t_ar.source_names import open_source

RERUN = SCRIPT.with_name("rerun")
FRAMES = 60
SMALL = ["corridor-glass-door", "--frames", str(FRAMES), "--size", "160x120", "--start-time", "0"]
"""A synthetic walk that is the same in every run, its times too: `synth` is compared frame by frame with `walk`."""
DISK_BYTES = 1_000_000
"""The small disk: room for about half of the 60 frames."""


@pytest.fixture(scope="module")
def walk(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A 60-frame synthetic recording, 160x120 (about 1.9 MB)."""
    path = tmp_path_factory.mktemp("walk") / "walk.mcap"
    assert t4t_ar("synth", *SMALL, "-o", str(path)).returncode == 0
    return path


@pytest.fixture
def small_disk(tmp_path: Path):
    """A folder on a 1 MB tmpfs of its own."""
    if os.geteuid() != 0:  # the one honest reason to skip: only root may mount (scripts/setup runs as root)
        pytest.skip("mounting a small tmpfs needs root")
    folder = tmp_path / "small"
    folder.mkdir()
    mounted = subprocess.run(["mount", "-t", "tmpfs", "-o", f"size={DISK_BYTES}", "tmpfs", str(folder)],
                             capture_output=True, text=True)
    assert mounted.returncode == 0, f"root could not mount a 1 MB tmpfs: {mounted.stderr.strip()}"
    yield folder
    subprocess.run(["umount", str(folder)], check=False)


def _commands(walk: Path, output: Path) -> dict[str, list[str]]:
    return {"synth": ["synth", *SMALL, "-o", str(output)],
            "record": ["record", str(walk), "-o", str(output)],
            "run": ["run", str(walk), "--segmenter", "oracle", "-o", str(output)]}


def _kept(line: str) -> int:
    return int(re.search(r"the (\d+) frames written", line).group(1))


def assert_every_frame_kept(path: Path, walk: Path, count: int) -> None:
    """`path` holds frames 0 to count - 1 of `walk`, read back by our reader and by Rerun's recovery."""
    with RecordingReader(path) as kept, RecordingReader(walk) as original:
        assert len(kept) == count
        for k in range(count):
            got, want = kept.frame(k), original.frame(k)
            assert got.timestamp_ns == want.timestamp_ns and np.array_equal(got.depth, want.depth)
            assert got.rgb.shape == want.rgb.shape and set(got.labels) == set(want.labels)
    assert_rerun_recovers(path)


def assert_rerun_recovers(path: Path) -> None:
    """Rerun's importer reads the file too (`rerun mcap check` wants a footer: convert with --recover instead)."""
    if RERUN.exists():
        converted = subprocess.run([str(RERUN), "mcap", "convert", "--recover", str(path)],
                                   stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
        assert converted.returncode == 0, converted.stderr


@pytest.mark.parametrize("command", ["synth", "record", "run"])
def test_a_full_disk_ends_in_one_line_and_keeps_every_complete_frame(small_disk, walk, command):
    output = small_disk / "out.mcap"
    result = t4t_ar(*_commands(walk, output)[command])
    partial = small_disk / "out.partial.mcap"
    line = assert_one_line(result, 1, f"error: the disk is full: {partial} keeps the ")
    assert not output.exists() and [p.name for p in small_disk.iterdir()] == ["out.partial.mcap"]
    assert 0 < _kept(line) < FRAMES
    assert_every_frame_kept(partial, walk, _kept(line))


def test_a_full_disk_leaves_an_old_output_as_it_was(small_disk, walk):
    output = small_disk / "out.mcap"
    output.write_bytes(b"the old recording")
    result = t4t_ar(*_commands(walk, output)["run"], "--force")
    partial = small_disk / "out.partial.mcap"
    line = assert_one_line(result, 1, f"the disk is full: {output} is unchanged; the ", f"are in {partial}")
    assert output.read_bytes() == b"the old recording"
    assert_every_frame_kept(partial, walk, _kept(line))


def _file_size_limit() -> None:
    signal.signal(signal.SIGXFSZ, signal.SIG_IGN)  # a write past the limit then fails with EFBIG
    resource.setrlimit(resource.RLIMIT_FSIZE, (DISK_BYTES, DISK_BYTES))


@pytest.mark.parametrize("command", ["synth", "record"])  # not run: the limit would stop espeak-ng's files too
def test_a_file_size_limit_is_met_like_a_full_disk(tmp_path, walk, command):
    output = tmp_path / "out.mcap"
    result = subprocess.run([str(SCRIPT), *_commands(walk, output)[command]], capture_output=True, text=True,
                            preexec_fn=_file_size_limit, timeout=300)
    partial = tmp_path / "out.partial.mcap"
    line = assert_one_line(result, 1, "the file has reached the largest size allowed", f"{partial} keeps the ")
    assert not output.exists() and partial.stat().st_size <= DISK_BYTES
    assert_every_frame_kept(partial, walk, _kept(line))


def _killed(args: list[str], growing: Path, once_bytes: int) -> str:
    """The stderr of `t4t-ar ARGS`, killed with SIGKILL once `growing` has reached `once_bytes`."""
    process = subprocess.Popen([str(SCRIPT), *args], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and (not growing.exists() or growing.stat().st_size < once_bytes):
        time.sleep(0.05)
    process.send_signal(signal.SIGKILL)
    _, stderr = process.communicate(timeout=60)
    assert process.returncode == -signal.SIGKILL
    return stderr


@pytest.mark.parametrize("command, scene, frames, size, once_bytes", [
    ("synth", "glass-wall-lobby", 3000, (160, 120), 400_000),
    ("run", "corridor-glass-door", 900, (640, 480), 1_500_000),  # a frame of the run is about 400 kB
])
def test_sigkill_loses_at_most_the_frame_being_written(tmp_path, command, scene, frames, size, once_bytes):
    output, partial = tmp_path / "killed.mcap", tmp_path / "killed.partial.mcap"
    args = (["synth", scene, "--frames", str(frames), "--size", f"{size[0]}x{size[1]}"] if command == "synth"
            else ["run", f"synthetic:{scene}", "--frames", str(frames), "--segmenter", "oracle"])
    stderr = _killed([*args, "--start-time", "0", "-o", str(output)], partial, once_bytes)
    shown = [int(done) for done in re.findall(r"(\d+)/\d+ \[", stderr)]
    assert not output.exists()
    with RecordingReader(partial) as reader:
        assert reader.recovered and len(reader) >= max(shown, default=1)  # each frame shown as done is there
        count, last = len(reader), reader.frame(len(reader) - 1)
    source = open_source(f"synthetic:{scene}", frames=frames, size=size, start_ns=0)  # the same walk, times too
    with source:
        for k, frame in zip(range(count), source):  # noqa: B007 - the last k and frame are checked below
            pass
    assert k == count - 1 and last.timestamp_ns == frame.timestamp_ns
    np.testing.assert_allclose(last.depth, np.rint(frame.depth * 1000) / 1000, atol=1e-6)
    assert_rerun_recovers(partial)
