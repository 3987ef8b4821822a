"""Which variants are offered, which one auto may choose, and the record of that choice."""

from __future__ import annotations

import pytest

from t4t_ar.model import weights
from t4t_ar.perception.backends import (
    MIN_AGREEMENT,
    Trial,
    choice_key,
    fastest,
    offered_variants,
    read_choice,
    write_choice,
)

# Measured on this project's machine (2 cores, AMX): the demo weights at 320x256 on held-out frames, and
# benchmarks/int8_quantisation.py's static int8 onnxruntime model, faster but below the bar.
TORCH = Trial("torch", 69.0, {"transparent": 1.0, "general": 1.0})
ONNXRUNTIME = Trial("onnxruntime", 75.0, {"transparent": 1.0, "general": 1.0})
BF16 = Trial("torch-bf16", 56.0, {"transparent": 0.99977, "general": 0.99949})
ONNXRUNTIME_512 = Trial("onnxruntime", 365.0, {"transparent": 1.0, "general": 1.0})
INT8 = Trial("onnxruntime-int8", 343.0, {"transparent": 0.977, "general": 0.975})


def test_the_fastest_variant_that_agrees_is_chosen():
    assert fastest([TORCH, ONNXRUNTIME, BF16]) is BF16
    assert fastest([TORCH, ONNXRUNTIME]) is TORCH


def test_a_faster_variant_below_99_percent_on_one_head_is_never_chosen():
    assert INT8.median_ms < ONNXRUNTIME_512.median_ms and not INT8.passes
    assert fastest([ONNXRUNTIME_512, INT8]) is ONNXRUNTIME_512
    just_below = Trial("torch-bf16", 10.0, {"transparent": 0.999, "general": MIN_AGREEMENT - 1e-4})
    assert fastest([TORCH, just_below]) is TORCH
    assert fastest([TORCH, Trial("torch-bf16", 10.0, {"transparent": 1.0, "general": MIN_AGREEMENT})]).variant == (
        "torch-bf16")
    with pytest.raises(ValueError, match="no variant agrees"):
        fastest([INT8])


def test_bf16_is_not_even_tried_without_fast_bf16():
    assert offered_variants(fast_bf16=False) == ("torch", "onnxruntime")
    assert offered_variants(fast_bf16=True) == ("torch", "onnxruntime", "torch-bf16")


def test_the_choice_is_kept_for_its_key_only(tmp_path):
    key = choice_key(weights.DEMO_WEIGHTS, (256, 320), 2)
    assert key["threads"] == 2 and key["size"] == [256, 320] and len(key["weights"]) == 64
    assert choice_key(weights.DEMO_WEIGHTS, (256, 320), 1) != key
    assert choice_key(weights.DEMO_WEIGHTS, (512, 512), 2) != key
    path = tmp_path / "demo.backend.json"
    assert read_choice(path, key) is None
    write_choice(path, key, [TORCH, ONNXRUNTIME], TORCH)
    assert read_choice(path, key) == "torch"
    assert read_choice(path, {**key, "weights": "0" * 64}) is None
    assert read_choice(path, {**key, "variants": ["onnxruntime"]}) is None
    path.write_text("{not json")
    assert read_choice(path, key) is None
