"""The Transformer Parsing Module (TPM) decoder of Trans4Trans."""

from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import nn

from t4t_ar.model.attention import TransformerLayer
from t4t_ar.model.pvt import CHANNELS

TPM_SR_RATIOS = (4, 4, 4, 1)
TPM_HEADS = 2


class TokenProjection(nn.Module):
    """Flatten a feature map to tokens, project to the embedding width, LayerNorm."""

    def __init__(self, in_channels: int, embed_dim: int) -> None:
        super().__init__()
        self.proj = nn.Linear(in_channels, embed_dim)
        self.norm = nn.LayerNorm(embed_dim, eps=1e-5)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.norm(self.proj(x.flatten(2).transpose(1, 2)))


class TPMBlock(TransformerLayer):
    """One TPM: token projection and a single transformer layer (no q/kv bias, Hardswish MLP)."""

    def __init__(self, in_channels: int, embed_dim: int, sr_ratio: int) -> None:
        super().__init__(
            embed_dim, TPM_HEADS, 2 * embed_dim, sr_ratio, qkv_bias=False, activation=nn.Hardswish
        )
        self.proj = TokenProjection(in_channels, embed_dim)

    def forward(self, feature: torch.Tensor) -> torch.Tensor:  # type: ignore[override]
        batch, _, height, width = feature.shape
        tokens = super().forward(self.proj(feature), height, width)
        return tokens.transpose(1, 2).reshape(batch, -1, height, width)


class TPMDecoder(nn.Module):
    """Four TPMs, one per encoder stage, fused at stride 4, then a 1x1 classifier."""

    head1: TPMBlock  # set in __init__, as head1 to head4

    def __init__(self, num_classes: int, embed_dim: int = 64) -> None:
        super().__init__()
        for stage, (channels, sr) in enumerate(zip(CHANNELS, TPM_SR_RATIOS), start=1):
            setattr(self, f"head{stage}", TPMBlock(channels, embed_dim, sr))
        self.pred = nn.Conv2d(embed_dim, num_classes, kernel_size=1)

    def forward(self, features: list[torch.Tensor]) -> torch.Tensor:
        """Logits at the resolution of the first feature map (H/4 x W/4)."""
        size = features[0].shape[2:]
        out = None
        for stage in (4, 3, 2):
            parsed = getattr(self, f"head{stage}")(features[stage - 1])
            parsed = F.interpolate(parsed, size=size, mode="bilinear", align_corners=True)
            out = parsed if out is None else out + parsed
        out = out + self.head1(features[0])
        return self.pred(out)
