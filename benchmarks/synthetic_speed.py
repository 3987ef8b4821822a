"""How fast does the synthetic source render? Frames per second of each scene, sensor model included.

Each scene is built, then `--frames` frames of its walk are timed as a user gets them, by iterating the
source (ray casting, shading, glass, sensor model and RGBDFrame checks; the first frame is left out).
Usage: .venv/bin/python benchmarks/synthetic_speed.py [--frames 60] [--width 640] [--height 480] [--scene NAME]
"""

from __future__ import annotations

import argparse
import time

from tqdm import tqdm

from t4t_ar.sources.synthetic import SCENES, SyntheticSource


def frames_per_second(scene: str, frames: int, width: int, height: int) -> float:
    """Measured frames per second of one scene's walk, after its first frame."""
    source = SyntheticSource(scene, frames=frames + 1, seed=0, width=width, height=height)
    walk = iter(tqdm(source, desc=scene, unit="frame", leave=False, total=frames + 1))
    next(walk)
    start = time.perf_counter()
    for _ in walk:
        pass
    return frames / (time.perf_counter() - start)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=60)
    parser.add_argument("--width", type=int, default=640)
    parser.add_argument("--height", type=int, default=480)
    parser.add_argument("--scene", choices=SCENES, action="append", help="scene to time (repeatable; default all)")
    args = parser.parse_args()
    results = {scene: frames_per_second(scene, args.frames, args.width, args.height) for scene in args.scene or SCENES}
    print(f"synthetic source, {args.width}x{args.height}, {args.frames} frames each")
    for scene, fps in results.items():
        print(f"  {scene:22s} {fps:6.1f} frames/s")
    print(f"  {'slowest':22s} {min(results.values()):6.1f} frames/s")


if __name__ == "__main__":
    main()
