"""A training config's name and paths cannot put the run (or its cache) outside its folder; hostile TOML gets
one line."""

from __future__ import annotations

import dataclasses
import subprocess
from pathlib import Path

import pytest

from cli_runner import SCRIPT, assert_user_error
from t4t_ar.train.config import (
    MAX_CONFIG_BYTES,
    MAX_NAME_CHARS,
    RUNS_DIR,
    ConfigError,
    config_from_dict,
    load_config,
    run_folder,
)
from train_fixtures import CACHE_SPEC, write_config


def _train(config: Path, cwd: Path, *args: str) -> subprocess.CompletedProcess:
    """`t4t-ar train CONFIG --iterations 1` run from `cwd`, without -o."""
    return subprocess.run([str(SCRIPT), "train", str(config), "--iterations", "1", *args], capture_output=True,
                          text=True, timeout=300, cwd=cwd)


def _everything_under(folder: Path) -> set[str]:
    return {str(path.relative_to(folder)) for path in folder.rglob("*")}


@pytest.fixture
def work(tmp_path: Path) -> Path:
    """The working folder, two levels down, so that '../../x' would still land inside tmp_path."""
    folder = tmp_path / "home" / "work"
    folder.mkdir(parents=True)
    return folder


@pytest.mark.parametrize("name", ["../../x", "ABSOLUTE"])
def test_a_name_that_leaves_runs_is_refused_and_nothing_is_written(tmp_path, work, synthetic_cache, name):
    name = str(tmp_path / "elsewhere") if name == "ABSOLUTE" else name
    config = write_config(work / "evil.toml", synthetic_cache, name=name, val=[])
    before = _everything_under(tmp_path)
    result = _train(config, work)
    shown = f"name {name!r}" if len(name) < 20 else "name '/"  # a long name is shown shortened
    assert_user_error(result, str(config), shown, "not one folder name", "inside runs/")
    assert _everything_under(tmp_path) == before
    assert not (tmp_path / "elsewhere").exists() and not (tmp_path / "x").exists()


@pytest.mark.parametrize("name", ["..", ".", "a/b", "a\\b", "/etc", ".hidden", "", "x" * (MAX_NAME_CHARS + 1),
                                  "line\nbreak", 7])
def test_names_that_are_not_one_folder_are_refused(tmp_path, synthetic_cache, name):
    config = write_config(tmp_path / "bad.toml", synthetic_cache, name=name)
    with pytest.raises(ConfigError, match="not one folder name") as caught:
        load_config(str(config))
    assert str(caught.value).startswith(f"{config}: name ")
    assert len(str(caught.value)) < 400


def test_a_plain_name_trains_into_runs_without_o(work, synthetic_cache):
    config = write_config(work / "mine.toml", synthetic_cache, name="tiny test v1.2", val=[])
    result = _train(config, work)
    assert result.returncode == 0, result.stderr[-2000:]
    assert (work / RUNS_DIR / "tiny test v1.2" / "model.pt").is_file()
    assert sorted(path.name for path in work.iterdir()) == ["mine.toml", "runs"]


def test_run_folder_is_o_when_given_else_inside_runs(synthetic_cache, tmp_path):
    config = load_config(str(write_config(tmp_path / "c.toml", synthetic_cache)))
    assert run_folder(config) == RUNS_DIR / "tiny-test"
    assert run_folder(config, "/somewhere/run") == Path("/somewhere/run")
    with pytest.raises(ConfigError, match="'../x' is not one folder name"):
        run_folder(dataclasses.replace(config, name="../x"))  # made without load_config's checks


def test_a_synthetic_cache_is_rendered_only_inside_the_working_folder(tmp_path, synthetic_cache):
    fresh = {**CACHE_SPEC, "root": str(tmp_path / "outside" / "cache")}
    config = write_config(tmp_path / "c.toml", synthetic_cache, train=[fresh], val=[])
    with pytest.raises(ConfigError, match=r"synthetic root .* holds no cache, and a new one is rendered only inside"):
        load_config(str(config))
    climbing = {**CACHE_SPEC, "root": "../cache"}
    with pytest.raises(ConfigError, match="holds no cache"):
        load_config(str(write_config(tmp_path / "c.toml", synthetic_cache, train=[climbing], val=[])))
    assert not (tmp_path / "outside").exists()
    existing = load_config(str(write_config(tmp_path / "c.toml", synthetic_cache)))  # an absolute, existing cache
    inside = load_config(str(write_config(tmp_path / "c.toml", synthetic_cache, train=[{**CACHE_SPEC, "root": "c"}])))
    assert existing.train[0].root == str(synthetic_cache) and inside.train[0].root == "c"


@pytest.mark.parametrize("value", ["[" * 5000 + "]" * 5000, "{a = " * 5000 + "1" + "}" * 5000])
def test_toml_nested_5000_deep_is_one_line(tmp_path, value):
    path = tmp_path / "deep.toml"
    path.write_text(f"description = {value}\n")
    result = subprocess.run([str(SCRIPT), "train", str(path)], capture_output=True, text=True, timeout=120,
                            cwd=tmp_path)
    assert_user_error(result, str(path), "not valid TOML", "nested too deeply")
    assert not (tmp_path / "runs").exists()


def test_an_oversized_config_is_refused_before_it_is_parsed(tmp_path):
    path = tmp_path / "big.toml"
    path.write_text('description = "' + "d" * MAX_CONFIG_BYTES + '"\n')
    with pytest.raises(ConfigError, match=f"{path}: larger than the 256 KiB"):
        load_config(str(path))


@pytest.mark.parametrize(("fields", "fragment"), [
    ({"size": "abc"}, "size must be one side or [height, width]"),
    ({"size": [64, 64, 64]}, "size must be one side or [height, width]"),
    ({"size": [8192, 8192]}, "from 64 to 4096"),
    ({"embed_dim": 4000}, "embed_dim must be an even number from 2 to 256"),
    ({"heads": 5}, "wrong kind"),
    ({"train": 5}, "wrong kind"),
])
def test_values_of_the_wrong_kind_or_size_are_one_error(fields, fragment):
    raw = {"name": "n", "iterations": 1, "train": [{"kind": "trans10k", "root": "x"}], **fields}
    with pytest.raises(ConfigError) as caught:
        config_from_dict(raw, "c.toml")
    assert str(caught.value).startswith("c.toml: ") and fragment in str(caught.value)
