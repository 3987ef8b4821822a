"""A tiny synthetic cache and training configurations that run in seconds on a CPU."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import tomli_w

from t4t_ar.train.synthetic_data import plan_views, write_cache

CACHE_SPEC: dict[str, Any] = {"kind": "synthetic", "scenes": {"corridor-glass-door": 1.0, "kitchen-glassware": 1.0},
                              "walks": 2, "frames_per_walk": 3, "first_seed": 7, "width": 64, "height": 48}
"""Six 64x48 images: three of a walk to a glass door, three of glassware on kitchen shelves."""


def make_cache(folder: Path) -> Path:
    """Render `CACHE_SPEC` into `folder`."""
    views = plan_views(CACHE_SPEC["scenes"], CACHE_SPEC["walks"], CACHE_SPEC["frames_per_walk"],
                       CACHE_SPEC["first_seed"])
    return write_cache(folder, views, CACHE_SPEC["width"], CACHE_SPEC["height"], workers=1)


def write_config(path: Path, cache: Path, **fields: Any) -> Path:
    """A dual-head Trans4Trans-T config at 64x64 on the cache (training and validation), with `fields` on top."""
    config: dict[str, Any] = {
        "name": "tiny-test", "variant": "tiny", "heads": "dual", "size": [64, 64], "batch_size": 2,
        "iterations": 4, "lr": 1e-3, "workers": 0, "log_every": 1, "checkpoint_every": 1000, "seed": 3,
        "train": [{**CACHE_SPEC, "root": str(cache)}], "val": [{**CACHE_SPEC, "root": str(cache)}],
    }
    config.update(fields)
    path.write_text(tomli_w.dumps(config))
    return path
