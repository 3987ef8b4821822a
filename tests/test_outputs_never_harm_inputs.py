"""No t4t-ar output ever harms an input, whatever --force says, and a command cut short leaves the old output
as it was: real processes on real files."""

from __future__ import annotations

import hashlib
import json
import os
import re
import shutil
import signal
import subprocess
import time
from pathlib import Path

import cv2
import numpy as np
import pytest

from cli_runner import assert_user_error, interrupted, started, t4t_ar
from folder_fixtures import write_plain
from hostile_files import assert_one_line
from t4t_ar.record import RecordingReader
from t4t_ar.sources.synthetic import SyntheticSource

SMALL = ["--frames", "6", "--size", "160x120"]

COMMANDS = {
    "run": lambda source, output: ["run", source, "-o", output, "--segmenter", "oracle"],
    "record": lambda source, output: ["record", source, "-o", output],
    "export-rrd": lambda source, output: ["export", source, "--rrd", output],
    "export-ply": lambda source, output: ["export", source, "--ply", output],
    "export-mp4": lambda source, output: ["export", source, "--mp4", output],
}
SUFFIXES = {"run": ".mcap", "record": ".mcap", "export-rrd": ".rrd", "export-ply": ".ply", "export-mp4": ".mp4"}


@pytest.fixture(scope="module")
def walk(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A six-frame synthetic recording, 160x120."""
    path = tmp_path_factory.mktemp("walk") / "walk.mcap"
    assert t4t_ar("synth", "corridor-glass-door", *SMALL, "-o", str(path)).returncode == 0
    return path


def _digest(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def _names(folder: Path) -> set[str]:
    return {path.name for path in folder.iterdir()}


def _alias(kind: str, real: Path, name: Path) -> tuple[Path, Path]:
    """(input, output) naming the same file: itself, through a symbolic link either way, or a hard link."""
    if kind == "same":
        return real, real
    if kind == "hardlink":
        os.link(real, name)
        return real, name
    name.symlink_to(real.name)
    return (real, name) if kind == "output-symlink" else (name, real)


@pytest.mark.parametrize("force", [False, True], ids=["", "force"])
@pytest.mark.parametrize("kind", ["same", "output-symlink", "input-symlink", "hardlink"])
@pytest.mark.parametrize("command", list(COMMANDS))
def test_an_output_that_is_the_input_is_refused(tmp_path, walk, command, kind, force):
    real = tmp_path / "walk.mcap"
    shutil.copy(walk, real)
    source, output = _alias(kind, real, tmp_path / f"alias{SUFFIXES[command]}")
    before = _names(tmp_path)
    result = t4t_ar(*COMMANDS[command](str(source), str(output)), *(["--force"] if force else []))
    assert_user_error(result, f"{output}: this output is the input {source}")
    assert _digest(real) == _digest(walk) and _names(tmp_path) == before


def test_weights_and_palette_files_are_inputs_too(tmp_path, walk):
    weights, palette = tmp_path / "mine.pt", tmp_path / "mine.toml"
    weights.write_bytes(b"precious weights")
    palette.write_text("# precious palette\n")
    (tmp_path / "w.mcap").symlink_to(weights.name)
    os.link(palette, tmp_path / "p.mcap")
    (tmp_path / "map.ply").symlink_to(walk)
    for args, output, source in [
        (["demo", "--frames", "2", "--weights", str(weights)], "w.mcap", weights),
        (["run", str(walk), "--segmenter", "oracle", "--palette", str(palette)], "p.mcap", palette),
    ]:
        assert_user_error(t4t_ar(*args, "-o", str(tmp_path / output), "--force"),
                          f"{output}: this output is the input {source}")
    assert_user_error(t4t_ar("run", str(walk), "--segmenter", "oracle", "-o", str(tmp_path / "new.mcap"),
                             "--ply", str(tmp_path / "map.ply")), "map.ply: this output is the input")
    assert weights.read_bytes() == b"precious weights" and palette.read_text() == "# precious palette\n"
    assert not (tmp_path / "new.mcap").exists() and not (tmp_path / "new.partial.mcap").exists()


def test_the_frames_kept_from_a_run_cut_short_are_an_input_too(tmp_path, walk):
    kept = tmp_path / "walk.partial.mcap"
    shutil.copy(walk, kept)
    result = t4t_ar("run", str(kept), "--segmenter", "oracle", "-o", str(tmp_path / "walk.mcap"), "--force")
    assert_user_error(result, "walk.mcap: its temporary file", "is the input")
    assert _digest(kept) == _digest(walk) and _names(tmp_path) == {"walk.partial.mcap"}


def test_an_output_over_a_file_an_input_folder_reads_is_refused(tmp_path):
    folder = tmp_path / "walk"
    write_plain(folder, count=2)
    frame = folder / "color" / "00000.jpg"
    before = frame.read_bytes()
    (tmp_path / "out.mcap").symlink_to(frame)
    result = t4t_ar("record", str(folder), "-o", str(tmp_path / "out.mcap"), "--force")
    assert_user_error(result, "out.mcap: would replace a file the input folder", "reads")
    assert frame.read_bytes() == before


def test_frames_are_never_written_over_the_recording_they_come_from(tmp_path, walk):
    frames = tmp_path / "frames"
    frames.mkdir()
    disguised = frames / "frame_00000.png"
    shutil.copy(walk, disguised)
    assert_user_error(t4t_ar("export", str(disguised), "--frames", str(frames), "--force"), "is the input")
    assert _digest(disguised) == _digest(walk)


def test_frames_replace_an_earlier_export_and_nothing_else(tmp_path, walk):
    longer = tmp_path / "longer.mcap"
    assert t4t_ar("synth", "corridor-glass-door", "--frames", "12", "--size", "160x120", "-o", str(longer),
                  "--seed", "1").returncode == 0
    frames = tmp_path / "frames"
    assert t4t_ar("export", str(longer), "--frames", str(frames)).returncode == 0
    (frames / "notes.txt").write_text("mine")
    (frames / "frame_1.png").write_text("not of the export's pattern")
    assert_user_error(t4t_ar("export", str(walk), "--frames", str(frames)), "--frames needs a new or empty folder")
    assert len(list(frames.glob("frame_?????.png"))) == 12
    result = t4t_ar("export", str(walk), "--frames", str(frames), "--force")
    assert result.returncode == 0, result.stderr
    fresh = tmp_path / "fresh"
    assert t4t_ar("export", str(walk), "--frames", str(fresh)).returncode == 0
    assert _names(frames) == {f"frame_{k:05d}.png" for k in range(6)} | {"notes.txt", "frame_1.png"}
    for k in range(6):
        name = f"frame_{k:05d}.png"
        assert (frames / name).read_bytes() == (fresh / name).read_bytes()


def _labelled_folder(folder: Path, frames: int, labelled: int) -> None:
    """A plain folder of a synthetic walk whose first `labelled` frames have ground-truth labels."""
    source = SyntheticSource("corridor-glass-door", frames=frames, width=160, height=120, sensor=False)
    for sub in ("color", "depth", "labels/transparent", "labels/general"):
        (folder / sub).mkdir(parents=True)
    for index, frame in enumerate(source):
        cv2.imwrite(str(folder / f"color/{index:05d}.png"), frame.rgb[:, :, ::-1])
        cv2.imwrite(str(folder / f"depth/{index:05d}.png"), np.rint(frame.depth * 1000).astype(np.uint16))
        for head in ("transparent", "general") if index < labelled else ():
            cv2.imwrite(str(folder / f"labels/{head}/{index:05d}.png"), frame.labels[head])
    (folder / "intrinsics.json").write_text(json.dumps(source.intrinsics.as_dict()))


def test_a_run_that_fails_at_once_leaves_the_old_output_and_nothing_else(tmp_path):
    _labelled_folder(tmp_path / "walk", frames=3, labelled=0)
    out_dir = tmp_path / "out"
    out_dir.mkdir()
    old = out_dir / "old.mcap"
    old.write_bytes(b"the old recording")
    result = t4t_ar("run", str(tmp_path / "walk"), "--segmenter", "oracle", "-o", str(old), "--force")
    assert_one_line(result, 2, "oracle segmenter needs ground-truth labels")
    assert old.read_bytes() == b"the old recording" and _names(out_dir) == {"old.mcap"}
    result = t4t_ar("run", str(tmp_path / "walk"), "--segmenter", "oracle", "-o", str(out_dir / "new.mcap"))
    assert_one_line(result, 2, "oracle segmenter needs ground-truth labels")
    assert _names(out_dir) == {"old.mcap"}


def test_a_run_that_fails_part_way_says_what_it_kept(tmp_path):
    _labelled_folder(tmp_path / "walk", frames=6, labelled=3)
    new = tmp_path / "new.mcap"
    line = assert_one_line(t4t_ar("run", str(tmp_path / "walk"), "--segmenter", "oracle", "-o", str(new)), 2,
                           "oracle segmenter needs ground-truth labels", f"{new} keeps the 3 frames written")
    assert "partial" not in line and not (tmp_path / "new.partial.mcap").exists()
    with RecordingReader(new) as reader:
        assert len(reader) == 3 and not reader.recovered
    old = tmp_path / "old.mcap"
    old.write_bytes(b"the old recording")
    partial = tmp_path / "old.partial.mcap"
    assert_one_line(t4t_ar("run", str(tmp_path / "walk"), "--segmenter", "oracle", "-o", str(old), "--force"), 2,
                    f"{old} is unchanged; the 3 frames written are in {partial}")
    assert old.read_bytes() == b"the old recording"
    with RecordingReader(partial) as reader:
        assert len(reader) == 3 and not reader.recovered


def _interrupted_once(args: list[str], begun) -> subprocess.CompletedProcess:
    """`t4t-ar ARGS` sent Ctrl-C as soon as `begun()` says it has started writing, as a finished process."""
    process = started(args)
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline and process.poll() is None and not begun():
        time.sleep(0.01)
    process.send_signal(signal.SIGINT)
    stdout, stderr = process.communicate(timeout=60)
    return subprocess.CompletedProcess(args, process.returncode, stdout, stderr)


def test_an_export_cut_short_leaves_the_old_outputs(tmp_path):
    walk = tmp_path / "long.mcap"
    made = t4t_ar("synth", "corridor-glass-door", "--frames", "200", "--size", "160x120", "-o", str(walk))
    assert made.returncode == 0, made.stderr
    frames, video = tmp_path / "frames", tmp_path / "old.mp4"
    assert t4t_ar("export", str(walk), "--frames", str(frames), "--mp4", str(video)).returncode == 0
    before = {name: _digest(frames / name) for name in _names(frames)}
    video_before = _digest(video)
    staging, hidden = frames / ".t4t-ar-frames.partial", tmp_path / ".old.partial.mp4"
    for args, begun in ((["--frames", str(frames)], lambda: staging.is_dir() and len(list(staging.iterdir())) > 2),
                        (["--mp4", str(video)], lambda: hidden.exists() and hidden.stat().st_size > 0)):
        assert_one_line(_interrupted_once(["export", str(walk), *args, "--force"], begun), 130, "interrupted")
    assert {name: _digest(frames / name) for name in _names(frames)} == before
    assert _digest(video) == video_before
    assert _names(tmp_path) == {"frames", "old.mp4", "long.mcap"}


@pytest.mark.parametrize("command", ["run", "synth"])
def test_ctrl_c_over_an_old_output_keeps_it_and_the_new_frames(tmp_path, command):
    old = tmp_path / "old.mcap"
    old.write_bytes(b"the old recording")
    args = {"run": ["run", "synthetic:glass-wall-lobby", "--frames", "900", "--segmenter", "oracle"],
            "synth": ["synth", "glass-wall-lobby", "--frames", "2000"]}[command]
    result = interrupted([*args, "-o", str(old), "--force"], old, once_bytes=600_000)
    partial = tmp_path / "old.partial.mcap"
    line = assert_one_line(result, 130, f"interrupted; {old} is unchanged; the ", f" frames written are in {partial}")
    assert old.read_bytes() == b"the old recording"
    written = int(re.search(r"the (\d+) frames written", line).group(1))
    info = json.loads(t4t_ar("info", str(partial), "--json").stdout)
    assert info["recovered"] is False and info["frames"] == written > 0
