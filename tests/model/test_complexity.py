"""Parameters and GFLOPs against the paper's Table 1 (docs/model.md), and the full count."""

from __future__ import annotations

import pytest

from t4t_ar.model import build_model
from t4t_ar.model.complexity import measure_complexity

PAPER_TABLE = [  # variant, heads, GFLOPs, MParams at 512x512
    ("tiny", "single", 10.45, 12.71),
    ("small", "single", 19.92, 23.95),
    ("medium", "single", 34.38, 43.65),
    ("tiny", "dual", 11.22, 13.10),
    ("small", "dual", 20.69, 24.34),
    ("medium", "dual", 35.17, 44.04),
]


@pytest.mark.parametrize("variant, heads, gflops, mparams", PAPER_TABLE)
def test_paper_accounting_matches_table_within_half_a_percent(variant, heads, gflops, mparams):
    figures = measure_complexity(build_model(variant, heads), size=512)
    assert figures.gflops == pytest.approx(gflops, rel=0.005)
    assert figures.params_m == pytest.approx(mparams, rel=0.005)


def _attention_flops(size: int, tpm_heads: int) -> float:
    """Two products (QK^T and AV) of 2*N*L*D flops per attention layer, from the architecture's shapes."""
    total = 0
    stages = [(4, 64, 8, 2), (8, 128, 4, 2), (16, 320, 2, 2), (32, 512, 1, 2)]  # stride, dim, sr, tiny depth
    tpm_sr = (4, 4, 4, 1)
    for (stride, dim, sr, depth), decoder_sr in zip(stages, tpm_sr):
        side = size // stride
        total += depth * 4 * side**2 * (side // sr) ** 2 * dim
        total += tpm_heads * 4 * side**2 * (side // decoder_sr) ** 2 * 64
    return total / 1e9


def test_full_count_adds_attention_products_to_twice_the_multiply_accumulates():
    figures = measure_complexity(build_model("tiny", "dual"), size=512)
    assert figures.gflops_full == pytest.approx(2 * figures.gflops + _attention_flops(512, 2), rel=1e-6)
    positional = (3136 * 64 + 784 * 128 + 196 * 320 + 50 * 512) / 1e6
    assert figures.params_m_full == pytest.approx(figures.params_m + positional, rel=1e-9)


def test_counts_scale_with_input_size():
    small, large = (measure_complexity(build_model("tiny", "single"), size) for size in (256, 512))
    assert small.params_m == large.params_m
    assert large.gflops / small.gflops == pytest.approx(4, rel=0.02)  # linear layers: 4x the tokens
