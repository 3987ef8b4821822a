"""Loading and saving Trans4Trans weights: official layouts, ImageNet PVT and this project's format."""

from __future__ import annotations

import pickle
import re
import warnings
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import torch

from t4t_ar.classes import HEAD_CLASSES
from t4t_ar.model.trans4trans import Trans4Trans

PROJECT_FORMAT = "t4t-ar"
PROJECT_FORMAT_VERSION = 1
OFFICIAL_DUAL_PREFIXES = {"fpt_head_1.": "transparent", "fpt_head_2.": "general"}
IMAGENET_CLASSIFIER_KEYS = ("head.", "norm.", "cls_token")
SHOWN_KEYS = 5
CODE_OPCODES = {op[0] for op in (pickle.GLOBAL, pickle.STACK_GLOBAL, pickle.REDUCE, pickle.INST, pickle.OBJ,
                                 pickle.NEWOBJ, pickle.NEWOBJ_EX, pickle.BUILD)}
"""Pickle opcodes that import or call: a file stopped at one of them carries code."""


class CheckpointError(ValueError):
    """A checkpoint that cannot be loaded into the model; the message names the file and why."""


def read_checkpoint(path: str | Path) -> Any:
    """Unpickle a checkpoint with `weights_only=True`, refusing anything that would run code."""
    path = Path(path)
    if path.is_dir():
        raise CheckpointError(f"{path}: is a folder, not a checkpoint file")
    if not path.is_file():
        raise CheckpointError(f"{path}: no such checkpoint file")
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # torch warns about old pickle protocols before refusing them
            return torch.load(path, map_location="cpu", weights_only=True)
    except pickle.UnpicklingError as error:
        message = str(error)
        operand = re.search(r"Unsupported operand (\d+)", message)
        if "GLOBAL" not in message and (operand is None or int(operand.group(1)) not in CODE_OPCODES):
            reason = operand.group(0) if operand else _first_line(error)
            raise CheckpointError(f"{path}: not a readable PyTorch checkpoint ({reason})") from None
        found = re.search(r"GLOBAL ([\w.]+)", message)
        culprit = f" ({found.group(1)})" if found else ""
        raise CheckpointError(
            f"{path}: refused, it holds code{culprit} or objects that would run when unpickled; "
            f"only tensors and plain containers are loaded"
        ) from None
    except (RuntimeError, EOFError, OSError) as error:
        raise CheckpointError(f"{path}: not a readable PyTorch checkpoint ({_first_line(error)})") from None


def _first_line(error: Exception) -> str:
    return (str(error).strip().splitlines() or [type(error).__name__])[0]


def _strip_module_prefix(state: Mapping[str, Any]) -> dict[str, Any]:
    if state and all(key.startswith("module.") for key in state):
        return {key[len("module."):]: value for key, value in state.items()}
    return dict(state)


def _official_to_project(state: dict[str, Any], model: Trans4Trans, path: Path) -> dict[str, Any]:
    """Rename official keys (`encoder.`, `fpt_head.`, `fpt_head_1/2.`) to this model's names."""
    renamed = {}
    for key, value in state.items():
        new_key = key
        for prefix, head in OFFICIAL_DUAL_PREFIXES.items():
            if key.startswith(prefix):
                new_key = f"heads.{head}.{key[len(prefix):]}"
        if key.startswith("fpt_head."):
            if len(model.head_names) != 1:
                raise CheckpointError(
                    f"{path}: a single-head checkpoint, but the model has heads "
                    f"{', '.join(model.head_names)}; build it with one head"
                )
            new_key = f"heads.{model.head_names[0]}.{key[len('fpt_head.'):]}"
        renamed[new_key] = value
    return renamed


def _check_and_load(model: torch.nn.Module, state: Mapping[str, Any], path: Path, what: str) -> None:
    """Load `state` into `model` strictly, naming the first mismatching keys."""
    expected = model.state_dict()
    missing = [key for key in expected if key not in state]
    unexpected = [key for key in state if key not in expected]
    wrong = [
        f"{key} (checkpoint {_shape_of(state[key])}, model {tuple(expected[key].shape)})"
        for key in expected
        if key in state and (not isinstance(state[key], torch.Tensor) or state[key].shape != expected[key].shape)
    ]
    problems = []
    for label, keys in (("missing", missing), ("unexpected", unexpected), ("wrongly shaped", wrong)):
        if keys:
            more = f" and {len(keys) - SHOWN_KEYS} more" if len(keys) > SHOWN_KEYS else ""
            problems.append(f"{len(keys)} {label} keys: {', '.join(keys[:SHOWN_KEYS])}{more}")
    if problems:
        raise CheckpointError(f"{path}: does not fit the {what} ({'; '.join(problems)})")
    model.load_state_dict(state, strict=True)


def _shape_of(value: Any) -> str:
    return str(tuple(value.shape)) if isinstance(value, torch.Tensor) else f"a {type(value).__name__}"


def _describe(model: Trans4Trans) -> str:
    return f"{model.variant} model with heads {', '.join(model.head_names)}"


def load_checkpoint(model: Trans4Trans, path: str | Path) -> dict[str, Any]:
    """Load weights strictly into `model`; returns the checkpoint's metadata (empty if it has none).

    Accepts official single-head and dual-head Segmentron checkpoints (bare or under `state_dict`,
    with or without a `module.` prefix), ImageNet PVT weights (encoder only, classifier ignored)
    and this project's own format.
    """
    path = Path(path)
    return load_contents(model, read_checkpoint(path), path)


def load_contents(model: Trans4Trans, raw: Any, path: str | Path) -> dict[str, Any]:
    """`load_checkpoint` on what `read_checkpoint(path)` returned (for callers that looked at it first)."""
    path = Path(path)
    if not isinstance(raw, Mapping):
        raise CheckpointError(f"{path}: holds a {type(raw).__name__}, not a state dict")
    if raw.get("format") == PROJECT_FORMAT:
        return _load_project(model, raw, path)
    state = raw["state_dict"] if isinstance(raw.get("state_dict"), Mapping) else raw
    state = _strip_module_prefix(state)
    if any(key.startswith("encoder.") for key in state):
        _check_and_load(model, _official_to_project(state, model, path), path, _describe(model))
        return {}
    if any(key.startswith("patch_embed1.") for key in state):
        encoder_state = {key: value for key, value in state.items() if not key.startswith(IMAGENET_CLASSIFIER_KEYS)}
        _check_and_load(model.encoder, encoder_state, path, f"PVT-{model.variant} encoder")
        return {}
    keys = ", ".join(list(state)[:SHOWN_KEYS])
    raise CheckpointError(f"{path}: not a Trans4Trans or PVT checkpoint (first keys: {keys or 'none'})")


def _load_project(model: Trans4Trans, raw: Mapping[str, Any], path: Path) -> dict[str, Any]:
    meta = dict(raw.get("meta", {}))
    version = raw.get("version")
    if version != PROJECT_FORMAT_VERSION:
        raise CheckpointError(f"{path}: t4t-ar checkpoint version {version}, this tool reads {PROJECT_FORMAT_VERSION}")
    built = {"variant": model.variant, "heads": list(model.head_names), "embed_dim": model.embed_dim}
    for field, value in built.items():
        if field in meta and meta[field] != value:
            raise CheckpointError(f"{path}: made for {field} {meta[field]}, but the model has {value}")
    _check_and_load(model, raw["state_dict"], path, _describe(model))
    return meta


def save_checkpoint(model: Trans4Trans, path: str | Path, training: Mapping[str, Any] | None = None,
                    half: bool = False) -> Path:
    """Write the model in this project's format: state dict plus variant, heads, classes and training info;
    `half` stores the weights as float16 (half the size; they load back into a float32 model)."""
    path = Path(path)
    meta = {
        "variant": model.variant,
        "heads": list(model.head_names),
        "embed_dim": model.embed_dim,
        "classes": {name: list(HEAD_CLASSES[name]) for name in model.head_names},
        "training": dict(training or {}),
    }
    payload = {
        "format": PROJECT_FORMAT,
        "version": PROJECT_FORMAT_VERSION,
        "meta": meta,
        "state_dict": {key: value.half() if half and value.is_floating_point() else value
                       for key, value in model.state_dict().items()},
    }
    path.parent.mkdir(parents=True, exist_ok=True)
    partial = path.with_name(path.name + ".partial")
    torch.save(payload, partial)
    partial.replace(path)  # never leave a half-written checkpoint under the real name
    return path
