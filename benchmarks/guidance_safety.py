"""Is the glass door announced in time, and is "forward" never spoken into glass? Guidance over synthetic walks.

Walks: a corridor to a glass door, a lobby to a glass door in a glass wall, and a walk along that glass wall,
each over --runs seeds (default 20, from the held-out seed 1 000 000). Pass: the glass door is spoken of before
the walker is within 1.5 m in at least 95% of the door walks, and "forward" is never spoken while glass stands
within 1.0 m straight ahead. Exit status 0 on pass, 1 on fail. Usage:
  .venv/bin/python benchmarks/guidance_safety.py [--segmenter oracle|onnxruntime|torch] [--weights W]
      [--runs 20] [--first-seed 1000000] [--size 320x240] [--json]
"""

from __future__ import annotations

import argparse
import json
import sys

from tqdm import tqdm

from t4t_ar.perception.segmenter import open_segmenter
from t4t_ar.safety import SCENARIOS, run_trials, summarise
from t4t_ar.train.synthetic_data import HELD_OUT_SEED


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--segmenter", default="oracle", choices=("oracle", "onnxruntime", "torch"))
    parser.add_argument("--weights", help="checkpoint (default: the bundled demo weights)")
    parser.add_argument("--runs", type=int, default=20, help="seeds per walk (default: 20)")
    parser.add_argument("--first-seed", type=int, default=HELD_OUT_SEED, help="default: 1000000 (held out)")
    parser.add_argument("--size", default="320x240", help="frame size WxH (default: 320x240)")
    parser.add_argument("--json", action="store_true", help="print JSON")
    args = parser.parse_args()
    width, height = (int(side) for side in args.size.lower().split("x"))
    segmenter = open_segmenter(args.segmenter, args.weights)
    with tqdm(total=args.runs * len(SCENARIOS), unit="walk", file=sys.stderr) as bar:
        results = run_trials(segmenter, args.runs, args.first_seed, (width, height), progress=lambda _: bar.update())
    summary = {"segmenter": segmenter.description, "size": f"{width}x{height}", **summarise(results)}
    summary["failures"] = [
        {"scenario": r.scenario, "seed": r.seed, "announced_at_m": r.announced_at_m, "spoken": r.spoken}
        for r in results if (r.closest_m is not None and not r.announced_in_time) or r.forward_into_glass]
    if args.json:
        print(json.dumps(summary, indent=2))
    else:
        print(f"{summary['segmenter']} at {summary['size']}: {summary['runs']} walks")
        for name, row in summary["scenarios"].items():
            rate = "" if row["announce_rate"] is None else f"announced in time {row['announce_rate']:.0%}, "
            at = "" if row["median_announced_at_m"] is None else f"median at {row['median_announced_at_m']:.1f} m, "
            print(f"  {name}: {row['runs']} walks, {rate}{at}forward into glass {row['forward_into_glass']}")
        print(f"announce_rate {summary['announce_rate']:.3f}, forward_into_glass {summary['forward_into_glass']}: "
              f"{'PASS' if summary['passed'] else 'FAIL'}")
    return 0 if summary["passed"] else 1


if __name__ == "__main__":
    sys.exit(main())
