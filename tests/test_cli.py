"""The t4t-ar command as a user runs it: real processes, real files, exit codes."""

from __future__ import annotations

import json
import pickle
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import torch

from cli_runner import SCRIPT, assert_user_error, t4t_ar
from t4t_ar.bench import BACKENDS, sample_image
from t4t_ar.model import build_model, load_checkpoint, save_checkpoint
from t4t_ar.model.onnx import OnnxSegmenter
from t4t_ar.perception.backends import offered_variants


def test_model_info_json_gives_the_paper_figures():
    result = t4t_ar("model", "info", "--variant", "tiny", "--heads", "dual", "--size", "512", "--json")
    assert result.returncode == 0, result.stderr
    figures = json.loads(result.stdout)
    assert figures["gflops"] == pytest.approx(11.22, rel=0.005)
    assert figures["params_m"] == pytest.approx(13.10, rel=0.005)
    assert figures["gflops_full"] > 2 * figures["gflops"]
    assert figures["params_m_full"] > figures["params_m"]


def test_the_default_run_is_the_demo_and_replaces_no_file(tmp_path):
    taken = tmp_path / "t4t-ar-demo.mcap"
    taken.write_bytes(b"someone's recording")
    command = [str(SCRIPT)] if SCRIPT.exists() else [sys.executable, "-m", "t4t_ar"]
    result = subprocess.run(command, cwd=tmp_path, capture_output=True, text=True, timeout=600)
    assert result.returncode == 0, result.stderr
    assert taken.read_bytes() == b"someone's recording"
    assert (tmp_path / "t4t-ar-demo-2.mcap").is_file()
    assert "wrote t4t-ar-demo-2.mcap: 150 frames from synthetic:corridor-glass-door" in result.stdout
    assert "demo weights trained on synthetic scenes" in result.stdout
    assert "glass door" in result.stdout
    assert result.stdout.rstrip().endswith("view it with: t4t-ar view t4t-ar-demo-2.mcap")


@pytest.mark.parametrize(
    "args, fragments",
    [
        (["model", "info", "--variant", "huge"], ["unknown variant 'huge'", "tiny, small, medium"]),
        (["model", "info", "--heads", "glass"], ["unknown heads 'glass'", "dual, single"]),
        (["model", "info", "--size", "500"], ["--size 500", "multiple of 32"]),
        (["bench", "--backend", "tensorrt"], ["unknown backend 'tensorrt'", "torch, onnxruntime, all", "torch-bf16"]),
        (["bench", "--size", "320x250"], ["--size 320x250", "multiple of 32"]),
        (["bench", "--size", "320x256x2"], ["--size 320x256x2", "expected WIDTHxHEIGHT or one side"]),
        (["bench", "--size", "-512"], ["--size -512", "expected WIDTHxHEIGHT or one side"]),
        (["model", "export"], ["-o/--output"]),
        (["model", "export", "-o", "model.txt"], ["model.txt", "ending in .onnx"]),
        (["palette"], ["t4t-ar palette: error: say which: list, check or preview"]),
        (["model"], ["t4t-ar model: error: say which: info or export"]),
    ],
)
def test_bad_arguments_get_one_line_and_exit_2(args, fragments):
    assert_user_error(t4t_ar(*args), *fragments)


class _Payload:
    """Unpickling this would create `marker`: the sign that code ran."""

    def __init__(self, marker: Path) -> None:
        self.marker = marker

    def __reduce__(self):
        return (Path.touch, (self.marker,))


def test_missing_and_malicious_weights_are_reported(tmp_path):
    missing = tmp_path / "nowhere.pth"
    assert_user_error(t4t_ar("model", "export", "--weights", str(missing), "-o", str(tmp_path / "m.onnx")),
                      str(missing), "no such checkpoint file")
    evil = tmp_path / "evil.pth"
    marker = tmp_path / "code-ran"
    evil.write_bytes(pickle.dumps({"state_dict": {}, "hook": _Payload(marker)}, protocol=2))
    result = t4t_ar("model", "export", "--weights", str(evil), "-o", str(tmp_path / "m.onnx"))
    assert_user_error(result, str(evil), "refused")
    assert not marker.exists()
    assert not (tmp_path / "m.onnx").exists()


def test_export_with_weights_writes_a_matching_onnx_model(tmp_path):
    model = build_model("tiny", "dual")
    with torch.no_grad():
        for parameter in model.parameters():
            parameter.add_(0.05 * torch.randn_like(parameter))
    checkpoint = save_checkpoint(model, tmp_path / "tuned.pt")
    output = tmp_path / "out" / "model.onnx"
    output.parent.mkdir()
    result = t4t_ar("model", "export", "--variant", "tiny", "--heads", "dual", "--weights", str(checkpoint),
                    "--size", "128", "-o", str(output))
    assert result.returncode == 0, result.stderr
    assert str(output) in result.stdout
    session = OnnxSegmenter(output)
    image = sample_image(128, seed=4)
    reference = build_model("tiny", "dual").eval()
    load_checkpoint(reference, checkpoint)
    with torch.no_grad():
        expected = reference(torch.from_numpy(image))
    got = session(image)
    assert np.abs(got["general"] - expected["general"].numpy()).max() < 1e-3


def test_bench_json_reports_each_backend_the_best_and_the_matmul_peak():
    result = t4t_ar("bench", "--variant", "tiny", "--heads", "single", "--size", "160x128", "--backend", "all",
                    "--threads", "1", "--runs", "3", "--warmup", "1", "--json")
    assert result.returncode == 0, result.stderr
    report = json.loads(result.stdout)
    assert report["matmul_peak_gflops_per_s"] > 1
    assert report["size"] == [128, 160]  # WxH: width 160, height 128
    variants = offered_variants()
    assert [name for name in BACKENDS if name in report] == list(variants)
    best = report["best"]
    assert best["variant"] in variants and report[best["variant"]]["precision"] == best["precision"]
    assert best["median_ms"] == report[best["variant"]]["median_ms"]
    assert min(report[best["variant"]]["agreement"].values()) >= 0.99
    assert best["median_ms"] == min(report[name]["median_ms"] for name in variants
                                    if min(report[name]["agreement"].values()) >= 0.99)
    assert report["torch"]["agreement"] == {"transparent": 1.0}
    for backend in variants:
        row = report[backend]
        assert row["runs"] == 3
        assert 0 < row["min_ms"] <= row["median_ms"] <= row["max_ms"]
        assert row["fps"] == pytest.approx(1000 / row["median_ms"])
        assert row["gflops_per_s"] == pytest.approx(report["gflops_full"] / row["median_ms"] * 1000)
        assert row["peak_rss_mb"] > 50
    assert report["floor_ms"] == pytest.approx(1000 * report["gflops_full"] / report["matmul_peak_gflops_per_s"])
