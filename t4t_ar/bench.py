"""Speed and memory of the model's backends on this machine, next to its matrix-multiply peak.

Each backend and the matmul peak are measured in a fresh process of their own, so that one
runtime's spinning thread pool or memory never counts against another.
"""

from __future__ import annotations

import multiprocessing
import statistics
import tempfile
import time
from collections.abc import Callable, Iterable
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch
import torch.nn.functional as F
from tqdm import tqdm

from t4t_ar.model.preprocess import IMAGENET_MEAN, IMAGENET_STD
from t4t_ar.model.complexity import full_flops
from t4t_ar.model.trans4trans import Trans4Trans

BACKENDS: tuple[str, ...] = ("torch", "onnxruntime")


@dataclass(frozen=True)
class BackendTiming:
    """Timed runs of one backend."""

    backend: str
    seconds: tuple[float, ...]
    peak_rss_mb: float
    gflops_full: float

    def as_dict(self) -> dict[str, float]:
        """The figures reported for this backend."""
        median_s = statistics.median(self.seconds)
        return {
            "median_ms": 1000 * median_s,
            "min_ms": 1000 * min(self.seconds),
            "max_ms": 1000 * max(self.seconds),
            "fps": 1 / median_s,
            "gflops_per_s": self.gflops_full / median_s,
            "peak_rss_mb": self.peak_rss_mb,
            "runs": len(self.seconds),
        }


def sample_image(size: int, seed: int = 0) -> np.ndarray:
    """A smooth, image-like random frame, normalised as the model expects: (1, 3, size, size)."""
    generator = torch.Generator().manual_seed(seed)
    coarse = torch.rand(1, 3, 8, 8, generator=generator)
    rgb = F.interpolate(coarse, size=(size, size), mode="bicubic", align_corners=False).clamp(0, 1)
    mean = torch.from_numpy(IMAGENET_MEAN).view(1, 3, 1, 1)
    std = torch.from_numpy(IMAGENET_STD).view(1, 3, 1, 1)
    return ((rgb - mean) / std).numpy()


def matmul_peak_gflops(threads: int, n: int = 2048, repeats: int = 7) -> float:
    """Best fp32 GFLOP/s of an n x n matrix product through torch on `threads` threads."""
    torch.set_num_threads(threads)
    a, b = torch.randn(n, n), torch.randn(n, n)
    for _ in range(2):
        a @ b
    best = min(_seconds(lambda: a @ b) for _ in range(repeats))
    return 2 * n**3 / best / 1e9


def _seconds(work: Callable[[], object]) -> float:
    start = time.perf_counter()
    work()
    return time.perf_counter() - start


def reset_peak_rss() -> None:
    """Start a new peak-memory window for this process (Linux; a no-op elsewhere)."""
    try:
        Path("/proc/self/clear_refs").write_text("5")
    except OSError:
        pass


def peak_rss_mb() -> float:
    """Peak resident memory of this process since the last reset, in MiB."""
    try:
        for line in Path("/proc/self/status").read_text().splitlines():
            if line.startswith("VmHWM:"):
                return int(line.split()[1]) / 1024
    except OSError:
        pass
    import resource

    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024


def _runner(backend: str, model: Trans4Trans | Path, threads: int) -> Callable[[np.ndarray], object]:
    """A function that runs one frame on the named backend (a model for torch, an ONNX file otherwise)."""
    if backend == "torch":
        torch.set_num_threads(threads)
        model = model.eval()

        def run_torch(image: np.ndarray) -> object:
            with torch.inference_mode():
                return model(torch.from_numpy(image))

        return run_torch
    from t4t_ar.model.onnx import OnnxSegmenter

    return OnnxSegmenter(model, threads)


def timed_runs(
    backend: str, model: Trans4Trans | Path, size: int, threads: int, warmup: int, runs: int, progress: bool
) -> tuple[tuple[float, ...], float]:
    """In the current process: warm up, time `runs` frames; returns (seconds, peak MiB)."""
    image = sample_image(size)
    reset_peak_rss()
    run = _runner(backend, model, threads)
    for _ in range(warmup):
        run(image)
    bar = tqdm(range(runs), desc=f"{backend:>12}", unit="frame", disable=not progress, leave=False)
    seconds = tuple(_seconds(lambda: run(image)) for _ in bar)
    return seconds, peak_rss_mb()


def in_fresh_process(function: Callable, *args: object) -> object:
    """Call `function(*args)` in a new interpreter and return its result."""
    context = multiprocessing.get_context("spawn")
    with ProcessPoolExecutor(max_workers=1, mp_context=context) as pool:
        return pool.submit(function, *args).result()


def resolve_backends(name: str) -> tuple[str, ...]:
    """`all` or one backend name, checked."""
    if name == "all":
        return BACKENDS
    if name not in BACKENDS:
        raise ValueError(f"unknown backend {name!r}; valid: {', '.join(BACKENDS)}, all")
    return (name,)


def run_benchmark(
    model: Trans4Trans,
    size: int,
    backends: Iterable[str],
    threads: int,
    warmup: int = 3,
    runs: int = 10,
    progress: bool = True,
) -> dict[str, object]:
    """Time each backend and measure the matmul peak: {backend: figures, "matmul_peak_gflops_per_s": …}."""
    if runs < 1 or warmup < 0:
        raise ValueError(f"runs must be at least 1 and warm-up at least 0, got {runs} and {warmup}")
    model = model.eval()
    gflops = full_flops(model, torch.from_numpy(sample_image(size))) / 1e9
    report: dict[str, object] = {"gflops_full": gflops, "threads": threads}
    with tempfile.TemporaryDirectory(prefix="t4t-ar-bench-") as tmp:
        for backend in backends:
            subject: Trans4Trans | Path = model
            if backend == "onnxruntime":
                from t4t_ar.model.onnx import export_onnx

                subject = export_onnx(model, Path(tmp) / "model.onnx", size)
            seconds, peak = in_fresh_process(timed_runs, backend, subject, size, threads, warmup, runs, progress)
            report[backend] = BackendTiming(backend, seconds, peak, gflops).as_dict()
    peak_gflops = in_fresh_process(matmul_peak_gflops, threads)
    report["matmul_peak_gflops_per_s"] = peak_gflops
    report["floor_ms"] = 1000 * gflops / peak_gflops
    return report
