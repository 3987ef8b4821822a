"""What the commands share: the parser, the shared options and their checks, output paths and opened recordings."""

from __future__ import annotations

import argparse
import sys
import math
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, NoReturn

from t4t_ar.errors import UserError
from t4t_ar.text import terminal_safe

if TYPE_CHECKING:
    from t4t_ar.model.trans4trans import Trans4Trans
    from t4t_ar.record import RecordingReader

USER_ERROR = 2


class Parser(argparse.ArgumentParser):
    """argparse that reports a bad command line in one line."""

    def error(self, message: str) -> NoReturn:
        missing = message.removeprefix("the following arguments are required: {")
        if missing != message:  # a command group given without its command, e.g. `t4t-ar palette`
            *first, last = missing.split("}")[0].split(",")
            message = f"say which: {', '.join(first)} or {last}"
        self.exit(USER_ERROR, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def whole_number(least: int) -> Callable[[str], int]:
    """An argparse type: a whole number of at least `least` (threads, frames, runs, sizes of batches)."""

    def checked(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r} is not a whole number") from None
        if value < least:
            raise argparse.ArgumentTypeError(f"{value} must be at least {least}")
        return value

    return checked


def positive_number(unit: str) -> Callable[[str], float]:
    """An argparse type: a positive, finite number of `unit` (seconds, scales, learning rates)."""

    def checked(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r} is not a number of {unit}") from None
        if not (value > 0 and math.isfinite(value)):
            raise argparse.ArgumentTypeError(f"{text} must be a positive number of {unit}")
        return value

    return checked


def add_model_arguments(parser: argparse.ArgumentParser) -> None:
    """--variant, --heads, --size and --embed-dim of an untrained network."""
    parser.add_argument("--variant", default="tiny", help="tiny, small or medium (default: tiny)")
    parser.add_argument(
        "--heads", default="dual", help="dual, single, transparent, general or a comma list (default: dual)"
    )
    parser.add_argument("--size", type=int, default=512, help="input side in pixels, a multiple of 32 (default: 512)")
    parser.add_argument("--embed-dim", type=whole_number(2), default=64, help="TPM embedding width (default: 64)")


def add_source_options(parser: argparse.ArgumentParser, frames_help: str, synthetic_only: bool = False) -> None:
    """--frames, --seed and --glass-depth of a source, and --depth-scale of a folder unless `synthetic_only`."""
    parser.add_argument("--frames", type=whole_number(1), help=frames_help)
    parser.add_argument("--seed", type=int, help="seed of a synthetic scene (default: 0)")
    parser.add_argument("--glass-depth", choices=("through", "missing"),
                        help="synthetic depth on glass: what lies behind, or no measurement (default: through)")
    if not synthetic_only:
        parser.add_argument("--depth-scale", type=positive_number("depth units a metre"),
                            help="depth PNG units a metre, for a folder (default: 5000 TUM, 1000 plain)")


def check_source_options(args: argparse.Namespace, spec: str) -> None:
    """UserError for a source option that the source named by `spec` would ignore."""
    from t4t_ar.sources import SYNTHETIC_PREFIX

    synthetic = spec.startswith(SYNTHETIC_PREFIX)
    for flag, value, applies, to in (("--seed", args.seed, synthetic, "a synthetic:SCENE"),
                                     ("--glass-depth", args.glass_depth, synthetic, "a synthetic:SCENE"),
                                     ("--depth-scale", getattr(args, "depth_scale", None),
                                      not synthetic and Path(spec).is_dir(), "a folder")):
        if value is not None and not applies:
            raise UserError(f"{flag} {value}: applies only to {to} source, not to {terminal_safe(spec)}")


def synthetic_options(args: argparse.Namespace) -> dict[str, object]:
    """The seed and glass depth of a synthetic scene, their defaults where not given."""
    return {"seed": 0 if args.seed is None else args.seed, "glass_depth": args.glass_depth or "through"}


def add_output_options(parser: argparse.ArgumentParser) -> None:
    """-o/--output (a .mcap) and --force."""
    parser.add_argument("-o", "--output", required=True, help="the .mcap file to write")
    parser.add_argument("--force", action="store_true", help="replace the output file if it exists")


def build_model_checked(args: argparse.Namespace) -> Trans4Trans:
    """The untrained network --variant, --heads and --embed-dim name, at a --size it accepts."""
    from t4t_ar.model import build_model
    from t4t_ar.model.trans4trans import check_input_size

    model = build_model(args.variant, args.heads, args.embed_dim)
    try:
        check_input_size(args.size, args.size)
    except ValueError as error:
        raise UserError(f"--size {args.size}: {error}") from None
    return model


def parse_size(text: str, one_side: bool = False) -> tuple[int, int]:
    """(width, height) from WxH, or from one side for a square when `one_side`."""
    width, _, height = text.lower().partition("x")
    if one_side and not height:
        height = width
    if not (width.isdigit() and height.isdigit()):
        example = "WIDTHxHEIGHT or one side, e.g. 512 or 256x192" if one_side else "WIDTHxHEIGHT, e.g. 640x480"
        raise UserError(f"--size {text}: expected {example}")
    return int(width), int(height)


def parse_model_size(text: str) -> tuple[int, int]:
    """(height, width) of a model input from WxH or one side."""
    from t4t_ar.model.trans4trans import check_input_size

    width, height = parse_size(text, one_side=True)
    try:
        check_input_size(height, width)
    except ValueError as error:
        raise UserError(f"--size {text}: {error}") from None
    return height, width


def read_recording(name: str, doing: str) -> RecordingReader:
    """A t4t-ar recording opened for reading (the caller closes it): one line for a missing file or one without
    camera frames, and a warning when it is damaged that says what is `doing` with the frames recovered."""
    from t4t_ar.record import RecordingReader

    path = Path(name)
    if not path.is_file():
        raise UserError(f"{path}: no such recording")
    reader = RecordingReader(path)
    try:
        if len(reader) == 0:
            raise UserError(f"{path}: holds no t4t-ar camera frames (is it a recording of another program?)")
        recovered = len(reader) - len(reader.damaged)
        if reader.first_readable() is None:
            reader.damage_report()  # raises: no frame can be read
    except BaseException:
        reader.close()
        raise
    if reader.recovered:
        print(f"t4t-ar: warning: {terminal_safe(path)} is damaged; {doing} the {recovered} frames recovered",
              file=sys.stderr)
    return reader


def report_damage(recording, since_open: bool = False) -> None:
    """The last line of a command that read a recording (a RecordingReader or a source): a warning naming the frames
    it skipped as damaged (`since_open`: not those the opening warning covered), if any; RecordingError when it could
    read none."""
    inner = getattr(recording, "source", recording)  # a LimitedSource's own source
    damage_report = getattr(inner, "damage_report", None)
    report = None if damage_report is None else damage_report(since_open)
    if report is not None:
        print(f"t4t-ar: warning: {terminal_safe(report)}", file=sys.stderr)


def new_output(name: str, suffix: str, what: str, force: bool, inputs: Sequence[str | Path | None] = ()) -> Path:
    """A file a command may write: its name ends in `suffix`, it is none of `inputs`, and it replaces a file only
    with --force."""
    from t4t_ar.outputs import refuse_overwriting_inputs

    output = Path(name)
    if output.suffix.lower() != suffix:
        raise UserError(f"{output}: {what} is written as {suffix[1:].upper()}; give a name ending in {suffix}")
    refuse_overwriting_inputs([output], inputs)
    if output.exists() and not force:
        raise UserError(f"{output}: already exists (pass --force to replace it)")
    return output


def recording_path(name: str, force: bool, inputs: Sequence[str | Path | None] = ()) -> Path:
    """The recording a command may write: a .mcap, in a folder that exists, never one of `inputs`, and replacing
    a file (or the frames kept in its NAME.partial.mcap) only with --force."""
    from t4t_ar.outputs import partial_name, refuse_overwriting_inputs

    output = Path(name)
    if output.suffix.lower() != ".mcap":
        raise UserError(f"{output}: a recording's name must end in .mcap")
    refuse_overwriting_inputs([output], inputs)
    if output.exists() and not force:
        raise UserError(f"{output}: already exists (pass --force to replace it)")
    if partial_name(output).exists() and not force:
        raise UserError(f"{partial_name(output)}: already exists, frames kept from a run cut short "
                        "(move it away, or pass --force to replace it)")
    if not output.parent.is_dir():
        raise UserError(f"{output.parent}: no such folder for the recording")
    return output

