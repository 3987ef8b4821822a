"""ONNX export and the onnxruntime session against PyTorch."""

from __future__ import annotations

import numpy as np
import onnx
import pytest
import torch

from t4t_ar.bench import sample_image
from t4t_ar.model import build_model, load_checkpoint
from t4t_ar.model.onnx import OnnxModelError, OnnxSegmenter, export_onnx


@pytest.fixture(scope="module")
def exported(tmp_path_factory, official_tiny_dual_state):
    """The dual tiny model with official-layout weights, and its ONNX export at 512x512."""
    folder = tmp_path_factory.mktemp("onnx")
    checkpoint = folder / "dual.pth"
    torch.save({"state_dict": official_tiny_dual_state}, checkpoint)
    model = build_model("tiny", "dual").eval()
    load_checkpoint(model, checkpoint)
    return model, export_onnx(model, folder / "model.onnx", size=512)


def test_onnx_logits_and_argmax_match_pytorch(exported):
    model, path = exported
    session = OnnxSegmenter(path, threads=2)
    assert session.head_names == ("transparent", "general") and session.size == 512
    image = sample_image(512, seed=7)
    ours = session(image)
    with torch.no_grad():
        reference = model(torch.from_numpy(image))
    for head in ("transparent", "general"):
        expected = reference[head].numpy()
        assert ours[head].shape == expected.shape
        assert np.abs(ours[head] - expected).max() < 1e-3
        agreement = (ours[head].argmax(1) == expected.argmax(1)).mean()
        assert agreement >= 0.999
        assert len(np.unique(expected.argmax(1))) > 1  # a real test: more than one class is predicted


def test_export_names_input_and_one_output_per_head(exported):
    _, path = exported
    graph = onnx.load(path, load_external_data=False).graph
    assert [i.name for i in graph.input] == ["image"]
    assert [o.name for o in graph.output] == ["transparent", "general"]
    dims = [d.dim_value for d in graph.output[1].type.tensor_type.shape.dim]
    assert dims == [1, 13, 512, 512]


def test_session_refuses_wrong_input_shape(exported):
    _, path = exported
    with pytest.raises(ValueError, match=r"expects input of shape \(1, 3, 512, 512\)"):
        OnnxSegmenter(path)(np.zeros((1, 3, 256, 256), np.float32))


def test_session_names_missing_and_foreign_files(tmp_path):
    with pytest.raises(OnnxModelError, match="no such ONNX file"):
        OnnxSegmenter(tmp_path / "absent.onnx")
    garbage = tmp_path / "garbage.onnx"
    garbage.write_bytes(b"\x00not onnx")
    with pytest.raises(OnnxModelError, match="not a loadable ONNX model"):
        OnnxSegmenter(garbage)
    graph = onnx.helper.make_graph(
        [onnx.helper.make_node("Identity", ["x"], ["y"])], "identity",
        [onnx.helper.make_tensor_value_info("x", onnx.TensorProto.FLOAT, [1])],
        [onnx.helper.make_tensor_value_info("y", onnx.TensorProto.FLOAT, [1])],
    )
    foreign = tmp_path / "foreign.onnx"
    onnx.save(onnx.helper.make_model(graph, opset_imports=[onnx.helper.make_opsetid("", 18)]), foreign)
    with pytest.raises(OnnxModelError, match="not exported by t4t-ar"):
        OnnxSegmenter(foreign)
