"""The model's structure, shapes and parameter names against the official layout."""

from __future__ import annotations

import pytest
import torch

from official_reference import official_layout
from t4t_ar.model import build_model
from t4t_ar.model.checkpoint import _official_to_project


def test_dual_head_returns_logits_per_head_at_input_size(image):
    model = build_model("tiny").eval()
    with torch.no_grad():
        logits = model(image)
    assert list(logits) == ["transparent", "general"]
    assert logits["transparent"].shape == (1, 12, 96, 128)
    assert logits["general"].shape == (1, 13, 96, 128)
    assert torch.isfinite(logits["general"]).all()


def test_single_general_head():
    model = build_model("tiny", heads=("general",)).eval()
    with torch.no_grad():
        logits = model(torch.zeros(2, 3, 64, 64))
    assert list(logits) == ["general"] and logits["general"].shape == (2, 13, 64, 64)


@pytest.mark.parametrize("size", [(100, 128), (96, 90), (32, 64)])
def test_input_not_a_multiple_of_32_is_refused(size):
    model = build_model("tiny", heads="single")
    with pytest.raises(ValueError, match="multiple of 32"):
        model(torch.zeros(1, 3, *size))


def test_unknown_variant_and_heads_list_the_valid_ones():
    with pytest.raises(ValueError, match="valid: tiny, small, medium"):
        build_model("large")
    with pytest.raises(ValueError, match="dual, single, transparent, general"):
        build_model("tiny", heads="glass")



@pytest.mark.parametrize(
    "layout_name, variant, heads",
    [("tiny_single", "tiny", "single"), ("small_single", "small", "single"), ("tiny_dual", "tiny", "dual")],
)
def test_parameters_match_the_official_layout(layout_name, variant, heads):
    layout = official_layout(layout_name)
    model = build_model(variant, heads)
    state = model.state_dict()
    renamed = _official_to_project(dict.fromkeys(layout), model, "layout")
    assert set(renamed) == set(state)
    for official_key, our_key in zip(layout, renamed):
        assert list(state[our_key].shape) == layout[official_key], official_key


def test_medium_differs_from_small_only_in_stage_three_depth():
    small = build_model("small", "single").state_dict()
    medium = build_model("medium", "single").state_dict()
    only_medium = {key.split(".")[2] for key in set(medium) - set(small)}
    assert {key for key in set(medium) - set(small) if not key.startswith("encoder.block3.")} == set()
    assert only_medium == {str(j) for j in range(6, 18)}
    assert set(small) <= set(medium)


def test_drop_path_is_active_only_while_training():
    torch.manual_seed(0)
    batch = torch.randn(8, 3, 64, 64)
    model = build_model("tiny", "single")
    model.train()
    with torch.no_grad():
        first, second = model(batch)["transparent"], model(batch)["transparent"]
    differs = (first - second).abs().flatten(1).amax(1) > 1e-6
    assert differs.any()  # 8 samples x 16 residual branches: some are dropped in one pass only
    model.eval()
    with torch.no_grad():
        assert torch.equal(model(batch)["transparent"], model(batch)["transparent"])
