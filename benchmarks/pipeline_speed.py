"""How long does each stage of `t4t-ar run` take a frame, the network aside? Milliseconds at 640x480.

Frames are rendered (and segmented) first and kept in memory, so that the timed loop runs alone on the cores,
as it does on a live camera; segmentation comes from the oracle or the demo weights (--segmenter). Then every
frame goes through scene analysis, guidance, fusion, the overlay and the recorder (to a temporary MCAP, speech
synthesised in the background as in a run), through the same `pipeline.run` as `t4t-ar run`. Reported: each
stage's mean time a frame (recording runs on its own thread, alongside the next frame's work) and the wall-clock
time a frame. Usage:
  .venv/bin/python benchmarks/pipeline_speed.py [--scene corridor-glass-door] [--frames 90] [--size 640x480]
      [--segmenter oracle|onnxruntime] [--json]
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from tqdm import tqdm

from t4t_ar.perception.segmenter import open_segmenter
from t4t_ar.perception.speech import Speaker, SpeechQueue
from t4t_ar.pipeline import STAGES, Pipeline, run
from t4t_ar.record import RecordingWriter
from t4t_ar.render.overlay import OverlayRenderer
from t4t_ar.render.palette import load_palette
from t4t_ar.sources.synthetic import SyntheticSource


class _FixedSegmenter:
    """Hands out segmentations made beforehand, so the timed loop does no network work."""

    name, description = "precomputed", "precomputed"

    def __init__(self, segmentations):
        self.segmentations, self.index = segmentations, 0

    def segment(self, frame):
        result = self.segmentations[self.index]
        self.index += 1
        return result


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scene", default="corridor-glass-door")
    parser.add_argument("--frames", type=int, default=90)
    parser.add_argument("--size", default="640x480")
    parser.add_argument("--segmenter", default="oracle", choices=("oracle", "onnxruntime", "torch"))
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    width, height = (int(side) for side in args.size.lower().split("x"))
    source = SyntheticSource(args.scene, frames=args.frames, width=width, height=height)
    frames = list(tqdm(source, total=args.frames, desc="rendering", unit="frame", file=sys.stderr))
    network = open_segmenter(args.segmenter)
    segmentations = [network.segment(frame) for frame in tqdm(frames, desc="segmenting", file=sys.stderr)]
    pipeline = Pipeline(_FixedSegmenter(segmentations), OverlayRenderer(load_palette("high-contrast")))
    finished: list[float] = []
    with tempfile.TemporaryDirectory() as folder, \
            RecordingWriter(Path(folder) / "bench.mcap") as writer, SpeechQueue(Speaker()) as speech:
        run(tqdm(frames, desc="timing", file=sys.stderr), pipeline, writer, speech,
            on_frame=lambda _: finished.append(time.perf_counter()))
    summary = pipeline.summary
    intervals = 1000 * np.diff(finished)
    report = {"scene": args.scene, "size": f"{width}x{height}", "frames": args.frames, "segmenter": args.segmenter,
              "mean_ms": {stage: round(summary.mean_ms(stage), 2) for stage in STAGES if stage != "segment"},
              "wall_ms_per_frame": round(1000 * summary.wall_s / summary.frames, 2),
              "median_interval_ms": round(float(np.median(intervals)), 2),
              "p90_interval_ms": round(float(np.percentile(intervals, 90)), 2)}
    if args.json:
        print(json.dumps(report, indent=2))
    else:
        print(f"{args.scene} at {width}x{height}, {args.frames} frames, labels from {args.segmenter}")
        for stage, value in report["mean_ms"].items():
            where = " (recorder thread)" if stage == "record" else ""
            print(f"  {stage:>8}: {value:6.2f} ms a frame{where}")
        print(f"  wall clock, all but the network: {report['wall_ms_per_frame']:.2f} ms a frame "
              f"(between frames: median {report['median_interval_ms']:.2f}, 90th percentile "
              f"{report['p90_interval_ms']:.2f})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
