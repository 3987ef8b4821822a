"""Damaged recordings: random mutations read back, and the cost of reading past a damaged chunk.

Run from the repository root:

    .venv/bin/python benchmarks/recording_fuzz.py                       # 1000 mutations of a 24-frame recording
    .venv/bin/python benchmarks/recording_fuzz.py --recording recordings/corridor-glass-door.mcap --mutations 200

Each mutation (seeded) is one of: a bit flipped, 64 bytes overwritten, 4 kB zeroed, the file truncated, a range cut
out (spliced), a range copied in (duplicated), the summary or the footer destroyed. Every mutated file is read in
this process: opened, every frame iterated, every message read, `info()` and `damage_report()`; every 40th also
goes through the real `t4t-ar info --check` in its own process. Counted: tracebacks (any exception but
RecordingError, or a traceback or an exit other than 0 and 2 from the command), hangs (a case over its time limit)
and the frames recovered against those expected: every frame whose chunk, in the intact file, the damage does not
touch. Then reading every frame of the file with one damaged chunk is timed against reading the intact file.
"""

from __future__ import annotations

import argparse
import signal
import statistics
import subprocess
import sys
import tempfile
import time
from collections import Counter
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from mcap.reader import make_reader
from tqdm import tqdm

from recording_speed import synthetic_frames
from t4t_ar.record import RecordingError, RecordingReader, RecordingWriter

KINDS = ("bit flip", "64 B overwrite", "4 kB zeroed", "truncated", "spliced", "duplicated", "summary", "footer")
MAGIC_END = 8
CASE_LIMIT_S = 30.0
COMMAND_EVERY = 40
COMMAND = [str(Path(sys.executable).with_name("t4t-ar"))]


@dataclass(frozen=True)
class Mutation:
    """A damaged copy's bytes and the frame times it must still yield (None: the magic is gone, any error will do)."""

    kind: str
    data: bytes
    expected: frozenset[int] | None


class Hang(Exception):
    """A case ran past its time limit."""


def chunks(path: Path) -> list[tuple[int, int, frozenset[int]]]:
    """(start, end, times of the colour images it holds) of every chunk of the intact file, from its indexes."""
    with open(path, "rb") as stream:
        summary = make_reader(stream).get_summary()
    assert summary is not None, f"{path}: no summary (the intact file has one)"
    rgb = {i for i, channel in summary.channels.items() if channel.topic == "/camera/rgb"}
    found = []
    for index in summary.chunk_indexes:
        stream_times = _chunk_rgb_times(path, index.message_index_offsets, rgb)
        found.append((index.chunk_start_offset, index.chunk_start_offset + index.chunk_length, stream_times))
    return sorted(found)


def _chunk_rgb_times(path: Path, offsets: dict[int, int], rgb: set[int]) -> frozenset[int]:
    """The log times in the chunk's colour-image message index."""
    from mcap.data_stream import ReadDataStream
    from mcap.records import MessageIndex

    times: set[int] = set()
    with open(path, "rb") as stream:
        for channel_id in rgb & set(offsets):
            stream.seek(offsets[channel_id] + 9)
            times.update(t for t, _ in MessageIndex.read(ReadDataStream(stream)).records)
    return frozenset(times)


def mutate(data: bytes, spans: list[tuple[int, int, frozenset[int]]], rng: np.random.Generator) -> Mutation:
    """One random mutation of `data` and what it must keep."""
    kind = KINDS[int(rng.integers(len(KINDS)))]
    size = len(data)
    every = frozenset().union(*(times for _, _, times in spans))
    out = bytearray(data)
    summary_start = min(max(int.from_bytes(data[-28:-20], "little"), MAGIC_END), size - 28)

    def keeping(lost) -> frozenset[int]:
        return every - frozenset().union(*(times for start, end, times in spans if lost(start, end)))

    if kind in ("bit flip", "64 B overwrite", "4 kB zeroed"):
        length = {"bit flip": 1, "64 B overwrite": 64, "4 kB zeroed": 4096}[kind]
        at = int(rng.integers(0, size - 1))
        if kind == "bit flip":
            out[at] ^= 1 << int(rng.integers(8))
        else:
            out[at: at + length] = rng.bytes(length) if kind == "64 B overwrite" else bytes(length)
            del out[size:]
        expected = keeping(lambda start, end: start < at + length and at < end)
        return Mutation(kind, bytes(out), None if at < MAGIC_END else expected)
    if kind == "truncated":
        cut = int(rng.integers(MAGIC_END, size))
        return Mutation(kind, data[:cut], keeping(lambda start, end: end > cut))
    if kind == "spliced":
        at = int(rng.integers(MAGIC_END, size - 1))
        end_at = min(size, at + int(rng.integers(1, 64 * 1024)))
        return Mutation(kind, data[:at] + data[end_at:], keeping(lambda start, end: start < end_at and at < end))
    if kind == "duplicated":
        at = int(rng.integers(MAGIC_END, size - 1))
        piece = data[at: at + int(rng.integers(1, 64 * 1024))]
        where = int(rng.integers(MAGIC_END, size))
        return Mutation(kind, data[:where] + piece + data[where:], keeping(lambda start, end: start < where < end))
    if kind == "summary":
        out[summary_start: size - 28] = rng.bytes(size - 28 - summary_start)
        return Mutation(kind, bytes(out), every)
    out[size - 28:] = rng.bytes(28)
    return Mutation(kind, bytes(out), every)


def read_back(path: Path) -> tuple[set[int], str | None]:
    """The frame times read from `path` through every reading path, and the first unexpected exception, if any."""
    times: set[int] = set()
    try:
        with RecordingReader(path) as reader:
            times.update(frame.timestamp_ns for frame in reader)
            for _ in reader.messages():
                pass
            reader.info()
            reader.damage_report()  # RecordingError when no frame could be read
    except RecordingError:
        pass
    except Hang:
        raise
    except Exception as error:  # what the fuzzing is for: anything else is a bug
        return times, f"{type(error).__name__}: {error}"
    return times, None


def _alarm(_signal, _frame) -> None:
    raise Hang()


def check_command(path: Path) -> str | None:
    """What is wrong with `t4t-ar info --check` on `path`, or None."""
    try:
        result = subprocess.run([*COMMAND, "info", "--check", str(path)], capture_output=True, text=True, timeout=120)
    except subprocess.TimeoutExpired:
        return "hang"
    lines = [line for line in result.stderr.splitlines() if line.strip()]
    if "Traceback" in result.stderr or result.returncode not in (0, 2):
        return f"exit {result.returncode}: {result.stderr[-300:]}"
    if (result.returncode == 2 and len(lines) != 1) or len(lines) > 1:
        return f"exit {result.returncode} with {len(lines)} lines on stderr"
    return None


def fuzz(source: Path, mutations: int, seed: int, folder: Path) -> dict:
    """Counts over `mutations` random mutations of `source`."""
    data = source.read_bytes()
    spans = chunks(source)
    rng = np.random.default_rng(seed)
    totals: Counter = Counter()
    by_kind: dict[str, Counter] = {kind: Counter() for kind in KINDS}
    problems: list[str] = []
    signal.signal(signal.SIGALRM, _alarm)
    for case in tqdm(range(mutations), unit="case", file=sys.stderr):
        mutation = mutate(data, spans, rng)
        path = folder / "mutated.mcap"
        path.write_bytes(mutation.data)
        counts = by_kind[mutation.kind]
        counts["cases"] += 1
        signal.setitimer(signal.ITIMER_REAL, CASE_LIMIT_S)
        try:
            times, error = read_back(path)
        except Hang:
            times, error = set(), None
            counts["hangs"] += 1
            problems.append(f"case {case} ({mutation.kind}): hang")
        finally:
            signal.setitimer(signal.ITIMER_REAL, 0)
        if error is not None:
            counts["tracebacks"] += 1
            problems.append(f"case {case} ({mutation.kind}): {error}")
        if mutation.expected is not None:
            counts["expected"] += len(mutation.expected)
            counts["recovered"] += len(times & mutation.expected)
            if not mutation.expected <= times:
                counts["short cases"] += 1
                problems.append(f"case {case} ({mutation.kind}): {len(mutation.expected - times)} intact frames lost")
        counts["extra"] += len(times - frozenset().union(*(t for _, _, t in spans)))
        if case % COMMAND_EVERY == 0:
            counts["commands"] += 1
            wrong = check_command(path)
            if wrong is not None:
                counts["command failures"] += 1
                problems.append(f"case {case} ({mutation.kind}), t4t-ar info --check: {wrong}")
    for counts in by_kind.values():
        totals.update(counts)
    return {"by_kind": by_kind, "totals": totals, "problems": problems}


def time_reading(path: Path, repeats: int) -> float:
    """The median seconds to open `path` and read every frame that can be read."""
    seconds = []
    for _ in range(repeats):
        start = time.perf_counter()
        with RecordingReader(path) as reader:
            for _ in reader:
                pass
        seconds.append(time.perf_counter() - start)
    return statistics.median(seconds)


def damaged_copies(source: Path, folder: Path) -> dict[str, Path]:
    """The file with one bit flipped in its middle chunk, with and without its summary."""
    data = bytearray(source.read_bytes())
    spans = chunks(source)
    start, end, _ = spans[len(spans) // 2]
    data[(start + end) // 2] ^= 0x10
    summary_start = int.from_bytes(data[-28:-20], "little")
    made = {"one damaged chunk": folder / "damaged.mcap", "one damaged chunk, no summary": folder / "cut.mcap"}
    made["one damaged chunk"].write_bytes(data)
    made["one damaged chunk, no summary"].write_bytes(data[:summary_start])
    return made


def write_source(folder: Path, frames: int, width: int, height: int) -> Path:
    path = folder / "fuzzed.mcap"
    with RecordingWriter(path, metadata={"source": "fuzz benchmark"}) as writer:
        for frame in synthetic_frames(frames, width, height, labels=True):
            writer.write_frame(frame)
    return path


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--recording", type=Path, help="fuzz this file (default: a generated one)")
    parser.add_argument("--frames", type=int, default=24, help="frames of the generated recording (default: 24)")
    parser.add_argument("--size", default="160x120", help="its frame size (default: 160x120)")
    parser.add_argument("--mutations", type=int, default=1000)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--repeats", type=int, default=7, help="timed reads of each file (default: 7)")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as name:
        folder = Path(name)
        width, height = (int(side) for side in args.size.split("x"))
        source = args.recording or write_source(folder, args.frames, width, height)
        with RecordingReader(source) as reader:
            frames, size = len(reader), source.stat().st_size
        result = fuzz(source, args.mutations, args.seed, folder)
        timed = {"intact": time_reading(source, args.repeats)}
        for what, path in damaged_copies(source, folder).items():
            timed[what] = time_reading(path, args.repeats)
    print(f"{source.name if args.recording else 'generated'}: {frames} frames, {size / 1e6:.2f} MB; "
          f"{args.mutations} mutations, seed {args.seed}")
    print()
    print("| mutation | cases | tracebacks | hangs | intact frames recovered | `info --check` runs (failed) |")
    print("|---|---|---|---|---|---|")
    for kind, counts in [*result["by_kind"].items(), ("all", result["totals"])]:
        recovered = f"{counts['recovered']} of {counts['expected']}" if counts["expected"] else "-"
        print(f"| {kind} | {counts['cases']} | {counts['tracebacks']} | {counts['hangs']} | {recovered} | "
              f"{counts['commands']} ({counts['command failures']}) |")
    print()
    print(f"| file | read every frame (median of {args.repeats}) | against intact |")
    print("|---|---|---|")
    for what, seconds in timed.items():
        print(f"| {what} | {seconds * 1000:.1f} ms | {seconds / timed['intact']:.2f}x |")
    print(f"\nframes read that were never written: {result['totals']['extra']}")
    for problem in result["problems"][:20]:
        print(f"  problem: {problem}")
    if len(result["problems"]) > 20:
        print(f"  ... and {len(result['problems']) - 20} more problems")


if __name__ == "__main__":
    main()
