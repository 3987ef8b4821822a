"""Does onnxruntime's static int8 quantisation pay off for Trans4Trans on this CPU?

Exports the model, calibrates a static int8 copy (per-channel weights, QOperator format, the
Linear and Conv layers) on generated frames, then times both and compares their argmax on held-out
synthetic frames (perception.backends.held_out_inputs).
Usage: .venv/bin/python benchmarks/int8_quantisation.py [--variant tiny] [--heads dual] [--size 512]
    [--weights CHECKPOINT (default: an untrained network)]
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import tempfile
from pathlib import Path
from typing import Any

import numpy as np
import onnx
from onnxruntime.quantization import CalibrationDataReader, QuantFormat, QuantType, quantize_static
from onnxruntime.quantization.shape_inference import quant_pre_process

from t4t_ar.bench import argmax_labels, in_fresh_process, sample_image, timed_runs
from t4t_ar.model import build_model
from t4t_ar.model.onnx import INPUT_NAME, OnnxSegmenter, export_onnx
from t4t_ar.model.weights import load_model
from t4t_ar.perception.backends import agreement, held_out_inputs


class Frames(CalibrationDataReader):
    """Calibration frames: generated images, none of them the timed one."""

    def __init__(self, size: int, count: int) -> None:
        self.frames = iter(sample_image(size, seed=100 + i) for i in range(count))

    def get_next(self) -> dict[str, np.ndarray] | None:
        frame = next(self.frames, None)
        return None if frame is None else {INPUT_NAME: frame}


def weight_layers(path: Path) -> list[str]:
    """Names of the MatMul, Gemm and Conv nodes whose second input is a stored weight."""
    graph = onnx.load(path).graph
    weights = {tensor.name for tensor in graph.initializer}
    return [n.name for n in graph.node if n.op_type in ("MatMul", "Gemm", "Conv") and n.input[1] in weights]


def quantise(fp32: Path, folder: Path, size: int, calibration_frames: int) -> Path:
    """A static int8 copy of `fp32`, keeping its metadata."""
    prepared, int8 = folder / "prepared.onnx", folder / "int8.onnx"
    quant_pre_process(str(fp32), str(prepared))
    quantize_static(
        str(prepared), str(int8), Frames(size, calibration_frames), quant_format=QuantFormat.QOperator,
        per_channel=True, activation_type=QuantType.QUInt8, weight_type=QuantType.QInt8,
        nodes_to_quantize=weight_layers(prepared),
    )
    model = onnx.load(int8)
    del model.metadata_props[:]
    model.metadata_props.extend(onnx.load(fp32).metadata_props)
    onnx.save(model, int8)
    return int8


def median_ms(path: Path, size: int, threads: int, runs: int) -> float:
    """Median time of one frame, measured in a fresh process as `t4t-ar bench` does."""
    seconds, _peak, _labels = in_fresh_process(timed_runs, "onnxruntime", path, size, threads, 3, runs, True)
    return 1000 * statistics.median(seconds)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--variant", default="tiny")
    parser.add_argument("--heads", default="dual")
    parser.add_argument("--size", type=int, default=512)
    parser.add_argument("--runs", type=int, default=10)
    parser.add_argument("--threads", type=int, default=os.cpu_count() or 1)
    parser.add_argument("--calibration-frames", type=int, default=16)
    parser.add_argument("--weights", help="checkpoint (default: an untrained network of --variant and --heads)")
    args = parser.parse_args()
    model = load_model(args.weights)[0] if args.weights else build_model(args.variant, args.heads).eval()
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        fp32 = export_onnx(model, folder / "fp32.onnx", args.size)
        int8 = quantise(fp32, folder, args.size, args.calibration_frames)
        report: dict[str, Any] = {name: {"median_ms": median_ms(path, args.size, args.threads, args.runs)}
                  for name, path in (("fp32", fp32), ("int8", int8))}
        frames = held_out_inputs((args.size, args.size))
        reference, quantised = OnnxSegmenter(fp32), OnnxSegmenter(int8)
        agreements = [agreement(argmax_labels(reference(image)), argmax_labels(quantised(image))) for image in frames]
    report["argmax_agreement"] = {head: float(np.mean([share[head] for share in agreements])) for head in agreements[0]}
    report["int8_speedup"] = report["fp32"]["median_ms"] / report["int8"]["median_ms"]
    print(json.dumps(report, indent=2))


if __name__ == "__main__":
    main()
