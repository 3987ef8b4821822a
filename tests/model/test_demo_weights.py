"""The bundled demo weights: small, labelled as demo weights, honest about their held-out score, and good."""

from __future__ import annotations

import json

import pytest

from cli_runner import t4t_ar
from t4t_ar.model.weights import DEMO_LABEL, DEMO_WEIGHTS, default_weights, input_size, load_model
from t4t_ar.train.config import config_from_dict
from t4t_ar.train.datasets import RenderedSynthetic
from t4t_ar.train.evaluate import evaluate
from t4t_ar.train.held_out import stored_held_out
from t4t_ar.train.synthetic_data import HELD_OUT_SEED, plan_views


@pytest.fixture(scope="module")
def demo():
    return load_model()


def test_the_demo_weights_are_bundled_small_and_say_what_they_are(demo):
    assert default_weights() == DEMO_WEIGHTS
    assert DEMO_WEIGHTS.stat().st_size <= 30 * 2**20
    model, meta = demo
    assert (model.variant, model.head_names) == ("tiny", ("transparent", "general"))
    training = meta["training"]
    assert training["demo"] is True and training["description"] == DEMO_LABEL
    assert input_size(meta) == (256, 320)  # fine-tuned at 320x256, so that glassware has pixels
    config = config_from_dict(training["config"])
    assert all(entry.kind == "synthetic" and entry.first_seed + entry.walks <= HELD_OUT_SEED
               for entry in config.train)
    held_out = stored_held_out(training)  # {"random", "mix"}, or the older single score of the mix
    assert "mix" in held_out and set(held_out) <= {"random", "mix"}
    for entry in held_out.values():
        assert set(entry["results"]) == {"transparent", "general"} and str(HELD_OUT_SEED) in entry["what"]
    lineage = training["lineage"]
    assert len(lineage) >= 1 and all(len(parent["sha256"]) == 64 for parent in lineage)
    assert training["init"]["sha256"] == lineage[-1]["sha256"], "fine-tuned from the weights bundled before them"
    assert set(held_out) == {"random", "mix"}
    for name, scores in lineage[-1]["held_out"].items():  # better than their parent on the same walks
        mine = {head: result["mIoU"] for head, result in held_out[name]["results"].items()}
        assert sum(mine.values()) > sum(scores.values())


def test_the_demo_weights_find_the_glass_door_of_an_unseen_corridor(demo):
    model, meta = demo
    views = plan_views({"corridor-glass-door": 1.0}, walks=1, frames_per_walk=3, first_seed=HELD_OUT_SEED + 777)
    matrices = evaluate(model, RenderedSynthetic(views), model.head_names, input_size(meta), progress=False)
    assert matrices["transparent"].iou()["glass door"] >= 0.8
    assert matrices["general"].iou()["floor"] >= 0.8


def test_eval_without_weights_scores_the_demo_weights_and_says_so():
    result = t4t_ar("eval", "--dataset", "synthetic", "--scene", "glass-wall-lobby", "--walks", "1", "--frames", "2",
                    "--json")
    assert result.returncode == 0, result.stderr
    assert DEMO_LABEL in result.stderr
    scores = json.loads(result.stdout)
    assert scores["transparent"]["pixAcc"] > 0.8
