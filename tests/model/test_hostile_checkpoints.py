"""Hostile checkpoints: refused in one line, exit 2, before they cost memory (metadata, zip bombs, odd formats)."""

from __future__ import annotations

import io
import re
import shutil
import zipfile
from pathlib import Path

import pytest
import tomli_w
import torch

from cli_runner import assert_user_error, t4t_ar_peak
from t4t_ar.model import CheckpointError, build_model, load_checkpoint, save_checkpoint
from t4t_ar.model.checkpoint import (
    MAX_CHECKPOINT_BYTES,
    MAX_COMPRESSION_RATIO,
    MAX_ENTRIES,
    MAX_PICKLE_BYTES,
    read_checkpoint,
)
from t4t_ar.model.trans4trans import MAX_EMBED_DIM
from t4t_ar.model.weights import load_model

PEAK_MB = 1500
EVAL = ("--dataset", "synthetic", "--walks", "1", "--frames", "1")
ZEROS = bytes(2**24)


@pytest.fixture(scope="module")
def saved(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A real Trans4Trans-T single-head checkpoint in the project's format, trained at 64x96."""
    path = tmp_path_factory.mktemp("saved") / "tiny.pt"
    return save_checkpoint(build_model("tiny", "single"), path, training={"input_size": [64, 96]})


def _edited(saved: Path, target: Path, **meta: object) -> Path:
    """A copy of `saved` with metadata fields (or `training` fields, as training_NAME) replaced."""
    raw = torch.load(saved, weights_only=True)
    for field, value in meta.items():
        if field.startswith("training_"):
            raw["meta"]["training"][field[len("training_"):]] = value
        else:
            raw["meta"][field] = value
    torch.save(raw, target)
    return target


def _small_project_file(path: Path, **meta: object) -> Path:
    """A t4t-ar checkpoint of about 1.4 kB: metadata only, an empty state dict."""
    meta = {"variant": "tiny", "heads": ["transparent", "general"], "embed_dim": 64,
            "training": {"input_size": [256, 320]}, **meta}
    torch.save({"format": "t4t-ar", "version": 1, "meta": meta, "state_dict": {}}, path)
    return path


def _rezipped(path: Path, member: str, size: int, compressed: bool = True) -> Path:
    """`path` rewritten with the entry ending in `member` replaced by `size` zero bytes, written chunk by chunk
    (deflated about 1000:1 unless `compressed` is false)."""
    source = zipfile.ZipFile(io.BytesIO(path.read_bytes()))
    kind = zipfile.ZIP_DEFLATED if compressed else zipfile.ZIP_STORED
    with zipfile.ZipFile(path, "w") as archive:
        for info in source.infolist():
            if not info.filename.endswith(member):
                archive.writestr(info.filename, source.read(info))
                continue
            entry = zipfile.ZipInfo(info.filename)
            entry.compress_type = kind
            with archive.open(entry, "w", force_zip64=True) as out:
                for start in range(0, size, len(ZEROS)):
                    out.write(ZEROS[:min(len(ZEROS), size - start)])
    return path


def _bomb(path: Path, size: int) -> Path:
    """A checkpoint whose one tensor's storage entry inflates to `size` bytes."""
    torch.save({"state_dict": {"x": torch.zeros(4)}}, path)
    return _rezipped(path, "/data/0", size)


@pytest.fixture(scope="module")
def bomb(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A file of about 2 MB holding a 2 GiB deflated tensor (made once: deflating it takes about 5 s)."""
    return _bomb(tmp_path_factory.mktemp("bomb") / "bomb.pt", 2**31)


@pytest.mark.parametrize("embed_dim", [4000, 12000])
def test_a_huge_embed_dim_is_refused_before_any_model_is_built(tmp_path, embed_dim):
    path = _small_project_file(tmp_path / "wide.pt", embed_dim=embed_dim)
    assert path.stat().st_size < 2000
    result, peak_mb = t4t_ar_peak("eval", "--weights", str(path), *EVAL)
    assert_user_error(result, str(path), "embed_dim", f"from 2 to {MAX_EMBED_DIM}", str(embed_dim))
    assert peak_mb < PEAK_MB


def test_metadata_that_disagrees_with_the_tensors_is_refused_before_the_model_is_built(tmp_path, saved):
    path = _edited(saved, tmp_path / "wider.pt", embed_dim=MAX_EMBED_DIM)  # allowed, but not these tensors' width
    result, peak_mb = t4t_ar_peak("eval", "--weights", str(path), *EVAL)
    assert_user_error(result, str(path), "does not fit the tiny model", "wrongly shaped keys: heads.transparent.",
                      f"model ({MAX_EMBED_DIM},")
    assert peak_mb < PEAK_MB


@pytest.mark.parametrize(("size", "fragment"), [
    ([100000, 100000], "100000x100000"),
    (["a", 3], "not two whole numbers"),
    ([100, 96], "100x96"),
])
def test_an_unusable_training_input_size_is_refused(tmp_path, saved, size, fragment):
    path = _edited(saved, tmp_path / "sized.pt", training_input_size=size)
    result, peak_mb = t4t_ar_peak("eval", "--weights", str(path), *EVAL)
    assert_user_error(result, str(path), "training.input_size", fragment)
    assert peak_mb < PEAK_MB


@pytest.mark.parametrize(("meta", "fragment"), [
    ({"variant": "huge"}, "names variant 'huge'"),
    ({"variant": ["tiny"]}, "names variant ['tiny']"),
    ({"heads": "single"}, "not a list of head names"),
    ({"heads": ["transparent", "transparent"]}, "unknown heads"),
    ({"embed_dim": 63}, "even number"),
    ({"embed_dim": True}, "even number"),
    ({"classes": {"transparent": ["background"]}}, "classes that are not those of its heads"),
    ({"training_class_weights": {"transparent": [1.0] * 3}}, "class_weights"),
    ({"training_lineage": ["parent"]}, "lineage"),
    ({"training_lineage": [{"held_out": {"random": {"transparent": "high"}}}]}, "lineage"),
    ({"training": "fast"}, "not a table"),
])
def test_other_metadata_outside_what_the_project_builds_is_refused(tmp_path, saved, meta, fragment):
    path = _edited(saved, tmp_path / "odd.pt", **meta)
    with pytest.raises(CheckpointError, match=re.escape(fragment)) as caught:
        load_model(path)
    assert str(path) in str(caught.value)
    with pytest.raises(CheckpointError, match=re.escape(fragment)):
        load_checkpoint(build_model("tiny", "single"), path)


def test_the_project_s_own_checkpoint_still_loads_with_its_input_size(saved):
    model, meta = load_model(saved)
    assert (model.variant, model.head_names, model.embed_dim) == ("tiny", ("transparent",), 64)
    assert meta["training"]["input_size"] == [64, 96]


def test_model_export_checks_the_metadata_too(tmp_path):
    path = _small_project_file(tmp_path / "wide.pt", embed_dim=4000)
    result, peak_mb = t4t_ar_peak("model", "export", "--weights", str(path), "-o", str(tmp_path / "m.onnx"))
    assert_user_error(result, str(path), "embed_dim")
    assert peak_mb < PEAK_MB
    assert not (tmp_path / "m.onnx").exists()


def test_a_small_file_holding_a_2_gb_deflated_tensor_is_refused_from_its_directory(bomb):
    path = bomb
    assert path.stat().st_size < 4 * 2**20
    assert sum(info.file_size for info in zipfile.ZipFile(path).infolist()) > MAX_CHECKPOINT_BYTES
    result, peak_mb = t4t_ar_peak("eval", "--weights", str(path), *EVAL)
    assert_user_error(result, str(path), "inflate to 2.0 GiB", "more than the 1 GiB")
    assert peak_mb < PEAK_MB


def test_an_entry_inflating_a_hundred_times_is_refused_under_the_total_cap(tmp_path):
    path = _bomb(tmp_path / "dense.pt", 2**27)  # 128 MiB of zeros in about 130 kB
    with pytest.raises(CheckpointError, match=r"would inflate \d+ times \(a zip bomb\)"):
        read_checkpoint(path)
    info = next(info for info in zipfile.ZipFile(path).infolist() if info.filename.endswith("/data/0"))
    assert info.file_size > MAX_COMPRESSION_RATIO * info.compress_size


def test_an_oversized_pickle_is_refused(tmp_path):
    path = tmp_path / "pickle.pt"
    torch.save({"state_dict": {}}, path)
    _rezipped(path, "data.pkl", MAX_PICKLE_BYTES + 2**20, compressed=False)
    with pytest.raises(CheckpointError, match=f"{path}: refused, its pickle .* is 17.0 MiB, more than 16 MiB"):
        read_checkpoint(path)


def test_a_zip_of_too_many_entries_is_refused_before_any_is_read(tmp_path):
    path = tmp_path / "listing.pt"
    with zipfile.ZipFile(path, "w") as archive:
        for number in range(MAX_ENTRIES + 1):
            archive.writestr(f"e{number}", b"")
    with pytest.raises(CheckpointError, match=f"holds {MAX_ENTRIES + 1} entries, more than the {MAX_ENTRIES}"):
        read_checkpoint(path)


def test_a_legacy_or_foreign_file_gets_one_line(tmp_path):
    legacy = tmp_path / "legacy.pt"
    torch.save({"state_dict": {"x": torch.zeros(1)}}, legacy, _use_new_zipfile_serialization=False)
    result, _ = t4t_ar_peak("eval", "--weights", str(legacy), *EVAL)
    assert_user_error(result, str(legacy), "refused: not the zip archive", "saved again with torch.save")
    text = tmp_path / "notes.pt"
    text.write_text("not a checkpoint")
    with pytest.raises(CheckpointError, match="not a readable PyTorch checkpoint"):
        read_checkpoint(text)


def _training_config(folder: Path) -> Path:
    """A tiny config on two synthetic frames rendered as they are asked for (nothing cached)."""
    config = {"name": "hostile", "size": [64, 64], "batch_size": 2, "iterations": 1, "workers": 0,
              "train": [{"kind": "synthetic", "scenes": {"corridor-glass-door": 1.0}, "walks": 1,
                         "frames_per_walk": 2, "width": 64, "height": 48, "cache": False}]}
    path = folder / "hostile.toml"
    path.write_text(tomli_w.dumps(config))
    return path


@pytest.mark.parametrize("how", ["--init", "--resume"])
def test_training_reads_init_weights_and_its_state_through_the_same_checks(tmp_path, bomb, how):
    run = tmp_path / "run"
    run.mkdir()
    weights = Path(shutil.copy(bomb, run / "last.pt" if how == "--resume" else tmp_path / "init.pt"))
    extra = ["--init", str(weights)] if how == "--init" else ["--resume"]
    result, peak_mb = t4t_ar_peak("train", str(_training_config(tmp_path)), "-o", str(run), *extra)
    assert_user_error(result, str(weights), "inflate to 2.0 GiB")
    assert peak_mb < PEAK_MB
    assert not (run / "model.pt").exists()
