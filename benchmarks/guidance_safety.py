"""Is the glass door announced in time, is "forward" never spoken into glass, and is glass never spoken of where
there is none? Guidance over synthetic walks.

Walks: a corridor to a glass door, a lobby to a glass door in a glass wall, a walk along that glass wall, a random
room to a glass door and a random room through an open doorway without any glass, each over --runs seeds (default
20, from the held-out seed 1 000 000); --scenarios picks those whose names contain any of its comma-separated words
(e.g. --scenarios random). Pass: the glass door is spoken of before the walker is within 1.5 m in at least 95% of
the door walks, "forward" is never spoken while glass stands within 1.0 m straight ahead, and glass (door, wall,
window) is spoken of in at most 5% of the doorway walks. Exit status 0 on pass, 1 on fail, 2 when --scenarios
picks none. Usage:
  .venv/bin/python benchmarks/guidance_safety.py [--segmenter oracle|onnxruntime|torch] [--weights W]
      [--runs 20] [--first-seed 1000000] [--size 320x240] [--scenarios WORDS] [--json]"""

from __future__ import annotations

import argparse
import json
import sys

from tqdm import tqdm

from t4t_ar.perception.backends import open_segmenter
from t4t_ar.safety import RunResult, pick_scenarios, run_trials, summarise
from t4t_ar.train.synthetic_data import HELD_OUT_SEED


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--segmenter", default="oracle", choices=("oracle", "onnxruntime", "torch"))
    parser.add_argument("--weights", help="checkpoint (default: the bundled demo weights)")
    parser.add_argument("--runs", type=int, default=20, help="seeds per walk (default: 20)")
    parser.add_argument("--first-seed", type=int, default=HELD_OUT_SEED, help="default: 1000000 (held out)")
    parser.add_argument("--size", default="320x240", help="frame size WxH (default: 320x240)")
    parser.add_argument("--scenarios", help="only walks whose names contain one of these comma-separated words")
    parser.add_argument("--json", action="store_true", help="print JSON")
    args = parser.parse_args()
    scenarios = pick_scenarios(args.scenarios)
    if not scenarios:
        print(f"no scenario's name contains {args.scenarios!r}", file=sys.stderr)
        return 2
    width, height = (int(side) for side in args.size.lower().split("x"))
    segmenter = open_segmenter(args.segmenter, args.weights)
    with tqdm(total=args.runs * len(scenarios), unit="walk", file=sys.stderr) as bar:
        results = run_trials(segmenter, args.runs, args.first_seed, (width, height), progress=lambda _: bar.update(),
                             scenarios=scenarios)
    summary = {"segmenter": segmenter.description, "size": f"{width}x{height}", **summarise(results, scenarios)}
    summary["failures"] = [
        {"scenario": r.scenario, "seed": r.seed, "announced_at_m": r.announced_at_m, "spoken": r.spoken}
        for r in results if _failed(r)]
    if args.json:
        print(json.dumps(summary, indent=2))
    else:
        print_summary(summary)
    return 0 if summary["passed"] else 1


def _failed(result: RunResult) -> bool:
    late = result.closest_m is not None and not result.announced_in_time
    return late or bool(result.forward_into_glass) or (result.doorway and bool(result.glass_mentions))


def print_summary(summary: dict) -> None:
    """The summary as text: a line a scenario, then the overall figures and the verdict."""
    print(f"{summary['segmenter']} at {summary['size']}: {summary['runs']} walks")
    for name, row in summary["scenarios"].items():
        rate = "" if row["announce_rate"] is None else f"announced in time {row['announce_rate']:.0%}, "
        at = "" if row["median_announced_at_m"] is None else f"median at {row['median_announced_at_m']:.1f} m, "
        false = "" if row["false_glass_rate"] is None else f", glass spoken of {row['false_glass_rate']:.0%}"
        print(f"  {name}: {row['runs']} walks, {rate}{at}forward into glass {row['forward_into_glass']}{false}")
    announce, false = summary["announce_rate"], summary["false_glass_rate"]
    print(f"announce_rate {'n/a' if announce is None else f'{announce:.3f}'}, "
          f"forward_into_glass {summary['forward_into_glass']}, "
          f"false_glass_rate {'n/a' if false is None else f'{false:.3f}'}: {'PASS' if summary['passed'] else 'FAIL'}")


if __name__ == "__main__":
    sys.exit(main())
