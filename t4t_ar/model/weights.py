"""Which weights a command uses: a file the user names, else the demo weights bundled with the package."""

from __future__ import annotations

import hashlib
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import torch

from t4t_ar.errors import UserError
from t4t_ar.model.checkpoint import PROJECT_FORMAT, fitted_state, load_contents, project_metadata, read_checkpoint
from t4t_ar.model.trans4trans import Trans4Trans, build_model

WEIGHTS_DIR = Path(__file__).resolve().parent.parent / "weights"
DEMO_WEIGHTS = WEIGHTS_DIR / "trans4trans-tiny-dual-synthetic-demo.pt"
DEMO_LABEL = "demo weights trained on synthetic scenes"
DEFAULT_INPUT_SIZE = (512, 512)


class NoWeightsError(UserError, ValueError):
    """No weights were given and this installation has no bundled ones: the message names both ways out."""


def default_weights() -> Path:
    """The bundled demo checkpoint; NoWeightsError when this installation has none."""
    if not DEMO_WEIGHTS.is_file():
        raise NoWeightsError(f"no weights: give a checkpoint, or train the demo weights into "
                             f"{DEMO_WEIGHTS} with `t4t-ar train synthetic-demo`")
    return DEMO_WEIGHTS


def resolve_weights(weights: str | Path | None = None) -> Path:
    """The checkpoint a command uses: `weights` when given (it must exist), else the bundled demo weights."""
    if not weights:
        return default_weights()
    path = Path(weights)
    if not path.is_file():
        raise NoWeightsError(f"{path}: no such checkpoint")
    return path


def load_model(weights: str | Path | None = None, variant: str = "tiny", heads: str = "dual",
               embed_dim: int = 64) -> tuple[Trans4Trans, dict[str, Any]]:
    """The model of `weights` (default: the bundled demo weights) in eval mode, and its metadata.

    A t4t-ar checkpoint says its own variant, heads and embedding; other layouts are built from the arguments.
    Both are checked, metadata and tensor shapes, before the model is built.
    """
    path = resolve_weights(weights)
    raw = read_checkpoint(path)  # read once: the metadata decides the model, then the weights fill it
    own = isinstance(raw, Mapping) and raw.get("format") == PROJECT_FORMAT
    meta = project_metadata(raw, path) if own else {}
    spec = (meta.get("variant", variant), meta.get("heads", heads), meta.get("embed_dim", embed_dim))
    with torch.device("meta"):  # a model without storage: the shapes are compared before any memory is spent
        fitted_state(build_model(*spec), raw, path)
    model = build_model(*spec)
    meta = load_contents(model, raw, path)  # the project's metadata, or what the layout says (encoder_only)
    return model.eval(), meta


def input_size(meta: Mapping[str, Any]) -> tuple[int, int]:
    """The (height, width) a checkpoint was trained at; the paper's 512x512 when it does not say."""
    size = meta.get("training", {}).get("input_size")
    return (int(size[0]), int(size[1])) if size else DEFAULT_INPUT_SIZE


def describe_weights(path: Path, meta: Mapping[str, Any]) -> str:
    """One line naming the weights, flagging demo weights as such."""
    demo = f" ({DEMO_LABEL})" if meta.get("training", {}).get("demo") else ""
    return f"{path}{demo}"


def describe_lineage(meta: Mapping[str, Any]) -> str | None:
    """One line naming the weights these were fine-tuned from (`training.lineage`), or None."""
    lineage = meta.get("training", {}).get("lineage") or []
    if not lineage:
        return None
    parent = lineage[-1]
    scores = "; ".join(f"{name} " + ", ".join(f"{head} {100 * miou:.1f}%" for head, miou in heads.items())
                       for name, heads in (parent.get("held_out") or {}).items())
    details = [parent.get("description") or "no description", f"{parent.get('iterations', '?')} iterations"]
    if scores:
        details.append(f"held-out mIoU {scores}")
    if len(lineage) > 1:
        details.append(f"{len(lineage) - 1} generation{'s' if len(lineage) > 2 else ''} before it")
    return f"fine-tuned from {str(parent.get('sha256', '?'))[:12]} ({', '.join(details)})"


def file_sha256(path: str | Path) -> str:
    """The SHA-256 of a file's bytes, in hex."""
    digest = hashlib.sha256()
    with open(path, "rb") as file:
        for block in iter(lambda: file.read(2**20), b""):
            digest.update(block)
    return digest.hexdigest()
