"""How fast does the overlay renderer draw? Milliseconds per 640x480 frame for each bundled palette and display.

The frames are a synthetic walk's (corridor-glass-door and kitchen-glassware, with both label sets and depth,
rendered once beforehand); each palette draws every frame several times with labels and distances.
Usage: .venv/bin/python benchmarks/overlay_speed.py [--frames 20] [--repeats 5]
"""

from __future__ import annotations

import argparse
import time

import cv2
import numpy as np
from tqdm import tqdm

from t4t_ar.render.overlay import OverlayRenderer
from t4t_ar.render.palette import bundled_palettes, load_palette
from t4t_ar.sources.synthetic import SyntheticSource


def sample_frames(count: int) -> list:
    """Frames of two synthetic walks, half each."""
    frames = []
    for scene in ("corridor-glass-door", "kitchen-glassware"):
        source = SyntheticSource(scene, frames=count, seed=0)
        frames += [source.frame(i) for i in range(0, count, 2)]
    return frames


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=20)
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args()
    cv2.setNumThreads(2)
    frames = sample_frames(args.frames)
    print(f"overlay renderer, {len(frames)} frames of 640x480, {args.repeats} repeats, ms a frame")
    for path in tqdm(bundled_palettes(), unit="palette", leave=False):
        palette = load_palette(path)
        for display in ("video", "optical"):
            renderer = OverlayRenderer(palette, display)
            renderer.render(frames[0].rgb, frames[0].labels, frames[0].depth)
            times = []
            for _ in range(args.repeats):
                for frame in frames:
                    start = time.perf_counter()
                    renderer.render(frame.rgb, frame.labels, frame.depth)
                    times.append((time.perf_counter() - start) * 1000)
            timed = np.array(times)
            tqdm.write(f"  {palette.name:<22} {display:<8} median {np.median(timed):5.2f}"
                       f"  p95 {np.percentile(timed, 95):5.2f}")


if __name__ == "__main__":
    main()
