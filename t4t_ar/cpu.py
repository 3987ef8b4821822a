"""What this CPU offers, found at run time: machines differ (AVX2 only on one, AVX-512 with AMX on another)."""

from __future__ import annotations

from functools import lru_cache
from pathlib import Path

BF16_FLAGS = ("amx_bf16", "avx512_bf16")
"""Instruction sets that make bfloat16 matrix products fast; without them bf16 is emulated and slower."""


@lru_cache(maxsize=1)
def cpu_flags() -> frozenset[str]:
    """The CPU's feature flags from /proc/cpuinfo (empty where it cannot be read)."""
    try:
        text = Path("/proc/cpuinfo").read_text(errors="replace")
    except OSError:
        return frozenset()
    for line in text.splitlines():
        if line.startswith("flags"):
            return frozenset(line.partition(":")[2].split())
    return frozenset()


def has_fast_bf16() -> bool:
    """Whether bfloat16 arithmetic runs in hardware here (AMX or AVX-512 BF16)."""
    return any(flag in cpu_flags() for flag in BF16_FLAGS)
