"""Segmenters on real frames: the oracle, and the bundled demo weights on torch and onnxruntime."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from t4t_ar.classes import HEAD_CLASSES
from t4t_ar.model import weights
from t4t_ar.model.weights import NoWeightsError
from t4t_ar.perception.segmenter import (
    OnnxRuntimeSegmenter, OracleSegmenter, SegmenterError, TorchSegmenter, onnx_cache_path, open_segmenter,
)
from t4t_ar.sources.synthetic import SyntheticSource


@pytest.fixture(scope="module")
def frame():
    return SyntheticSource("corridor-glass-door", frames=150, seed=1_000_001, width=320, height=240).frame(60)


@pytest.fixture(scope="module")
def torch_segmenter():
    return TorchSegmenter()


@pytest.fixture(scope="module")
def onnx_segmenter(tmp_path_factory):
    return OnnxRuntimeSegmenter(cache=tmp_path_factory.mktemp("onnx-cache"))


def test_the_oracle_returns_the_frames_own_labels(frame):
    result = OracleSegmenter().segment(frame)
    for head, labels in frame.labels.items():
        assert np.array_equal(result.heads[head].labels, labels)
        assert (result.heads[head].confidence == 1).all()
    door = result.heads["transparent"].stuff["glass door"]
    assert np.array_equal(door > 0.5, frame.labels["transparent"] == HEAD_CLASSES["transparent"].index("glass door"))
    assert set(result.heads["general"].stuff) == {"floor", "wall", "ceiling"}


def test_the_oracle_needs_labels(frame):
    with pytest.raises(SegmenterError, match="needs ground-truth labels"):
        OracleSegmenter().segment(dataclasses.replace(frame, labels={}))


def test_the_demo_weights_segment_a_held_out_frame(frame, torch_segmenter):
    result = torch_segmenter.segment(frame)
    assert "demo weights trained on synthetic scenes" in torch_segmenter.description
    for head, truth in frame.labels.items():
        output = result.heads[head]
        assert output.labels.shape == truth.shape and output.labels.dtype == np.uint8
        assert (output.labels == truth).mean() > 0.9
        assert ((output.confidence > 0) & (output.confidence <= 1.0 + 1e-6)).all()
    stuff = result.heads["transparent"].stuff
    total = sum(stuff.values())
    assert (total <= 1.0 + 1e-5).all()
    door = frame.labels["transparent"] == HEAD_CLASSES["transparent"].index("glass door")
    assert stuff["glass door"][door].mean() > 0.8


def test_onnxruntime_agrees_with_torch(frame, torch_segmenter, onnx_segmenter):
    assert onnx_segmenter.input_size == torch_segmenter.input_size == (256, 320)
    torch_result, onnx_result = torch_segmenter.segment(frame), onnx_segmenter.segment(frame)
    for head in frame.labels:
        agree = (torch_result.heads[head].labels == onnx_result.heads[head].labels).mean()
        assert agree > 0.999
        assert np.abs(torch_result.heads[head].confidence - onnx_result.heads[head].confidence).max() < 1e-3


def test_the_onnx_export_is_cached_by_contents_and_size(onnx_segmenter, tmp_path):
    cached = onnx_cache_path(weights.DEMO_WEIGHTS, (256, 320), onnx_segmenter.session.path.parent)
    assert cached == onnx_segmenter.session.path and cached.is_file()
    assert onnx_cache_path(weights.DEMO_WEIGHTS, (256, 256), tmp_path).name != cached.name
    copy = tmp_path / "other.pt"
    data = weights.DEMO_WEIGHTS.read_bytes()
    copy.write_bytes(data[:-1] + bytes([data[-1] ^ 1]))  # one bit changed
    assert onnx_cache_path(copy, (256, 320), tmp_path).name.split("-")[-2] != cached.name.split("-")[-2]


def test_a_missing_checkpoint_is_named(tmp_path):
    with pytest.raises(NoWeightsError, match=r"nothing\.pt: no such checkpoint"):
        open_segmenter("torch", tmp_path / "nothing.pt")


def test_without_weights_the_message_names_both_ways_out(monkeypatch, tmp_path):
    monkeypatch.setattr(weights, "DEMO_WEIGHTS", tmp_path / "absent.pt")
    with pytest.raises(NoWeightsError, match=r"pass --weights CHECKPOINT, or train the demo weights"):
        open_segmenter("onnxruntime")


def test_an_unknown_backend_lists_the_known_ones():
    with pytest.raises(SegmenterError, match="onnxruntime, torch, oracle"):
        open_segmenter("tensorrt")
