"""How fast do training and evaluation run here? Images a second for Trans4Trans-T dual head.

Training: full optimisation steps (forward, cross-entropy on both heads, backward, AdamW) on random batches,
timed after warm-up steps; evaluation: forward passes without gradients. Data loading is left out (it runs in
worker processes alongside). `--modes` times training in other settings too: `bf16` (autocast, as
`precision = "bf16"`), `bf16-cl` (and channels-last), `bf16-compile` (and torch.compile; its compilation is left
out of the timing). Usage:
  .venv/bin/python benchmarks/training_speed.py [--sizes 256x192 512x512] [--batch 8] [--steps 5]
      [--modes fp32 bf16 bf16-cl bf16-compile] [--json]
"""

from __future__ import annotations

import argparse
import json
import time
from typing import cast

import torch
from tqdm import tqdm

from t4t_ar.model import build_model
from t4t_ar.train.config import config_from_dict
from t4t_ar.train.engine import make_optimizer, train_step

MODES = ("fp32", "bf16", "bf16-cl", "bf16-compile")


def training_rate(width: int, height: int, batch: int, steps: int, warmup: int, mode: str = "fp32") -> float:
    """Training images a second at WxH in `mode` (one of MODES)."""
    torch.manual_seed(0)
    layout = torch.channels_last if mode == "bf16-cl" else torch.contiguous_format
    model = build_model("tiny", "dual").train().to(memory_format=layout)
    config = config_from_dict({"name": "bench", "train": [{"kind": "trans10k", "root": "-"}]})
    optimizer = make_optimizer(model, config)
    # Compiling a module gives a module (an OptimizedModule), which torch's annotations do not say.
    run = cast(torch.nn.Module, torch.compile(model)) if mode == "bf16-compile" else model
    autocast = None if mode == "fp32" else torch.bfloat16
    images = torch.randn(batch, 3, height, width).contiguous(memory_format=layout)
    targets = {"transparent": torch.randint(0, 12, (batch, height, width)),
               "general": torch.randint(0, 13, (batch, height, width))}
    seconds = 0.0
    for step in tqdm(range(warmup + steps), desc=f"training {width}x{height}", leave=False):
        began = time.perf_counter()
        train_step(run, optimizer, images, targets, autocast=autocast)
        if step >= warmup:
            seconds += time.perf_counter() - began
    return batch * steps / seconds


@torch.no_grad()
def evaluation_rate(width: int, height: int, batch: int, steps: int, warmup: int) -> float:
    """Evaluation images a second at WxH (both heads)."""
    model = build_model("tiny", "dual").eval()
    images = torch.randn(batch, 3, height, width)
    seconds = 0.0
    for step in tqdm(range(warmup + steps), desc=f"evaluating {width}x{height}", leave=False):
        began = time.perf_counter()
        model(images)
        if step >= warmup:
            seconds += time.perf_counter() - began
    return batch * steps / seconds


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", nargs="+", default=["256x192", "512x512"], help="WxH each")
    parser.add_argument("--batch", type=int, default=8)
    parser.add_argument("--steps", type=int, default=5)
    parser.add_argument("--warmup", type=int, default=2)
    parser.add_argument("--modes", nargs="+", default=["fp32"], choices=MODES, help="training settings to time")
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    report = {}
    for size in args.sizes:
        width, height = (int(side) for side in size.lower().split("x"))
        batch = args.batch if width * height <= 256 * 256 else max(1, args.batch // 2)
        report[size] = {"batch": batch, "threads": torch.get_num_threads(),
                        "train_images_per_s": {mode: training_rate(width, height, batch, args.steps, args.warmup, mode)
                                               for mode in args.modes},
                        "eval_images_per_s": evaluation_rate(width, height, batch, args.steps, args.warmup)}
    if args.json:
        print(json.dumps(report, indent=2))
        return
    for size, row in report.items():
        rates = ", ".join(f"{mode} {rate:.2f}" for mode, rate in row["train_images_per_s"].items())
        print(f"{size}: training images/s {rates} (batch {row['batch']}), "
              f"evaluation {row['eval_images_per_s']:.2f} images/s, {row['threads']} threads")


if __name__ == "__main__":
    main()
