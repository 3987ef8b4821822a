"""`t4t-ar eval`: scores accumulated over a split, by head, as JSON; cache and on-the-fly rendering agree."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import torch

from cli_runner import assert_user_error, t4t_ar
from dataset_fixtures import solid_rgb, write_png, write_rgb, write_stanford, write_trans10k
from t4t_ar.model import build_model, save_checkpoint
from t4t_ar.model.weights import DEMO_LABEL, load_model
from t4t_ar.sources.synthetic import SCENES
from t4t_ar.train.config import load_config
from t4t_ar.train.datasets import RenderedSynthetic
from t4t_ar.train.engine import train
from t4t_ar.train.evaluate import evaluate, evaluate_by_group, summarise
from t4t_ar.train.metrics import ConfusionMatrix
from t4t_ar.train.synthetic_data import HELD_OUT_SEED, plan_views
from train_fixtures import CACHE_SPEC, write_config

GLASS_DOOR, WINDOW = 5, 4


@pytest.fixture(scope="module")
def trained(tmp_path_factory, synthetic_cache) -> Path:
    """A dual-head checkpoint after two iterations on the synthetic cache."""
    folder = tmp_path_factory.mktemp("eval-run")
    config = load_config(str(write_config(folder / "c.toml", synthetic_cache, iterations=2, val=[])))
    return train(config, folder / "run", progress=False).checkpoint


@pytest.fixture(scope="module")
def random_weights(tmp_path_factory) -> Path:
    """A random-weight dual-head checkpoint at 64x64."""
    torch.manual_seed(0)
    path = tmp_path_factory.mktemp("random-weights") / "random.pt"
    return save_checkpoint(build_model("tiny", "dual"), path, {"input_size": [64, 64]})


def _always(tmp_path: Path, head: str, klass: int, heads: str = "dual") -> Path:
    """A checkpoint whose `head` predicts class `klass` at every pixel."""
    model = build_model("tiny", heads)
    with torch.no_grad():
        model.heads[head].pred.weight.zero_()
        model.heads[head].pred.bias.fill_(-10.0)
        model.heads[head].pred.bias[klass] = 10.0
    return save_checkpoint(model, tmp_path / f"always-{klass}.pt", {"input_size": [64, 64]})


def test_scores_are_accumulated_over_the_split_by_hand(tmp_path):
    base = tmp_path / "Trans10K_cls12" / "test"
    door_left = np.zeros((24, 32), np.uint8)
    door_left[:, :16] = GLASS_DOOR
    window_with_door_top = np.full((24, 32), WINDOW, np.uint8)
    window_with_door_top[:8] = GLASS_DOOR
    for name, mask in (("a", door_left), ("b", window_with_door_top)):
        write_rgb(base / "images" / f"{name}.jpg", solid_rgb((90, 120, 150)))
        write_png(base / "masks_12" / f"{name}_mask.png", mask)
    result = t4t_ar("eval", "--weights", str(_always(tmp_path, "transparent", GLASS_DOOR)), "--dataset",
                    "trans10k", "--root", str(tmp_path), "--json")
    assert result.returncode == 0, result.stderr
    scores = json.loads(result.stdout)
    assert set(scores) == {"transparent"}  # Trans10K-v2 labels only the transparent head
    # 1536 labelled pixels; 384 + 256 are glass door, all predicted glass door
    assert scores["transparent"]["pixAcc"] == pytest.approx(640 / 1536)
    assert scores["transparent"]["per_class"] == pytest.approx(
        {"background": 0.0, "window": 0.0, "glass door": 640 / 1536})
    assert scores["transparent"]["mIoU"] == pytest.approx(640 / 1536 / 3)


def test_the_sheet_shows_truth_and_prediction(tmp_path):
    import cv2

    from t4t_ar.render.label_maps import class_colours
    from t4t_ar.train.prediction_sheet import TILE

    base = tmp_path / "Trans10K_cls12" / "test"
    door_left = np.zeros((24, 32), np.uint8)
    door_left[:, :16] = GLASS_DOOR
    write_rgb(base / "images" / "a.jpg", solid_rgb((90, 120, 150)))
    write_png(base / "masks_12" / "a_mask.png", door_left)
    sheet_path = tmp_path / "sheet.png"
    result = t4t_ar("eval", "--weights", str(_always(tmp_path, "transparent", GLASS_DOOR)), "--dataset",
                    "trans10k", "--root", str(tmp_path), "--sheet", str(sheet_path))
    assert result.returncode == 0, result.stderr
    sheet = cv2.imread(str(sheet_path))[:, :, ::-1]
    door = class_colours(12)[GLASS_DOOR]
    top = 28 + 26  # title banner and column titles
    truth = sheet[top : top + TILE[1], TILE[0] : 2 * TILE[0]]
    predicted = sheet[top : top + TILE[1], 2 * TILE[0] : 3 * TILE[0]]
    assert (truth[:, : TILE[0] // 2 - 2] == door).all() and (truth[:, TILE[0] // 2 + 2 :] == 0).all()
    assert (predicted == door).all()
    assert sheet.shape[1] == 3 * TILE[0]  # colour, truth, prediction: Trans10K labels one head


def test_stanford_scores_only_the_general_head_and_ignores_unknown(tmp_path):
    root = write_stanford(tmp_path / "stanford", {"5a": 1, "5b": 1})
    result = t4t_ar("eval", "--weights", str(_always(tmp_path, "general", 8)), "--dataset", "stanford2d3d",
                    "--root", str(root), "--json")
    assert result.returncode == 0, result.stderr
    scores = json.loads(result.stdout)
    assert set(scores) == {"general"}
    per_class = scores["general"]["per_class"]
    assert "floor" in per_class and scores["general"]["mIoU"] == pytest.approx(np.mean(list(per_class.values())))


def test_a_cache_and_the_same_views_rendered_now_score_alike(trained, synthetic_cache):
    result = t4t_ar("eval", "--weights", str(trained), "--dataset", "synthetic", "--root", str(synthetic_cache),
                    "--json")
    assert result.returncode == 0, result.stderr
    from_cache = json.loads(result.stdout)
    assert set(from_cache) == {"transparent", "general"}
    for head in from_cache.values():
        assert 0.0 <= head["pixAcc"] <= 1.0
        assert head["mIoU"] == pytest.approx(np.mean(list(head["per_class"].values())))
    views = plan_views(CACHE_SPEC["scenes"], CACHE_SPEC["walks"], CACHE_SPEC["frames_per_walk"],
                       CACHE_SPEC["first_seed"])
    model, _ = load_model(trained)
    rendered = summarise(evaluate(model, RenderedSynthetic(views, CACHE_SPEC["width"], CACHE_SPEC["height"]),
                                  model.head_names, (64, 64), progress=False))
    assert set(rendered) == set(from_cache)
    for head, scores in rendered.items():
        assert scores["per_class"] == pytest.approx(from_cache[head]["per_class"])
        assert (scores["pixAcc"], scores["mIoU"]) == pytest.approx((from_cache[head]["pixAcc"],
                                                                    from_cache[head]["mIoU"]))


def test_synthetic_walks_rendered_on_the_fly(trained):
    result = t4t_ar("eval", "--weights", str(trained), "--dataset", "synthetic", "--scene", "corridor-glass-door",
                    "--walks", "1", "--frames", "2")
    assert result.returncode == 0, result.stderr
    assert "transparent head: mIoU" in result.stdout and "glass door" in result.stdout
    assert "(2 images)" in result.stderr and "seeds 1000000-1000000" in result.stderr


@pytest.mark.parametrize(("arguments", "fragments"), [
    (["--dataset", "trans10k"], ["needs --root"]),
    (["--dataset", "trans10k", "--root", "{tmp}"], ["not a Trans10K-v2 root", "Trans10K_cls12/test/images"]),
    (["--dataset", "stanford2d3d", "--root", "{tmp}"], ["semantic_labels.json"]),
    (["--dataset", "synthetic", "--root", "{tmp}"], ["manifest.json"]),
    (["--dataset", "synthetic", "--scene", "moon"], ["--scene moon", "corridor-glass-door"]),
    (["--dataset", "synthetic", "--size", "100"], ["multiple of 32"]),
])
def test_mistakes_get_one_line(tmp_path, trained, arguments, fragments):
    arguments = [argument.replace("{tmp}", str(tmp_path)) for argument in arguments]
    assert_user_error(t4t_ar("eval", "--weights", str(trained), *arguments), *fragments)


def test_labels_outside_the_class_range_name_the_file(tmp_path, trained):
    base = write_trans10k(tmp_path, {"test": 1})
    bad = np.full((24, 32), 12, np.uint8)
    write_png(base / "test" / "masks_12" / "test_0_mask.png", bad)
    result = t4t_ar("eval", "--weights", str(trained), "--dataset", "trans10k", "--root", str(tmp_path))
    # found while scoring: the progress shown so far stays, the error is the last line
    assert result.returncode == 2 and "Traceback" not in result.stderr
    last = result.stderr.strip().splitlines()[-1]
    assert last.startswith("t4t-ar: error: ") and "test_0_mask.png" in last and "class 12" in last


def test_weights_without_the_datasets_head(tmp_path):
    write_trans10k(tmp_path, {"test": 1})
    general_only = _always(tmp_path, "general", 8, heads="general")
    assert_user_error(t4t_ar("eval", "--weights", str(general_only), "--dataset", "trans10k", "--root",
                             str(tmp_path)), "heads general", "transparent")


def test_without_weights_and_without_bundled_ones_both_ways_out_are_named(tmp_path, monkeypatch):
    import t4t_ar.model.weights as weights

    monkeypatch.setattr(weights, "DEMO_WEIGHTS", tmp_path / "none.pt")
    with pytest.raises(weights.NoWeightsError) as caught:
        weights.default_weights()
    assert "give a checkpoint" in str(caught.value) and "t4t-ar train synthetic-demo" in str(caught.value)


def test_a_missing_weights_file(tmp_path):
    assert_user_error(t4t_ar("eval", "--weights", str(tmp_path / "w.pt"), "--dataset", "synthetic"), "w.pt")



def test_matrices_by_group_add_up_to_the_whole(random_weights):
    model, _ = load_model(random_weights)
    views = plan_views({"corridor-glass-door": 1.0, "kitchen-glassware": 1.0}, 2, 2, HELD_OUT_SEED)
    dataset = RenderedSynthetic(views, 64, 48)
    overall, by_scene = evaluate_by_group(model, dataset, model.head_names, (64, 64), [v.scene for v in views],
                                          batch_size=3, progress=False)
    assert list(by_scene) == ["corridor-glass-door", "kitchen-glassware"]
    for head, matrix in overall.items():
        assert matrix.counts.sum() == 4 * 64 * 48
        assert (by_scene["corridor-glass-door"][head].counts + by_scene["kitchen-glassware"][head].counts
                == matrix.counts).all()
        assert by_scene["corridor-glass-door"][head].counts.sum() == 2 * 64 * 48
    alone, one_group = evaluate_by_group(model, dataset, model.head_names, (64, 64), ["x"] * 4, progress=False)
    assert list(one_group) == ["x"]
    assert all((one_group["x"][head].counts == alone[head].counts).all() for head in alone)
    assert all((alone[head].counts == overall[head].counts).all() for head in alone)
    with pytest.raises(ValueError, match="3 groups for 4 images"):
        evaluate_by_group(model, dataset, model.head_names, (64, 64), ["x"] * 3)


def test_all_scenes_are_also_scored_scene_by_scene(random_weights):
    result = t4t_ar("eval", "--weights", str(random_weights), "--dataset", "synthetic", "--scene", "all",
                    "--walks", "5", "--frames", "1", "--batch-size", "1", "--json")
    assert result.returncode == 0, result.stderr
    scores = json.loads(result.stdout)
    per_scene = scores.pop("per_scene")
    assert set(scores) == {"transparent", "general"} and set(per_scene) == set(SCENES)
    for head, overall in scores.items():  # one fully labelled 320x240 frame a scene: the scenes weigh alike
        assert overall["pixAcc"] == pytest.approx(np.mean([per_scene[scene][head]["pixAcc"] for scene in SCENES]))
    model, _ = load_model(random_weights)
    views = plan_views({name: 1.0 for name in SCENES}, 5, 1, HELD_OUT_SEED)
    totals = {}
    for scene in SCENES:  # each scene on its own, then their matrices summed: the CLI's per-scene and overall
        alone = evaluate(model, RenderedSynthetic([view for view in views if view.scene == scene]),
                         model.head_names, (64, 64), batch_size=1, progress=False)
        for head, matrix in alone.items():
            _assert_scores(per_scene[scene][head], matrix.summary())
            totals.setdefault(head, ConfusionMatrix(matrix.classes)).merge(matrix)
    for head, matrix in totals.items():
        _assert_scores(scores[head], matrix.summary())


def _assert_scores(got: dict, expected: dict) -> None:
    """Equal but for a few pixels (a random model's near ties may fall either way in another process)."""
    assert got["per_class"] == pytest.approx(expected["per_class"], abs=2e-3)
    assert (got["pixAcc"], got["mIoU"]) == pytest.approx((expected["pixAcc"], expected["mIoU"]), abs=2e-3)


def test_the_text_names_the_parent_weights_and_tabulates_the_scenes(tmp_path):
    parent = {"sha256": "0123456789abcdef" * 4, "description": DEMO_LABEL, "iterations": 3400,
              "held_out": {"mix": {"transparent": 0.652, "general": 0.818}}}
    weights = save_checkpoint(build_model("tiny", "dual"), tmp_path / "child.pt",
                              {"input_size": [64, 64], "lineage": [parent]})
    result = t4t_ar("eval", "--weights", str(weights), "--dataset", "synthetic", "--walks", "5", "--frames", "1")
    assert result.returncode == 0, result.stderr
    lines = result.stdout.splitlines()
    assert lines[0] == (f"fine-tuned from 0123456789ab ({DEMO_LABEL}, 3400 iterations, "
                        "held-out mIoU mix transparent 65.2%, general 81.8%)")
    table = lines.index(next(line for line in lines if line.startswith("mIoU by scene")))
    assert lines[table].split()[-2:] == ["transparent", "general"]
    rows = [line.split() for line in lines[table + 1:]]
    assert sorted(row[0] for row in rows) == sorted(SCENES)
    assert all(0 <= float(value) <= 100 for row in rows for value in row[1:])


def test_one_scene_is_scored_as_one(random_weights):
    result = t4t_ar("eval", "--weights", str(random_weights), "--dataset", "synthetic", "--scene", "random",
                    "--walks", "1", "--frames", "1", "--json")
    assert result.returncode == 0, result.stderr
    assert set(json.loads(result.stdout)) == {"transparent", "general"}


def test_seeds_below_the_held_out_ones_are_refused(random_weights):
    assert_user_error(t4t_ar("eval", "--weights", str(random_weights), "--dataset", "synthetic", "--seed", "999999"),
                      "--seed 999999", str(HELD_OUT_SEED))
