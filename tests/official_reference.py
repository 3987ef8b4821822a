"""An independent, functional re-statement of the official Trans4Trans forward pass.

It works straight on an official-layout state dict (Segmentron names), with explicit attention
matrices as the authors' code computes them, so that the package's modules can be checked against it.
"""

from __future__ import annotations

import json
from pathlib import Path

import torch
import torch.nn.functional as F

LAYOUT_FILE = Path(__file__).parent / "fixtures" / "official_checkpoint_layout.json"
ENCODER = dict(heads=(1, 2, 5, 8), sr=(8, 4, 2, 1), patch=(4, 2, 2, 2), grid=(56, 28, 14, 7))
DECODER = dict(heads=2, sr=(4, 4, 4, 1))


def official_layout(name: str) -> dict[str, list[int]]:
    """Key -> shape of one official layout: tiny_single, small_single or tiny_dual."""
    return json.loads(LAYOUT_FILE.read_text())["layouts"][name]


def random_state(layout: dict[str, list[int]], seed: int = 0) -> dict[str, torch.Tensor]:
    """Random tensors of the layout's shapes, scaled so that activations stay well-conditioned."""
    generator = torch.Generator().manual_seed(seed)
    state = {}
    for key, shape in layout.items():
        noise = torch.randn(shape, generator=generator)
        if "norm" in key and key.endswith("weight"):
            state[key] = 1 + 0.1 * noise
        elif key.endswith("bias") or "pos_embed" in key:
            state[key] = 0.05 * noise
        else:
            fan_in = max(1, int(torch.tensor(shape[1:]).prod())) if len(shape) > 1 else 1
            state[key] = noise / fan_in**0.5
    return state


def _ln(sd, prefix, x, eps):
    return F.layer_norm(x, x.shape[-1:], sd[prefix + "weight"], sd[prefix + "bias"], eps)


def _attention(sd, p, x, H, W, heads, sr):
    B, N, C = x.shape
    q = F.linear(x, sd[p + "q.weight"], sd.get(p + "q.bias")).reshape(B, N, heads, C // heads).permute(0, 2, 1, 3)
    if sr > 1:
        x_ = x.permute(0, 2, 1).reshape(B, C, H, W)
        x_ = F.conv2d(x_, sd[p + "sr.weight"], sd[p + "sr.bias"], stride=sr).reshape(B, C, -1).permute(0, 2, 1)
        x_ = _ln(sd, p + "norm.", x_, 1e-5)
    else:
        x_ = x
    kv = F.linear(x_, sd[p + "kv.weight"], sd.get(p + "kv.bias"))
    kv = kv.reshape(B, -1, 2, heads, C // heads).permute(2, 0, 3, 1, 4)
    k, v = kv[0], kv[1]
    attn = ((q @ k.transpose(-2, -1)) * (C // heads) ** -0.5).softmax(dim=-1)
    x = (attn @ v).transpose(1, 2).reshape(B, N, C)
    return F.linear(x, sd[p + "proj.weight"], sd[p + "proj.bias"])


def _block(sd, p, x, H, W, heads, sr, act):
    x = x + _attention(sd, p + "attn.", _ln(sd, p + "norm1.", x, 1e-6), H, W, heads, sr)
    hidden = act(F.linear(_ln(sd, p + "norm2.", x, 1e-6), sd[p + "mlp.fc1.weight"], sd[p + "mlp.fc1.bias"]))
    return x + F.linear(hidden, sd[p + "mlp.fc2.weight"], sd[p + "mlp.fc2.bias"])


def _encoder(sd, x):
    outs = []
    B = x.shape[0]
    for i in range(1, 5):
        p = f"encoder.patch_embed{i}."
        x = F.conv2d(x, sd[p + "proj.weight"], sd[p + "proj.bias"], stride=ENCODER["patch"][i - 1])
        H, W = x.shape[2:]
        x = _ln(sd, p + "norm.", x.flatten(2).transpose(1, 2), 1e-5)
        pos = sd[f"encoder.pos_embed{i}"]
        if i == 4:
            pos = pos[:, 1:]
        g = ENCODER["grid"][i - 1]
        pos = F.interpolate(pos.reshape(1, g, g, -1).permute(0, 3, 1, 2), size=(H, W), mode="bilinear")
        x = x + pos.reshape(1, -1, H * W).permute(0, 2, 1)
        j = 0
        while f"encoder.block{i}.{j}.norm1.weight" in sd:
            x = _block(sd, f"encoder.block{i}.{j}.", x, H, W, ENCODER["heads"][i - 1], ENCODER["sr"][i - 1], F.gelu)
            j += 1
        x = x.reshape(B, H, W, -1).permute(0, 3, 1, 2)
        outs.append(x)
    return outs


def _tpm(sd, p, feature, sr):
    B, _, H, W = feature.shape
    x = F.linear(feature.flatten(2).transpose(1, 2), sd[p + "proj.proj.weight"], sd[p + "proj.proj.bias"])
    x = _ln(sd, p + "proj.norm.", x, 1e-5)
    x = _block(sd, p, x, H, W, DECODER["heads"], sr, F.hardswish)
    return x.reshape(B, H, W, -1).permute(0, 3, 1, 2)


def _decoder(sd, p, features):
    size = features[0].shape[2:]
    up = lambda t: F.interpolate(t, size=size, mode="bilinear", align_corners=True)  # noqa: E731
    out = up(_tpm(sd, p + "head4.", features[3], 1))
    out = out + up(_tpm(sd, p + "head3.", features[2], 4))
    out = out + up(_tpm(sd, p + "head2.", features[1], 4))
    out = out + _tpm(sd, p + "head1.", features[0], 4)
    return F.conv2d(out, sd[p + "pred.weight"], sd[p + "pred.bias"])


def official_forward(sd: dict[str, torch.Tensor], x: torch.Tensor) -> list[torch.Tensor]:
    """Logits of every head in the state dict (fpt_head, or fpt_head_1 then fpt_head_2), at input size."""
    features = _encoder(sd, x)
    prefixes = ["fpt_head."] if "fpt_head.pred.weight" in sd else ["fpt_head_1.", "fpt_head_2."]
    return [
        F.interpolate(_decoder(sd, p, features), size=x.shape[2:], mode="bilinear", align_corners=True)
        for p in prefixes
    ]
