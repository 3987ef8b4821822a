"""What a user can reach ends in one line or quietly, never a traceback or a hang: weights that are not weights,
weights that were never trained, a host this machine does not have, output into a closed pipe."""

from __future__ import annotations

import subprocess
from pathlib import Path

import numpy as np
import torch

from cli_runner import SCRIPT, assert_user_error, t4t_ar
from t4t_ar.model import load_checkpoint
from t4t_ar.model.onnx import OnnxSegmenter
from t4t_ar.model.preprocess import model_input
from t4t_ar.model.weights import default_weights, load_model

SAMPLE = Path(__file__).resolve().parents[1] / "recordings" / "corridor-glass-door.mcap"
RUN = ["run", "synthetic:corridor-glass-door", "--frames", "2"]


def test_files_that_are_not_weights_get_one_line(tmp_path):
    text = tmp_path / "x.pt"
    text.write_text("these are my notes, not a checkpoint\n" * 20)
    garbage = tmp_path / "model.onnx"
    garbage.write_bytes(b"\x08\x07" + bytes(range(256)) * 4)
    cases = [
        (["model", "export", "--weights", str(text), "-o", str(tmp_path / "m.onnx")], [str(text), "refused"]),
        ([*RUN, "--weights", str(text), "-o", str(tmp_path / "a.mcap")], [str(text), "refused"]),
        (["eval", "--weights", str(text), "--dataset", "synthetic", "--walks", "1"], [str(text), "refused"]),
        ([*RUN, "--weights", str(garbage), "-o", str(tmp_path / "b.mcap")], [str(garbage), "not a loadable ONNX"]),
    ]
    for args, fragments in cases:
        assert_user_error(t4t_ar(*args), *fragments)
    assert not list(tmp_path.glob("*.mcap")) and not (tmp_path / "m.onnx").exists()


def test_an_export_without_weights_is_the_demo_network(tmp_path):
    output = tmp_path / "demo.onnx"
    result = t4t_ar("model", "export", "--size", "128", "-o", str(output))
    assert result.returncode == 0, result.stderr
    session = OnnxSegmenter(output)
    assert session.trained
    demo, _ = load_model(default_weights())
    image = model_input(np.random.default_rng(3).integers(0, 255, (96, 128, 3), np.uint8), (128, 128))
    with torch.no_grad():
        expected = demo(torch.from_numpy(image))
    assert np.abs(session(image)["transparent"] - expected["transparent"].numpy()).max() < 1e-3


def test_an_untrained_network_is_said_loudly_and_refused_unless_allowed(tmp_path):
    output = tmp_path / "random.onnx"
    result = t4t_ar("model", "export", "--weights", "random", "--size", "64", "-o", str(output))
    assert result.returncode == 0, result.stderr
    assert "--weights random: this network has never been trained" in result.stderr
    assert not OnnxSegmenter(output).trained
    refused = t4t_ar(*RUN, "--weights", str(output), "-o", str(tmp_path / "walk.mcap"))
    assert_user_error(refused, str(output), "untrained", "--allow-untrained")
    assert not (tmp_path / "walk.mcap").exists()
    allowed = t4t_ar(*RUN, "--weights", str(output), "--allow-untrained", "-o", str(tmp_path / "walk.mcap"))
    assert allowed.returncode == 0, allowed.stderr


def test_imagenet_encoder_weights_alone_are_refused_unless_allowed(tmp_path):
    from t4t_ar.model import build_model

    encoder = {key: value for key, value in build_model("tiny", "dual").encoder.state_dict().items()}
    path = tmp_path / "pvt_tiny.pth"
    torch.save(encoder, path)
    assert load_checkpoint(build_model("tiny", "dual"), path)["encoder_only"]
    refused = t4t_ar(*RUN, "--segmenter", "torch", "--weights", str(path), "-o", str(tmp_path / "walk.mcap"))
    assert_user_error(refused, str(path), "decoder untrained", "--allow-untrained")
    scored = t4t_ar("eval", "--weights", str(path), "--dataset", "synthetic", "--walks", "1")
    assert_user_error(scored, str(path), "decoder untrained")


def test_a_host_this_machine_does_not_have_is_one_line_not_a_hang():
    result = t4t_ar("view", str(SAMPLE), "--host", "192.0.2.77", timeout=60)
    assert_user_error(result, "--host 192.0.2.77: cannot serve there")


def test_output_into_a_closed_pipe_ends_quietly():
    process = subprocess.Popen([str(SCRIPT), "palette", "check", "high-contrast", "cvd-safe", "see-through"],
                               stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    process.stdout.close()  # like `| head -0`: whatever it writes meets a closed pipe
    stderr = process.communicate(timeout=120)[1].decode()
    assert stderr == "" and process.returncode == 141
