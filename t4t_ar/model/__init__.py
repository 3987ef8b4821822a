"""The Trans4Trans model, its checkpoints, complexity and ONNX export."""

from t4t_ar.model.checkpoint import CheckpointError, load_checkpoint, save_checkpoint
from t4t_ar.model.trans4trans import HEAD_PRESETS, VARIANTS, Trans4Trans, build_model, resolve_heads

__all__ = [
    "CheckpointError",
    "HEAD_PRESETS",
    "VARIANTS",
    "Trans4Trans",
    "build_model",
    "load_checkpoint",
    "resolve_heads",
    "save_checkpoint",
]
