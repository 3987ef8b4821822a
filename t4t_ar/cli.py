"""The `t4t-ar` command: argument parsing, output and exit codes; the work lives in the package."""

from __future__ import annotations

import argparse
import json
import os
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, NoReturn

from t4t_ar import __version__
from t4t_ar.cli_export import add_export_parser, cmd_export
from t4t_ar.cli_view import add_view_parser, cmd_view
from t4t_ar.cli_run import add_run_parsers, cmd_demo, cmd_run
from t4t_ar.sources import SOURCE_HELP
from t4t_ar.text import shortened, terminal_safe

if TYPE_CHECKING:
    from t4t_ar.record import RecordingReader

USER_ERROR = 2
BACKEND_PAIR = ("torch", "onnxruntime")  # bench compares their times when both ran


class UserError(Exception):
    """A mistake the user can fix; printed as one line, exit status 2."""


class _Parser(argparse.ArgumentParser):
    """argparse that reports a bad command line in one line."""

    def error(self, message: str) -> NoReturn:
        missing = message.removeprefix("the following arguments are required: {")
        if missing != message:  # a command group given without its command, e.g. `t4t-ar palette`
            *first, last = missing.split("}")[0].split(",")
            message = f"say which: {', '.join(first)} or {last}"
        self.exit(USER_ERROR, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def _add_model_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--variant", default="tiny", help="tiny, small or medium (default: tiny)")
    parser.add_argument(
        "--heads", default="dual", help="dual, single, transparent, general or a comma list (default: dual)"
    )
    parser.add_argument("--size", type=int, default=512, help="input side in pixels, a multiple of 32 (default: 512)")
    parser.add_argument("--embed-dim", type=int, default=64, help="TPM embedding width (default: 64)")


def build_parser() -> argparse.ArgumentParser:
    """The whole command line of t4t-ar."""
    parser = _Parser(prog="t4t-ar", description="Transparent-object overlays for low vision, on Trans4Trans.")
    parser.add_argument("--version", action="version", version=f"t4t-ar {__version__}")
    commands = parser.add_subparsers(dest="command", parser_class=_Parser)

    model = commands.add_parser("model", help="inspect and export the Trans4Trans model")
    model_commands = model.add_subparsers(dest="model_command", parser_class=_Parser, required=True,
                                          metavar="{info,export}")
    info = model_commands.add_parser("info", help="parameters and GFLOPs (the paper's accounting and the full count)")
    _add_model_arguments(info)
    info.add_argument("--json", action="store_true", help="print JSON")
    export = model_commands.add_parser("export", help="write the model as ONNX, one output per head")
    _add_model_arguments(export)
    export.add_argument("--weights", help="checkpoint to export (official, ImageNet PVT or t4t-ar; default: the "
                        "bundled demo weights, in their own variant and heads); 'random': an untrained network, "
                        "marked as such")
    export.add_argument("-o", "--output", required=True, help="the .onnx file to write")
    export.add_argument("--force", action="store_true", help="replace the file if it exists")

    bench = commands.add_parser("bench", help="time the model on this machine's backends and precision variants",
                                conflict_handler="resolve")
    _add_model_arguments(bench)
    bench.add_argument("--size", default="512", help="input WxH or one side, multiples of 32 (default: 512)")
    bench.add_argument("--weights", help="checkpoint to time and check against fp32 (default: an untrained network "
                       "of --variant and --heads)")
    bench.add_argument("--backend", default="all", help="torch, onnxruntime, torch-bf16, or all: every one offered "
                       "on this CPU (bf16 only with AMX or AVX-512 BF16) (default: all)")
    bench.add_argument("--threads", type=int, default=os.cpu_count() or 1, help="threads (default: all cores)")
    bench.add_argument("--runs", type=int, default=10, help="timed runs (default: 10)")
    bench.add_argument("--warmup", type=int, default=3, help="untimed warm-up runs (default: 3)")
    bench.add_argument("--json", action="store_true", help="print JSON")

    record = commands.add_parser("record", help="write the frames of any source to an MCAP recording")
    record.add_argument("source", metavar="SOURCE", help=SOURCE_HELP)
    _add_source_options(record)
    _add_output_options(record)

    synth = commands.add_parser("synth", help="render a synthetic walk through a scene to an MCAP recording")
    synth.add_argument("scene", metavar="SCENE", help="corridor-glass-door, glass-wall-lobby, office-windows, "
                       "kitchen-glassware, random (a generated building), random-glass-door or random-doorway")
    _add_source_options(synth, default_frames=90)
    synth.add_argument("--size", default="640x480", help="image size WxH (default: 640x480, the RealSense's)")
    _add_output_options(synth)

    palette = commands.add_parser("palette", help="list, check and preview contrast palettes")
    palette_commands = palette.add_subparsers(dest="palette_command", parser_class=_Parser, required=True,
                                              metavar="{list,check,preview}")
    palette_commands.add_parser("list", help="the bundled palettes and whom each serves")
    check = palette_commands.add_parser("check", help="contrast on indoor backgrounds and glass classes under CVD")
    check.add_argument("palettes", metavar="FILE", nargs="+", help="palette files or bundled palette names")
    check.add_argument("--display", default="own", choices=("own", "video", "optical", "all"),
                       help="display model that decides pass: each palette's own (default), one, or all")
    check.add_argument("--json", action="store_true", help="print JSON")
    preview = palette_commands.add_parser("preview", help="a sheet of the overlay under each vision and display")
    preview.add_argument("palette", metavar="FILE", help="a palette file or bundled palette name")
    preview.add_argument("input", metavar="IMAGE_OR_RECORDING", help="an image with --labels, or a recording .mcap")
    preview.add_argument("--labels", help="transparent-head label PNG for an image (Trans10K masks_12 are found)")
    preview.add_argument("--general-labels", help="general-head label PNG for an image")
    preview.add_argument("--frame", type=int, help="frame of a recording (default: the middle one)")
    preview.add_argument("-o", "--output", required=True, help="the .png to write")
    preview.add_argument("--force", action="store_true", help="replace the file if it exists")

    train = commands.add_parser("train", help="train Trans4Trans (the paper's recipe); torchrun -m t4t_ar for DDP")
    train.add_argument("config", metavar="CONFIG", help="a bundled configuration name (e.g. synthetic-demo, "
                       "trans4trans-tiny-dual) or a .toml file")
    train.add_argument("-o", "--output", help="run folder (default: runs/NAME)")
    train.add_argument("--resume", action="store_true", help="continue from the run folder's last.pt")
    train.add_argument("--device", default="auto", choices=("auto", "cpu", "cuda"), help="default: auto")
    train.add_argument("--iterations", type=int, help="total iterations (instead of the config's epochs)")
    train.add_argument("--epochs", type=int, help="epochs")
    train.add_argument("--batch-size", type=int, help="images a process per iteration")
    train.add_argument("--size", help="input size WxH or one side, multiples of 32 (default: the config's)")
    train.add_argument("--lr", type=float, help="encoder learning rate")
    train.add_argument("--workers", type=int, help="data-loading processes")
    train.add_argument("--trans10k", metavar="ROOT", help="Trans10K-v2 root for the config's trans10k entries")
    train.add_argument("--stanford2d3d", metavar="ROOT", help="Stanford2D3D root for the config's entries")
    train.add_argument("--init", metavar="FILE", help="ImageNet PVT (or any) weights to start from; none: scratch")

    evaluate = commands.add_parser("eval", help="pixel accuracy, mIoU and per-class IoU of weights on a dataset")
    evaluate.add_argument("--weights", help="checkpoint (default: the bundled demo weights)")
    evaluate.add_argument("--allow-untrained", action="store_true",
                          help="evaluate ImageNet encoder weights alone (their decoder untrained)")
    evaluate.add_argument("--dataset", required=True, choices=("trans10k", "stanford2d3d", "synthetic"))
    evaluate.add_argument("--root", help="dataset root (a synthetic cache for synthetic; default: rendered now)")
    evaluate.add_argument("--split", help="split (default: test)")
    evaluate.add_argument("--scene", default="all", help="synthetic scene, or all (default: all)")
    evaluate.add_argument("--seed", type=int, default=None,
                          help="first synthetic seed, at least 1000000 (held out; default: 1000000)")
    evaluate.add_argument("--walks", type=int, default=20, help="synthetic walks (default: 20)")
    evaluate.add_argument("--frames", type=int, default=5, help="synthetic frames a walk (default: 5)")
    evaluate.add_argument("--size", help="model input WxH (default: the checkpoint's training size, else 512)")
    evaluate.add_argument("--variant", default="tiny", help="for checkpoints that do not say (default: tiny)")
    evaluate.add_argument("--heads", default="dual", help="for checkpoints that do not say (default: dual)")
    evaluate.add_argument("--batch-size", type=int, default=4, help="default: 4")
    evaluate.add_argument("--json", action="store_true",
                          help="print {head: {pixAcc, mIoU, per_class}}, and per_scene for --scene all")
    evaluate.add_argument("--sheet", metavar="PNG", help="also draw truth and predictions of a few images here")

    add_run_parsers(commands)
    add_export_parser(commands)
    add_view_parser(commands)

    info = commands.add_parser("info", help="what a recording holds, and what was recovered from a damaged one")
    info.add_argument("recording", metavar="FILE.mcap")
    info.add_argument("--json", action="store_true", help="print JSON")
    info.add_argument("--check", action="store_true",
                      help="read every chunk and frame, and list the frames that are damaged")
    return parser


def _add_source_options(parser: argparse.ArgumentParser, default_frames: int | None = None) -> None:
    what = "frames to render" if default_frames else "at most this many frames (default: all)"
    parser.add_argument("--frames", type=int, default=default_frames,
                        help=f"{what}" + (f" (default: {default_frames})" if default_frames else ""))
    parser.add_argument("--seed", type=int, default=0, help="seed of a synthetic scene (default: 0)")
    parser.add_argument("--glass-depth", default="through", choices=("through", "missing"),
                        help="synthetic depth on glass: what lies behind, or no measurement (default: through)")
    parser.add_argument("--depth-scale", type=float, help="depth PNG units a metre (default: 5000 TUM, 1000 plain)")


def _add_output_options(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("-o", "--output", required=True, help="the .mcap file to write")
    parser.add_argument("--force", action="store_true", help="replace the output file if it exists")


def _build(args: argparse.Namespace):
    from t4t_ar.model import build_model
    from t4t_ar.model.trans4trans import check_input_size

    model = build_model(args.variant, args.heads, args.embed_dim)
    try:
        check_input_size(args.size, args.size)
    except ValueError as error:
        raise UserError(f"--size {args.size}: {error}") from None
    return model


def cmd_model_info(args: argparse.Namespace) -> None:
    from t4t_ar.model.complexity import measure_complexity

    model = _build(args)
    figures = measure_complexity(model, args.size).as_dict()
    if args.json:
        print(json.dumps({"variant": model.variant, "heads": list(model.head_names), **figures}, indent=2))
        return
    print(f"Trans4Trans-{model.variant} with heads {', '.join(model.head_names)} at {args.size}x{args.size}")
    print(f"  paper's accounting: {figures['params_m']:.2f} M parameters, {figures['gflops']:.2f} GFLOPs")
    print("    (Linear and Conv2d multiply-accumulates; parameters without positional embeddings)")
    print(f"  full count:         {figures['params_m_full']:.2f} M parameters, {figures['gflops_full']:.2f} GFLOPs")
    print("    (torch's FlopCounterMode: 2 per multiply-accumulate, attention products included)")


def cmd_model_export(args: argparse.Namespace) -> None:
    from t4t_ar.model.onnx import export_onnx

    output = new_output(args.output, ".onnx", "the model", args.force, [args.weights])
    model, trained = _export_model(args)
    print(f"exporting Trans4Trans-{model.variant} ({', '.join(model.head_names)}) at {args.size}...", file=sys.stderr)
    path = export_onnx(model, output, args.size, trained)
    print(f"wrote {path} (input 'image' 1x3x{args.size}x{args.size}; outputs {', '.join(model.head_names)})")


def _export_model(args: argparse.Namespace):
    """The model `model export` writes and whether it is trained; an untrained one is announced loudly."""
    from t4t_ar.model import load_checkpoint
    from t4t_ar.model.weights import load_model

    if args.weights is None:
        _build(args)  # the size's own checks
        return load_model(None)[0], True
    model = _build(args)
    if args.weights == "random":
        print("t4t-ar: warning: --weights random: this network has never been trained and finds nothing real; "
              "the file is marked untrained, and run refuses it without --allow-untrained", file=sys.stderr)
        return model, False
    if load_checkpoint(model, args.weights).get("encoder_only"):
        print(f"t4t-ar: warning: {terminal_safe(args.weights)} holds ImageNet encoder weights only: the decoder is "
              "untrained, and the file is marked so", file=sys.stderr)
        return model, False
    return model, True


def cmd_bench(args: argparse.Namespace) -> None:
    from t4t_ar.bench import resolve_backends, run_benchmark
    from t4t_ar.model import build_model
    from t4t_ar.model.weights import load_model

    backends = resolve_backends(args.backend)
    for flag, value, least in (("--threads", args.threads, 1), ("--runs", args.runs, 1), ("--warmup", args.warmup, 0)):
        if value < least:
            raise UserError(f"{flag} {value} must be at least {least}")
    height, width = _parse_model_size(args.size)
    model = load_model(args.weights)[0] if args.weights else build_model(args.variant, args.heads, args.embed_dim)
    report = run_benchmark(model, (height, width), backends, args.threads, args.warmup, args.runs,
                           progress=not args.json)
    if args.json:
        print(json.dumps(report, indent=2))
        return
    print(f"Trans4Trans-{model.variant} ({', '.join(model.head_names)}) at {width}x{height}, "
          f"{args.threads} threads, {report['gflops_full']:.1f} GFLOP a frame (full count)")
    floor = report["floor_ms"]
    for backend in backends:
        row = report[backend]
        print(
            f"  {backend:>12}: median {row['median_ms']:7.1f} ms (min {row['min_ms']:.1f}, max {row['max_ms']:.1f}), "
            f"{row['fps']:5.2f} fps, {row['gflops_per_s']:6.1f} GFLOP/s, peak {row['peak_rss_mb']:.0f} MiB, "
            f"{row['median_ms'] / floor:.2f}x the floor, argmax as fp32 on "
            + " / ".join(f"{100 * share:.2f}%" for share in row["agreement"].values())
        )
    print(f"  matmul peak {report['matmul_peak_gflops_per_s']:.1f} GFLOP/s; floor {floor:.1f} ms a frame")
    if set(BACKEND_PAIR) <= set(backends):
        ratio = report["onnxruntime"]["median_ms"] / report["torch"]["median_ms"]
        print(f"  onnxruntime / torch time: {ratio:.2f}")
    best = report["best"]
    print(f"  best: {best['variant']} ({best['median_ms'] / floor:.2f}x the floor)" if best else
          "  best: none agrees with fp32 on 99% of every head's pixels")


def cmd_record(args: argparse.Namespace) -> int:
    from t4t_ar.outputs import source_inputs
    from t4t_ar.sources import open_source

    output = _output_path(args, source_inputs(args.source))
    source = open_source(args.source, frames=args.frames, seed=args.seed, depth_scale=args.depth_scale,
                         glass_depth=args.glass_depth)
    return _record(source, output)


def cmd_synth(args: argparse.Namespace) -> int:
    from t4t_ar.sources import SYNTHETIC_PREFIX, open_source

    output = _output_path(args)
    width, height = _parse_size(args.size)
    source = open_source(SYNTHETIC_PREFIX + args.scene, frames=args.frames, seed=args.seed,
                         glass_depth=args.glass_depth, size=(width, height))
    return _record(source, output)


def _parse_size(text: str, one_side: bool = False) -> tuple[int, int]:
    """(width, height) from WxH, or from one side for a square when `one_side`."""
    width, _, height = text.lower().partition("x")
    if one_side and not height:
        height = width
    if not (width.isdigit() and height.isdigit()):
        example = "WIDTHxHEIGHT or one side, e.g. 512 or 256x192" if one_side else "WIDTHxHEIGHT, e.g. 640x480"
        raise UserError(f"--size {text}: expected {example}")
    return int(width), int(height)


def _output_path(args: argparse.Namespace, inputs: Sequence[Path] = ()) -> Path:
    return recording_path(args.output, args.force, inputs)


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


def _record(source, output: Path) -> int:
    """Write every frame of `source` to `output` with a progress bar; cut short, it keeps what was written."""
    from tqdm import tqdm

    from t4t_ar.outputs import WriteFailed, live_recording

    try:
        with source, live_recording(output, {"source": source.description}) as writer, \
                tqdm(total=source.length, unit="frame", desc=output.name, file=sys.stderr) as bar:
            for frame in source:
                writer.write_frame(frame)
                bar.update()
    except WriteFailed as failure:
        print(f"t4t-ar: error: {failure}", file=sys.stderr)
        return 1
    if writer.frames == 0:
        raise UserError(f"{source.description}: no frames")
    print(f"wrote {output}: {writer.frames} frames from {source.description}")
    report_damage(source)  # a recording's damaged frames, skipped
    return 0


def cmd_info(args: argparse.Namespace) -> None:
    from t4t_ar.record import RecordingReader

    path = Path(args.recording)
    if not path.is_file():
        raise UserError(f"{path}: no such recording")
    with RecordingReader(path) as reader:
        if args.check:
            reader.check()
        info, total = reader.info(), len(reader)
    if info.frames == 0 and (info.recovered or info.damaged):
        why = info.damaged[0].reason if info.damaged else info.lost
        raise UserError(f"{path}: damaged, and no complete frame could be recovered ({why})")
    warning = _info_warning(info, total)
    if warning is not None:
        print(terminal_safe(f"t4t-ar: warning: {warning}"), file=sys.stderr)
    if args.json:
        print(json.dumps(info.as_dict(), indent=2))
        return
    print(terminal_safe(_describe_recording(info), keep_newlines=True))


def _describe_recording(info) -> str:
    lines = [str(info.path)]
    rate = f" at {(info.frames - 1) / info.duration_s:.1f} fps" if info.frames > 1 and info.duration_s > 0 else ""
    lines.append(f"  frames      {info.frames} over {info.duration_s:.2f} s{rate}")
    if info.intrinsics is not None:
        k = info.intrinsics
        lines.append(f"  resolution  {info.width}x{info.height}; fx {k.fx:.1f}, fy {k.fy:.1f}, cx {k.cx:.1f}, cy {k.cy:.1f}")
    for key, name in (("source", "source"), ("software", "made by"), ("segmenter", "segmenter"),
                      ("palette", "palette")):
        if key in info.metadata:  # one line each: a newline from the file is shown, not obeyed
            lines.append(f"  {name:<11} {terminal_safe(shortened(info.metadata[key]))}")
    if "weights" in info.metadata:
        digest = terminal_safe(info.metadata.get("weights_sha256", "")[:12])
        lines.append(f"  weights     {terminal_safe(shortened(info.metadata['weights']))}" +
                     (f" (sha256 {digest}…)" if digest else ""))
    lines.append(f"  labels      {', '.join(info.labels) if info.labels else 'none'}")
    lines.append(f"  guidance    {'yes' if info.has_guidance else 'no'}; audio {'yes' if info.has_audio else 'no'}")
    if info.recovered:
        lines.append(f"  damaged     recovered by scanning; lost {info.lost}")
    if info.checked:
        lines.append(f"  checked     {_checked_text(info)}")
    lines.append("  topics")
    width = max((len(topic) for topic in info.topics), default=0)
    lines.extend(f"    {topic:<{width}}  {count}" for topic, count in sorted(info.topics.items()))
    return "\n".join(lines)


def _info_warning(info, total: int) -> str | None:
    """The one warning line of `info`: what a scan recovered, what a check found damaged, or no frames at all."""
    from t4t_ar.record.info import damage_line

    parts = [f"recovered {info.frames} frames ({info.lost})"] if info.recovered else []
    if info.checked and info.damaged:
        parts.append(damage_line(info.damaged, total))
    if parts:
        return f"{info.path} is damaged; {'; '.join(parts)}"
    if total == 0:
        return f"{info.path} holds no t4t-ar camera frames (is it a recording of another program?)"
    return None


def _checked_text(info) -> str:
    """What `info --check` found, for the description."""
    from t4t_ar.record.info import frame_ranges

    if not info.damaged:
        return f"all {info.frames} frames read"
    return f"{info.frames} of {info.frames + len(info.damaged)} frames read; damaged: {frame_ranges(info.damaged)}"


def cmd_palette_list(_args: argparse.Namespace) -> None:
    from t4t_ar.render.palette import DEFAULT_PALETTE, bundled_palettes, load_palette

    for path in bundled_palettes():
        palette = load_palette(path)
        default = " (default)" if palette.name == DEFAULT_PALETTE else ""
        print(terminal_safe(f"{palette.name:<22} {palette.display:<8} {palette.description}{default}"))


def cmd_palette_check(args: argparse.Namespace) -> int:
    from t4t_ar.render.palette import load_palette
    from t4t_ar.render.palette_check import check_palette

    reports = [check_palette(load_palette(name), args.display) for name in args.palettes]
    if args.json:
        print(json.dumps([report.as_dict() for report in reports], indent=2))
    else:
        for report in reports:
            print(terminal_safe(_describe_check(report), keep_newlines=True))
    return 0 if all(report.passed for report in reports) else 1


def _describe_check(report) -> str:
    from t4t_ar.render.palette_check import GLASS_STUFF, MIN_DELTA_E

    lines = [f"{report.palette.name}: {'PASS' if report.passed else 'FAIL'} (judged on {', '.join(report.judged)})"]
    for display, result in report.displays.items():
        judged = "" if display in report.judged else "  (not judged)"
        weakest = min(result.classes, key=lambda name: result.classes[name][0])
        value, where = result.classes[weakest]
        lines.append(f"  {display:<8} min contrast {result.min_contrast:5.2f}:1 (needs {result.threshold:g}:1), "
                     f"weakest {weakest} on {where}{judged}")
        failing = [f"{name} {v:.2f} on {w}" for name, (v, w) in result.classes.items() if v < result.threshold]
        if failing and display in report.judged:
            lines.append(f"           below: {'; '.join(failing)}")
    visions = ", ".join(f"{vision} {value:.1f}" for vision, value in report.delta_e.items())
    lines.append(f"  glass classes ({', '.join(GLASS_STUFF)}) min CIEDE2000 {report.min_delta_e:.1f} "
                 f"(needs {MIN_DELTA_E:g}): {visions}")
    lines.extend(f"  problem: {problem}" for problem in report.problems)
    return "\n".join(lines)


def cmd_palette_preview(args: argparse.Namespace) -> None:
    import cv2

    from t4t_ar.render.palette import load_palette
    from t4t_ar.render.preview import preview_sheet

    palette = load_palette(args.palette)
    output = new_output(args.output, ".png", "the preview", args.force,
                        [args.palette, args.input, args.labels, args.general_labels])
    rgb, labels, depth = _preview_input(args)
    sheet = preview_sheet(rgb, labels, palette, depth)
    if not cv2.imwrite(str(output), sheet[:, :, ::-1]):
        raise UserError(f"{output}: could not be written")
    print(f"wrote {output} ({sheet.shape[1]}x{sheet.shape[0]}): {palette.name} under normal, protan, deutan and "
          "tritan vision and on an optical see-through display")


def _preview_input(args: argparse.Namespace):
    """rgb, labels and depth of the preview's frame: a recording's, or an image's with its label PNGs."""
    from t4t_ar.render.images import read_image_with_labels

    source = Path(args.input)
    if source.suffix.lower() == ".mcap":
        from t4t_ar.record import RecordingReader

        if not source.is_file():
            raise UserError(f"{source}: no such recording")
        with RecordingReader(source) as reader:
            if len(reader) == 0:
                raise UserError(f"{source}: the recording holds no frames")
            index = _readable_near(reader, len(reader) // 2) if args.frame is None else args.frame
            if not 0 <= index < len(reader):
                raise UserError(f"--frame {index}: {source} has frames 0 to {len(reader) - 1}")
            frame = reader.frame(index)
            report_damage(reader)  # the damaged frames passed over to find a readable one
        if not frame.labels:
            raise UserError(f"{source}: frame {index} has no labels to draw (record one with labels, e.g. t4t-ar synth)")
        return frame.rgb, frame.labels, frame.depth
    rgb, labels = read_image_with_labels(source, args.labels, args.general_labels)
    return rgb, labels, None


def _readable_near(reader, middle: int) -> int:
    """The first frame from `middle` on that can be read, else the last before it; RecordingError if none can."""
    from t4t_ar.record import RecordingError

    for index in (*range(middle, len(reader)), *range(middle - 1, -1, -1)):
        try:
            reader.frame(index)
            return index
        except RecordingError:  # damaged, and now listed as such
            continue
    reader.damage_report()  # raises: no frame can be read
    return middle


def _parse_model_size(text: str) -> tuple[int, int]:
    """(height, width) of a model input from WxH or one side."""
    from t4t_ar.model.trans4trans import check_input_size

    width, height = _parse_size(text, one_side=True)
    try:
        check_input_size(height, width)
    except ValueError as error:
        raise UserError(f"--size {text}: {error}") from None
    return height, width


def cmd_train(args: argparse.Namespace) -> None:
    import dataclasses

    from t4t_ar.train.config import load_config, run_folder
    from t4t_ar.train.engine import distributed_from_environment, train

    iterations = 0 if args.epochs is not None and args.iterations is None else args.iterations  # epochs count
    overrides = {"iterations": iterations, "epochs": args.epochs, "batch_size": args.batch_size,
                 "lr": args.lr, "workers": args.workers,
                 "size": list(_parse_model_size(args.size)) if args.size else None,
                 "init": ("" if args.init.lower() == "none" else args.init) if args.init else None}
    for flag, value, least in (("--iterations", args.iterations, 1), ("--epochs", args.epochs, 1),
                               ("--batch-size", args.batch_size, 1), ("--workers", args.workers, 0)):
        if value is not None and value < least:
            raise UserError(f"{flag} {value} must be at least {least}")
    config = load_config(args.config, overrides)
    roots = {"trans10k": args.trans10k, "stanford2d3d": args.stanford2d3d}
    config = dataclasses.replace(config, **{
        role: tuple(dataclasses.replace(entry, root=roots[entry.kind]) if roots.get(entry.kind) else entry
                    for entry in getattr(config, role)) for role in ("train", "val")})
    output = run_folder(config, args.output)
    result = train(config, output, resume=args.resume, device=args.device)
    if not distributed_from_environment().is_main:
        return
    print(f"wrote {result.checkpoint} after {result.iteration} iterations; {result.images_per_s:.1f} images/s "
          f"in training steps")
    if result.replicas_in_sync is not None:
        print(f"  replicas in sync: {'yes' if result.replicas_in_sync else 'NO'}")
    for head, scores in result.metrics.get("validation", {}).items():
        print(f"  validation {head}: mIoU {100 * scores['mIoU']:.2f}%, pixAcc {100 * scores['pixAcc']:.2f}%")
    print(f"  log {output / 'log.csv'}, curves {output / 'curves.png'}")


def cmd_eval(args: argparse.Namespace) -> None:
    import time

    from t4t_ar.model.weights import default_weights, describe_lineage, describe_weights, input_size, load_model
    from t4t_ar.train.evaluate import evaluate_by_group, summarise

    weights = Path(args.weights) if args.weights else default_weights()
    model, meta = load_model(weights, args.variant, args.heads)
    if meta.get("encoder_only") and not args.allow_untrained:
        raise UserError(f"{weights}: ImageNet encoder weights leave the decoder untrained: scores would mean "
                        "nothing; pass --allow-untrained to evaluate them anyway")
    size = _parse_model_size(args.size) if args.size else input_size(meta)
    if args.batch_size < 1:
        raise UserError(f"--batch-size {args.batch_size} must be at least 1")
    if args.sheet and Path(args.sheet).suffix.lower() != ".png":
        raise UserError(f"{args.sheet}: the sheet is a PNG; give a name ending in .png")
    dataset, what = _eval_dataset(args)
    heads = [head for head in model.head_names if head in dataset.heads]
    if not heads:
        raise UserError(f"the weights have heads {', '.join(model.head_names)}, but {what} labels "
                        f"{', '.join(dataset.heads)}")
    scenes = [view.scene for view in dataset.views] if _scored_by_scene(args) else None
    print(f"evaluating {describe_weights(weights, meta)} on {what} "
          f"({len(dataset)} image{'s' if len(dataset) != 1 else ''}) at {size[1]}x{size[0]}", file=sys.stderr)
    began = time.perf_counter()
    overall, by_scene = evaluate_by_group(model, dataset, heads, size, scenes, batch_size=args.batch_size,
                                          progress=not args.json)
    results, per_scene = summarise(overall), {scene: summarise(matrices) for scene, matrices in by_scene.items()}
    seconds = time.perf_counter() - began
    if args.sheet:
        _write_sheet(Path(args.sheet), model, dataset, heads, size, f"{describe_weights(weights, meta)} on {what}")
    if args.json:
        print(json.dumps({**results, **({"per_scene": per_scene} if scenes else {})}, indent=2))
        return
    lineage = describe_lineage(meta)
    if lineage:
        print(lineage)
    _print_scores(results)
    if per_scene:
        _print_per_scene(per_scene, heads)
    print(f"{len(dataset) / seconds:.1f} images/s", file=sys.stderr)


def _scored_by_scene(args: argparse.Namespace) -> bool:
    """Whether `t4t-ar eval` also scores each scene: synthetic walks rendered now through all the scenes."""
    return args.dataset == "synthetic" and not args.root and args.scene == "all"


def _print_scores(results: dict) -> None:
    """Each head's mIoU and pixel accuracy, then its IoU per class."""
    for head, scores in results.items():
        print(f"{head} head: mIoU {100 * scores['mIoU']:.2f}%, pixAcc {100 * scores['pixAcc']:.2f}% "
              f"({len(scores['per_class'])} classes present)")
        for name, iou in scores["per_class"].items():
            print(f"  {name:<12} {100 * iou:6.2f}")


def _print_per_scene(per_scene: dict, heads: Sequence[str]) -> None:
    """A table of each scene's mIoU per head."""
    width = max(len(scene) for scene in per_scene)
    print(f"{'mIoU by scene':<{width + 2}}" + "".join(f" {head:>11}" for head in heads))
    for scene, results in per_scene.items():
        print(f"  {scene:<{width}}" + "".join(f" {100 * results[head]['mIoU']:11.2f}" for head in heads))


def _write_sheet(path: Path, model, dataset, heads, size, title: str) -> None:
    import cv2

    from t4t_ar.train.prediction_sheet import prediction_sheet

    sheet = prediction_sheet(model, dataset, heads, size, title=title)
    if not cv2.imwrite(str(path), sheet[:, :, ::-1]):
        raise UserError(f"{path}: could not be written")
    print(f"wrote {path}", file=sys.stderr)


def _eval_dataset(args: argparse.Namespace):
    """The dataset `t4t-ar eval` scores and a few words naming it."""
    from t4t_ar.sources.synthetic import SCENES
    from t4t_ar.train.datasets import RenderedSynthetic, open_dataset
    from t4t_ar.train.synthetic_data import HELD_OUT_SEED, plan_views

    if args.dataset != "synthetic":
        if not args.root:
            raise UserError(f"--dataset {args.dataset} needs --root, the dataset's folder")
        split = args.split or "test"
        return open_dataset(args.dataset, args.root, split), f"{args.dataset} {split} ({args.root})"
    if args.root:
        return open_dataset("synthetic", args.root, "test"), f"the synthetic cache {args.root}"
    if args.scene != "all" and args.scene not in SCENES:
        raise UserError(f"--scene {args.scene}: unknown; choose all or one of {', '.join(SCENES)}")
    seed = HELD_OUT_SEED if args.seed is None else args.seed
    if seed < HELD_OUT_SEED:
        raise UserError(f"--seed {seed}: seeds below {HELD_OUT_SEED} may have been used in training; "
                        f"held-out seeds start at {HELD_OUT_SEED}")
    scenes = {name: 1.0 for name in SCENES} if args.scene == "all" else {args.scene: 1.0}
    views = plan_views(scenes, args.walks, args.frames, seed)
    return RenderedSynthetic(views), f"synthetic {args.scene} (seeds {seed}-{seed + args.walks - 1})"


def cmd_default(_args: argparse.Namespace) -> int:
    """The main job on its embedded default: the demo (a synthetic walk to a glass door, with the demo weights)."""
    return cmd_demo(build_parser().parse_args(["demo"]))


COMMANDS = {
    ("model", "info"): cmd_model_info,
    ("model", "export"): cmd_model_export,
    ("bench", None): cmd_bench,
    ("record", None): cmd_record,
    ("synth", None): cmd_synth,
    ("info", None): cmd_info,
    ("train", None): cmd_train,
    ("eval", None): cmd_eval,
    ("run", None): cmd_run,
    ("demo", None): cmd_demo,
    ("export", None): cmd_export,
    ("view", None): cmd_view,
    ("palette", "list"): cmd_palette_list,
    ("palette", "check"): cmd_palette_check,
    ("palette", "preview"): cmd_palette_preview,
    (None, None): cmd_default,
}


def main(argv: Sequence[str] | None = None) -> int:
    """Run t4t-ar; returns the exit status."""
    args = build_parser().parse_args(argv)
    subcommand = getattr(args, "model_command", None) or getattr(args, "palette_command", None)
    command = COMMANDS[(args.command, subcommand)]
    try:
        status = command(args)
    except (UserError, ValueError) as error:
        print(f"t4t-ar: error: {terminal_safe(error)}", file=sys.stderr)
        return USER_ERROR
    except BrokenPipeError:
        return _closed_pipe()
    except OSError as error:
        where = f"{error.filename}: " if error.filename else ""
        print(f"t4t-ar: error: {terminal_safe(where)}{terminal_safe(error.strerror or error)}", file=sys.stderr)
        return USER_ERROR
    except KeyboardInterrupt as interruption:
        print(f"t4t-ar: interrupted{f'; {interruption}' if str(interruption) else ''}", file=sys.stderr)
        return 130
    try:
        sys.stdout.flush()  # a closed pipe is often only found out here
    except BrokenPipeError:
        return _closed_pipe()
    return status or 0


def _closed_pipe() -> int:
    """Output went to a pipe that was closed (`| head`): stop quietly, as a tool killed by SIGPIPE does."""
    devnull = os.open(os.devnull, os.O_WRONLY)
    os.dup2(devnull, sys.stdout.fileno())  # so that the interpreter's own flush at exit cannot fail again
    return 128 + 13


if __name__ == "__main__":
    sys.exit(main())
