"""Make a trained run the bundled demo weights: score it on held-out synthetic walks, store it as float16.

The score goes into the checkpoint's metadata (`training.held_out`), next to the run's config, so the weights
say what they are and how well they do. Usage:
  .venv/bin/python scripts/bundle_demo_weights.py runs/synthetic-demo/model.pt [--walks 40] [--frames 5]
"""

from __future__ import annotations

import argparse
import json
import time

from t4t_ar.model import save_checkpoint
from t4t_ar.model.weights import DEMO_LABEL, DEMO_WEIGHTS, input_size, load_model
from t4t_ar.sources.synthetic import SCENES
from t4t_ar.train.datasets import RenderedSynthetic
from t4t_ar.train.evaluate import evaluate, summarise
from t4t_ar.train.synthetic_data import HELD_OUT_SEED, plan_views


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("run_checkpoint")
    parser.add_argument("--walks", type=int, default=40)
    parser.add_argument("--frames", type=int, default=5)
    args = parser.parse_args()
    model, meta = load_model(args.run_checkpoint)
    training = dict(meta["training"])
    views = plan_views({name: 1.0 for name in SCENES}, args.walks, args.frames, HELD_OUT_SEED)
    began = time.perf_counter()
    results = summarise(evaluate(model, RenderedSynthetic(views), model.head_names, input_size(meta)))
    seconds = time.perf_counter() - began
    training["held_out"] = {
        "what": f"{len(views)} frames of {args.walks} synthetic walks through {', '.join(SCENES)} (equal shares), "
                f"seeds {HELD_OUT_SEED}-{HELD_OUT_SEED + args.walks - 1}, never used in training; 320x240",
        "results": results,
    }
    training["description"] = DEMO_LABEL
    path = save_checkpoint(model, DEMO_WEIGHTS, training, half=True)
    print(json.dumps({head: {"mIoU": r["mIoU"], "pixAcc": r["pixAcc"]} for head, r in results.items()}, indent=2))
    print(f"wrote {path} ({path.stat().st_size / 2**20:.1f} MiB); held-out evaluation took {seconds:.0f} s "
          f"({len(views) / seconds:.1f} images/s including rendering)")


if __name__ == "__main__":
    main()
