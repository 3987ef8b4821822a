"""Parameter and operation counts: the paper's accounting and the full count."""

from __future__ import annotations

from dataclasses import asdict, dataclass

import torch
from torch import nn
from torch.utils.flop_counter import FlopCounterMode, sdpa_flop_count


@dataclass(frozen=True)
class Complexity:
    """Model size and cost for one input size.

    `gflops` and `params_m` follow the paper: multiply-accumulates of Linear and Conv2d layers
    (which the paper calls FLOPs), parameters without positional embeddings. `gflops_full` is
    torch's own count of floating-point operations (two per multiply-accumulate, attention
    products included) and `params_m_full` counts every parameter.
    """

    params_m: float
    gflops: float
    params_m_full: float
    gflops_full: float
    size: int

    def as_dict(self) -> dict[str, float]:
        """Plain dict for JSON output."""
        return asdict(self)


def count_params(model: nn.Module, include_pos_embed: bool) -> int:
    """Number of parameters, optionally leaving out positional embeddings."""
    return sum(
        p.numel() for name, p in model.named_parameters() if include_pos_embed or "pos_embed" not in name
    )


def linear_conv_macs(model: nn.Module, sample: torch.Tensor) -> int:
    """Multiply-accumulates of every Linear and Conv2d layer for one forward pass."""
    total = 0

    def on_linear(module: nn.Linear, _inputs: tuple, output: torch.Tensor) -> None:
        nonlocal total
        total += output.numel() * module.in_features

    def on_conv(module: nn.Conv2d, _inputs: tuple, output: torch.Tensor) -> None:
        nonlocal total
        kernel = module.kernel_size[0] * module.kernel_size[1]
        total += output.numel() * (module.in_channels // module.groups) * kernel

    hooks = [
        module.register_forward_hook(on_linear if isinstance(module, nn.Linear) else on_conv)
        for module in model.modules()
        if isinstance(module, (nn.Linear, nn.Conv2d))
    ]
    try:
        with torch.no_grad():
            model(sample)
    finally:
        for hook in hooks:
            hook.remove()
    return total


def _cpu_sdpa_flops(query_shape, key_shape, value_shape, *_args, out_shape=None, **_kwargs) -> int:
    return sdpa_flop_count(query_shape, key_shape, value_shape)


# torch's counter knows the CUDA attention kernels but not the one SDPA dispatches to on the CPU.
_CPU_ATTENTION_FLOPS = {torch.ops.aten._scaled_dot_product_flash_attention_for_cpu: _cpu_sdpa_flops}


def full_flops(model: nn.Module, sample: torch.Tensor) -> int:
    """Floating-point operations as torch's FlopCounterMode counts them (attention included)."""
    counter = FlopCounterMode(display=False, custom_mapping=_CPU_ATTENTION_FLOPS)
    with torch.no_grad(), counter:
        model(sample)
    return counter.get_total_flops()


def measure_complexity(model: nn.Module, size: int = 512) -> Complexity:
    """Count the model's parameters and operations for one size x size RGB input."""
    was_training = model.training
    model.eval()
    sample = torch.zeros(1, 3, size, size)
    try:
        return Complexity(
            params_m=count_params(model, include_pos_embed=False) / 1e6,
            gflops=linear_conv_macs(model, sample) / 1e9,
            params_m_full=count_params(model, include_pos_embed=True) / 1e6,
            gflops_full=full_flops(model, sample) / 1e9,
            size=size,
        )
    finally:
        model.train(was_training)
