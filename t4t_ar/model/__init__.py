"""The Trans4Trans model, its checkpoints, complexity and ONNX export.

The names below load on first use, so that importing a submodule without torch (preprocess) stays light.
"""

from __future__ import annotations

import importlib
from typing import Any

_EXPORTS = {
    "CheckpointError": "t4t_ar.model.checkpoint",
    "load_checkpoint": "t4t_ar.model.checkpoint",
    "save_checkpoint": "t4t_ar.model.checkpoint",
    "HEAD_PRESETS": "t4t_ar.model.trans4trans",
    "VARIANTS": "t4t_ar.model.trans4trans",
    "Trans4Trans": "t4t_ar.model.trans4trans",
    "build_model": "t4t_ar.model.trans4trans",
    "resolve_heads": "t4t_ar.model.trans4trans",
}

__all__ = sorted(_EXPORTS)


def __getattr__(name: str) -> Any:
    if name not in _EXPORTS:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    return getattr(importlib.import_module(_EXPORTS[name]), name)
