"""The command line behaves the same everywhere: shared options are checked alike by every command, an option
that does not apply is refused or warned about, and every writer checks its name and refuses to replace a file
without --force. Run in this process through `main`, the same entry point as the `t4t-ar` script."""

from __future__ import annotations

from pathlib import Path

import pytest

from t4t_ar.cli.main import main


def _error(capsys: pytest.CaptureFixture[str], *args: str) -> str:
    """The one line a refused command prints; it must exit with status 2 and no traceback."""
    try:
        status = main(list(args))
    except SystemExit as stop:  # argparse's own refusal of a bad value
        status = stop.code
    lines = capsys.readouterr().err.strip().splitlines()
    assert status == 2, lines
    assert len(lines) == 1 and "Traceback" not in lines[0], lines
    return lines[0]


@pytest.mark.parametrize("args", [["run", "synthetic:corridor-glass-door", "--threads", "0"],
                                  ["bench", "--threads", "0"],
                                  ["demo", "--threads", "0"]])
def test_threads_are_checked_alike_by_every_command(capsys, args):
    assert "argument --threads: 0 must be at least 1" in _error(capsys, *args)


@pytest.mark.parametrize("command", [["run", "synthetic:corridor-glass-door"], ["record", "synthetic:office-windows"],
                                     ["synth", "office-windows"], ["demo"]])
def test_frames_are_checked_alike_by_every_command(capsys, command, tmp_path):
    line = _error(capsys, *command, "--frames", "0", "-o", str(tmp_path / "x.mcap"))
    assert "argument --frames: 0 must be at least 1" in line
    assert "x" in _error(capsys, *command, "--frames", "x", "-o", str(tmp_path / "x.mcap"))


def test_source_options_that_do_not_apply_are_refused(capsys, tmp_path):
    sample = str(Path(__file__).resolve().parents[1] / "recordings" / "corridor-glass-door.mcap")
    out = str(tmp_path / "out.mcap")
    assert "--seed 3: applies only to a synthetic:SCENE source" in _error(capsys, "run", sample, "--seed", "3",
                                                                           "-o", out)
    assert "--glass-depth missing: applies only to a synthetic" in _error(capsys, "record", sample, "--glass-depth",
                                                                          "missing", "-o", out)
    assert "--depth-scale 1000.0: applies only to a folder" in _error(
        capsys, "run", "synthetic:office-windows", "--depth-scale", "1000", "-o", out)
    assert "unrecognized arguments: --depth-scale" in _error(capsys, "synth", "office-windows", "--depth-scale", "1000",
                                                             "-o", out)
    assert not Path(out).exists()


@pytest.mark.parametrize("option", [["--weights", "x.pt"], ["--allow-untrained"], ["--threads", "2"]])
def test_network_options_with_the_oracle_are_refused(capsys, option, tmp_path):
    line = _error(capsys, "run", "synthetic:office-windows", "--segmenter", "oracle", *option,
                  "-o", str(tmp_path / "out.mcap"))
    assert f"{option[0]}: the oracle segmenter runs no network" in line


def test_every_writer_checks_its_name_and_refuses_to_replace_without_force(capsys, tmp_path):
    taken = {suffix: tmp_path / f"taken{suffix}" for suffix in (".ply", ".png", ".onnx", ".mcap")}
    for path in taken.values():
        path.write_bytes(b"kept")
    sample = str(Path(__file__).resolve().parents[1] / "recordings" / "corridor-glass-door.mcap")
    refused = {
        "run --ply": ["run", "synthetic:office-windows", "-o", str(tmp_path / "new.mcap"), "--ply", str(taken[".ply"])],
        "eval --sheet": ["eval", "--dataset", "synthetic", "--walks", "1", "--sheet", str(taken[".png"])],
        "palette preview": ["palette", "preview", "high-contrast", sample, "-o", str(taken[".png"])],
        "model export": ["model", "export", "-o", str(taken[".onnx"])],
        "synth": ["synth", "office-windows", "-o", str(taken[".mcap"])],
    }
    for what, args in refused.items():
        assert "already exists (pass --force to replace it)" in _error(capsys, *args), what
    assert all(path.read_bytes() == b"kept" for path in taken.values())
    assert "the sheet is written as PNG; give a name ending in .png" in _error(
        capsys, "eval", "--dataset", "synthetic", "--sheet", str(tmp_path / "sheet.jpg"))
    assert "no such folder for the map" in _error(
        capsys, "run", "synthetic:office-windows", "-o", str(tmp_path / "n.mcap"),
        "--ply", str(tmp_path / "no" / "m.ply"))


def test_a_palette_that_would_change_nothing_in_an_export_is_warned_about(capsys, tmp_path):
    recording = tmp_path / "run.mcap"
    assert main(["run", "synthetic:office-windows", "--segmenter", "oracle", "--frames", "2",
                 "-o", str(recording)]) == 0
    capsys.readouterr()
    assert main(["export", str(recording), "--mp4", str(tmp_path / "a.mp4"), "--palette", "cvd-safe"]) == 0
    warning = capsys.readouterr().err
    assert "--palette cvd-safe changes nothing here" in warning
    assert main(["export", str(recording), "--mp4", str(tmp_path / "b.mp4")]) == 0
    assert "--palette" not in capsys.readouterr().err


def test_every_subcommand_help_opens_with_its_description(capsys):
    with pytest.raises(SystemExit):
        main(["synth", "--help"])
    assert "Render a synthetic walk through a scene to an MCAP recording." in capsys.readouterr().out
