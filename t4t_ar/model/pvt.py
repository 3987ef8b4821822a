"""PVT v1 encoder (Pyramid Vision Transformer), with the official parameter names."""

from __future__ import annotations

from dataclasses import dataclass

import torch
import torch.nn.functional as F
from torch import nn

from t4t_ar.model.attention import TransformerLayer

CHANNELS = (64, 128, 320, 512)
NUM_HEADS = (1, 2, 5, 8)
MLP_RATIOS = (8, 8, 4, 4)
SR_RATIOS = (8, 4, 2, 1)
PATCH_SIZES = (4, 2, 2, 2)
PRETRAIN_GRIDS = (56, 28, 14, 7)  # positional embeddings are stored for a 224x224 input

DEPTHS: dict[str, tuple[int, int, int, int]] = {
    "tiny": (2, 2, 2, 2),
    "small": (3, 4, 6, 3),
    "medium": (3, 4, 18, 3),
}
"""Blocks per stage of each PVT variant."""


@dataclass(frozen=True)
class StageShape:
    """Token grid of one stage."""

    height: int
    width: int


class PatchEmbedding(nn.Module):
    """Strided convolution to tokens, then LayerNorm."""

    def __init__(self, in_channels: int, out_channels: int, patch_size: int) -> None:
        super().__init__()
        self.proj = nn.Conv2d(in_channels, out_channels, kernel_size=patch_size, stride=patch_size)
        self.norm = nn.LayerNorm(out_channels, eps=1e-5)

    def forward(self, x: torch.Tensor) -> tuple[torch.Tensor, StageShape]:
        x = self.proj(x)
        shape = StageShape(x.shape[2], x.shape[3])
        return self.norm(x.flatten(2).transpose(1, 2)), shape


def resize_pos_embed(pos_embed: torch.Tensor, grid: int, shape: StageShape) -> torch.Tensor:
    """Resize a (1, grid*grid, C) positional embedding to the stage's token grid (bilinear)."""
    if (shape.height, shape.width) == (grid, grid):
        return pos_embed
    channels = pos_embed.shape[-1]
    square = pos_embed.reshape(1, grid, grid, channels).permute(0, 3, 1, 2)
    resized = F.interpolate(square, size=(shape.height, shape.width), mode="bilinear", align_corners=False)
    return resized.flatten(2).transpose(1, 2)


class PVT(nn.Module):
    """Four-stage PVT v1 encoder returning the feature maps F1..F4 (strides 4, 8, 16, 32)."""

    def __init__(self, variant: str = "tiny", drop_path_rate: float = 0.1) -> None:
        super().__init__()
        if variant not in DEPTHS:
            raise ValueError(f"unknown PVT variant {variant!r}; valid: {', '.join(DEPTHS)}")
        self.variant = variant
        depths = DEPTHS[variant]
        # on the CPU even while a model is built on the meta device (checkpoint shapes are checked on one)
        drop_rates = torch.linspace(0, drop_path_rate, sum(depths), device="cpu").tolist()
        in_channels = 3
        for stage, (dim, heads, mlp, sr, patch, grid, depth) in enumerate(
            zip(CHANNELS, NUM_HEADS, MLP_RATIOS, SR_RATIOS, PATCH_SIZES, PRETRAIN_GRIDS, depths), start=1
        ):
            slots = grid * grid + (1 if stage == 4 else 0)  # stage 4 keeps the classifier's token slot
            setattr(self, f"patch_embed{stage}", PatchEmbedding(in_channels, dim, patch))
            setattr(self, f"pos_embed{stage}", nn.Parameter(torch.zeros(1, slots, dim)))
            first = sum(depths[: stage - 1])
            layers = [
                TransformerLayer(dim, heads, dim * mlp, sr, qkv_bias=True, drop_path=drop_rates[first + j])
                for j in range(depth)
            ]
            setattr(self, f"block{stage}", nn.ModuleList(layers))
            in_channels = dim
        self._init_weights()

    def _init_weights(self) -> None:
        for stage in range(1, 5):
            nn.init.trunc_normal_(getattr(self, f"pos_embed{stage}"), std=0.02)
        for module in self.modules():
            if isinstance(module, nn.Linear):
                nn.init.trunc_normal_(module.weight, std=0.02)
                if module.bias is not None:
                    nn.init.zeros_(module.bias)

    def forward(self, x: torch.Tensor) -> list[torch.Tensor]:
        features = []
        for stage in range(1, 5):
            tokens, shape = getattr(self, f"patch_embed{stage}")(x)
            pos_embed = getattr(self, f"pos_embed{stage}")
            if stage == 4:
                pos_embed = pos_embed[:, 1:]
            tokens = tokens + resize_pos_embed(pos_embed, PRETRAIN_GRIDS[stage - 1], shape)
            for layer in getattr(self, f"block{stage}"):
                tokens = layer(tokens, shape.height, shape.width)
            x = tokens.transpose(1, 2).reshape(tokens.shape[0], -1, shape.height, shape.width)
            features.append(x)
        return features
