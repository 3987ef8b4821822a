"""`t4t-ar record`, `synth` and `info` as a user runs them: real processes, real folders and recordings."""

from __future__ import annotations

import json
import subprocess
import time

import cv2
import numpy as np
import pytest

from cli_runner import SCRIPT, assert_user_error, interrupted, t4t_ar
from folder_fixtures import depth_units, write_plain, write_tum
from t4t_ar.record import RecordingReader

NEW_YEAR, NEW_YEAR_NS = "2026-01-01T00:00:00Z", 1_767_225_600 * 10**9


def _accepted(path) -> dict:
    """`rerun mcap check` and `t4t-ar info --check` accept the recording; what info says of it."""
    check = subprocess.run([str(SCRIPT.with_name("rerun")), "mcap", "check", str(path)], capture_output=True, text=True)
    assert check.returncode == 0, check.stdout + check.stderr
    result = t4t_ar("info", str(path), "--check", "--json")
    assert result.returncode == 0 and result.stderr == "", result.stderr
    return json.loads(result.stdout)


def test_a_folder_recorded_and_described(tmp_path):
    write_plain(tmp_path / "walk", count=4, labels=True)
    out = tmp_path / "walk.mcap"
    result = t4t_ar("record", str(tmp_path / "walk"), "-o", str(out))
    assert result.returncode == 0, result.stderr
    assert "wrote" in result.stdout and "4 frames" in result.stdout
    info = json.loads(t4t_ar("info", str(out), "--json").stdout)
    assert info["frames"] == 4 and (info["width"], info["height"]) == (64, 48)
    assert info["recovered"] is False
    assert info["topics"]["/camera/rgb"] == 4 and info["topics"]["/camera/depth"] == 4
    assert info["topics"]["/labels/transparent"] == 4 and "/labels/general" not in info["topics"]
    assert "/tf" not in info["topics"]  # the plain folder has no poses
    frames = list(RecordingReader(out))
    np.testing.assert_allclose(frames[3].depth, depth_units(3) / 1000.0, atol=0.0006)
    text = t4t_ar("info", str(out))
    assert text.returncode == 0 and "frames      4" in text.stdout and "64x48" in text.stdout
    assert f"source      {tmp_path / 'walk'} (plain, 4 frames)" in text.stdout


@pytest.mark.parametrize(
    "damage, fragments",
    [
        (lambda f: [p.unlink() for p in (f / "color").iterdir()], ["color: no colour images"]),
        (lambda f: cv2.imwrite(str(f / "depth/00000.png"), np.zeros((24, 32), np.uint16)),
         ["depth/00000.png", "depth is 32x24 but 00000.jpg is 64x48"]),
        (lambda f: cv2.imwrite(str(f / "depth/00000.png"), np.zeros((48, 64), np.uint8)),
         ["depth/00000.png", "16-bit single-channel PNG, this one is 8-bit"]),
        (lambda f: (f / "intrinsics.json").unlink(), ["intrinsics.json: missing"]),
    ],
)
def test_a_bad_folder_gets_one_line_naming_the_file(tmp_path, damage, fragments):
    folder = tmp_path / "walk"
    write_plain(folder)
    damage(folder)
    result = t4t_ar("record", str(folder), "-o", str(tmp_path / "out.mcap"))
    assert_user_error(result, *fragments)
    assert not (tmp_path / "out.mcap").exists()


def test_output_mistakes(tmp_path):
    write_plain(tmp_path / "walk", count=1)
    (tmp_path / "taken.mcap").write_bytes(b"precious")
    assert_user_error(t4t_ar("record", str(tmp_path / "walk"), "-o", str(tmp_path / "taken.mcap")),
                      "taken.mcap: already exists (pass --force")
    assert (tmp_path / "taken.mcap").read_bytes() == b"precious"
    assert_user_error(t4t_ar("record", str(tmp_path / "walk"), "-o", str(tmp_path / "x.bag")), "must end in .mcap")
    assert_user_error(t4t_ar("record", str(tmp_path / "walk"), "-o", str(tmp_path / "no/x.mcap")), "no such folder")
    assert_user_error(t4t_ar("synth", "moon-base", "-o", str(tmp_path / "m.mcap")), "moon-base")
    assert_user_error(t4t_ar("synth", "random", "--frames", "0", "-o", str(tmp_path / "m.mcap")),
                      "argument --frames: 0 must be at least 1")
    assert_user_error(t4t_ar("synth", "random", "--size", "big", "-o", str(tmp_path / "m.mcap")), "--size big")


def test_a_synthetic_walk_starts_at_the_time_it_is_made(tmp_path):
    out = tmp_path / "now.mcap"
    before = time.time_ns()
    assert t4t_ar("synth", "corridor-glass-door", "--frames", "2", "--size", "160x120", "-o", str(out)).returncode == 0
    with RecordingReader(out) as reader:
        assert before <= reader.frame_times[0] <= time.time_ns()
    _accepted(out)


def test_a_fixed_start_time_gives_that_time_and_the_same_file_every_run(tmp_path):
    runs = [tmp_path / "a.mcap", tmp_path / "b.mcap"]
    for out in runs:  # each run takes over a second: a clock read anywhere in the file would differ
        result = t4t_ar("synth", "corridor-glass-door", "--frames", "3", "--size", "160x120", "--seed", "2",
                        "--start-time", NEW_YEAR, "-o", str(out))
        assert result.returncode == 0, result.stderr
    assert runs[0].read_bytes() == runs[1].read_bytes()
    with RecordingReader(runs[0]) as reader:
        assert reader.frame_times == [NEW_YEAR_NS, NEW_YEAR_NS + 33_333_333, NEW_YEAR_NS + 66_666_667]
    info = _accepted(runs[0])
    assert info["metadata"]["created"] == "2026-01-01T00:00:00+00:00" and info["duration_s"] == pytest.approx(1 / 15)


def test_a_plain_folder_takes_a_start_time_and_a_tum_folder_keeps_its_own(tmp_path):
    write_plain(tmp_path / "walk", count=2)
    out = tmp_path / "walk.mcap"
    assert t4t_ar("record", str(tmp_path / "walk"), "--start-time", "1.5", "-o", str(out)).returncode == 0
    with RecordingReader(out) as reader:
        assert reader.frame_times == [1_500_000_000, 1_533_333_333]
    tum = tmp_path / "rgbd_dataset_freiburg1_xyz"
    write_tum(tum, ["1305031102.175304", "1305031102.211214"], ["1305031102.160407", "1305031102.199330"])
    assert_user_error(t4t_ar("record", str(tum), "--start-time", "0", "-o", str(tmp_path / "never.mcap")),
                      "--start-time 1970-01-01T00:00:00+00:00: applies only to a synthetic:SCENE or plain folder")
    out = tmp_path / "tum.mcap"
    assert t4t_ar("record", str(tum), "-o", str(out)).returncode == 0
    with RecordingReader(out) as reader:
        assert reader.frame_times == [1305031102175304000, 1305031102211214000]
    _accepted(out)
    assert_user_error(t4t_ar("record", str(out), "--start-time", "0", "-o", str(tmp_path / "again.mcap")),
                      "--start-time", "not to " + str(out))


@pytest.mark.parametrize("command", [["synth", "corridor-glass-door"], ["record", "synthetic:corridor-glass-door"]])
@pytest.mark.parametrize("text, says", [
    ("yesterday", "'yesterday' is neither an ISO 8601 date-time such as 2026-01-01T00:00:00Z nor Unix seconds"),
    ("2026-01-01T00:00:00", "has no time zone; end it with Z"),
    ("-1", "-1 is not from 1970 to 2255"),
])
def test_a_bad_start_time_is_one_line(tmp_path, command, text, says):
    out = tmp_path / "never.mcap"
    assert_user_error(t4t_ar(*command, "--start-time", text, "-o", str(out)), "argument --start-time", says)
    assert not out.exists()


def test_info_on_files_that_are_not_recordings(tmp_path):
    assert_user_error(t4t_ar("info", str(tmp_path / "absent.mcap")), "absent.mcap: no such recording")
    (tmp_path / "noise.mcap").write_bytes(np.random.default_rng(0).bytes(5000))
    assert_user_error(t4t_ar("info", str(tmp_path / "noise.mcap")), "noise.mcap")


def test_a_truncated_recording_reports_what_was_recovered(tmp_path):
    out = tmp_path / "walk.mcap"
    assert t4t_ar("synth", "corridor-glass-door", "--frames", "6", "--size", "160x120", "-o", str(out)).returncode == 0
    assert json.loads(t4t_ar("info", str(out), "--json").stdout)["width"] == 160
    data = out.read_bytes()
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(data[: int(len(data) * 0.6)])
    result = t4t_ar("info", str(cut), "--json")
    assert result.returncode == 0, result.stderr
    info = json.loads(result.stdout)
    assert info["recovered"] is True and 1 <= info["frames"] < 6
    assert "warning" in result.stderr and "damaged" in result.stderr
    header_only = tmp_path / "header.mcap"
    header_only.write_bytes(data[:40])
    assert_user_error(t4t_ar("info", str(header_only)), "header.mcap")


def test_an_interrupted_recording_keeps_its_frames(tmp_path):
    out = tmp_path / "long.mcap"
    result = interrupted(["synth", "glass-wall-lobby", "--frames", "2000", "-o", str(out)], out, once_bytes=400_000)
    assert result.returncode == 130, result.stderr
    assert "interrupted" in result.stderr and "Traceback" not in result.stderr
    check = subprocess.run([str(SCRIPT.with_name("rerun")), "mcap", "check", str(out)], capture_output=True, text=True)
    assert check.returncode == 0, check.stdout + check.stderr
    info = json.loads(t4t_ar("info", str(out), "--json").stdout)
    assert info["recovered"] is False and 0 < info["frames"] < 2000
