"""Recordings pass `rerun mcap check`, and `rerun mcap convert` turns them into images, pinhole and transforms."""

from __future__ import annotations

import re
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from foxglove_schemas_protobuf.Log_pb2 import Log
from foxglove_schemas_protobuf.PackedElementField_pb2 import PackedElementField
from foxglove_schemas_protobuf.PointCloud_pb2 import PointCloud

from recording_fixtures import make_frame
from t4t_ar.record import RecordingWriter

RERUN = Path(sys.executable).with_name("rerun")
if not RERUN.exists():
    RERUN = Path(shutil.which("rerun") or RERUN)
pytestmark = pytest.mark.skipif(not RERUN.exists(), reason="the rerun command line (rerun-sdk) is not installed")

CHUNK_LINE = re.compile(r" - (/\S*) - data columns: \[(.*)\]")
TRANSPOSED_ROW = re.compile(r"│ │ (\S+)\s+┆ (.*?)\s+│ │")


def rerun(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([str(RERUN), *args], capture_output=True, text=True, timeout=60)


def convert(recording: Path, rrd: Path, *options: str) -> Path:
    result = rerun("mcap", "convert", *options, str(recording), "-o", str(rrd))
    assert result.returncode == 0, result.stderr
    return rrd


def archetypes(rrd: Path) -> dict[str, set[str]]:
    """Entity path -> the archetypes of its data columns, from `rerun rrd print`."""
    result = rerun("rrd", "print", str(rrd))
    assert result.returncode == 0, result.stderr
    found: dict[str, set[str]] = {}
    for entity, columns in CHUNK_LINE.findall(result.stdout):
        found.setdefault(entity, set()).update(column.split(":")[0] for column in columns.split())
    return found


def component_values(rrd: Path, entity: str) -> dict[str, set[str]]:
    """Component -> the values it takes on `entity`, from `rerun rrd print -vvv --transposed`."""
    result = rerun("rrd", "print", "-vvv", "--transposed", "--entity", entity, str(rrd))
    assert result.returncode == 0, result.stderr
    values: dict[str, set[str]] = {}
    for component, value in TRANSPOSED_ROW.findall(result.stdout):
        values.setdefault(component, set()).add(value)
    return values


@pytest.fixture(scope="module")
def rrd(recording: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    return convert(recording, tmp_path_factory.mktemp("rrd") / "walk.rrd")


def test_rerun_mcap_check_passes(recording: Path) -> None:
    result = rerun("mcap", "check", str(recording))
    assert result.returncode == 0, result.stdout + result.stderr


def test_rerun_recognises_images_depth_pinhole_and_transforms(rrd: Path) -> None:
    found = archetypes(rrd)
    assert "EncodedImage" in found["/camera/rgb"]
    assert "Image" in found["/camera/depth"]
    assert "Pinhole" in found["/camera/calibration"]
    assert "Transform3D" in found["/tf"]
    assert "Image" in found["/labels/transparent"] and "Image" in found["/labels/general"]


def test_rerun_links_images_to_the_pinhole_and_the_pinhole_to_the_world(rrd: Path) -> None:
    pinhole = component_values(rrd, "/camera/calibration")
    assert pinhole["Pinhole:parent_frame"] == {"[camera]"}
    assert pinhole["Pinhole:child_frame"] == {"[camera_image_plane]"}
    for entity in ("/camera/rgb", "/camera/depth", "/labels/transparent"):
        assert component_values(rrd, entity)["CoordinateFrame:frame"] == {"[camera_image_plane]"}
    transform = component_values(rrd, "/tf")
    assert transform["Transform3D:parent_frame"] == {"[world]"}
    assert transform["Transform3D:child_frame"] == {"[camera]"}


def test_rerun_reads_depth_as_16_bit_millimetres(rrd: Path, frames) -> None:
    (image_format,) = component_values(rrd, "/camera/depth")["Image:format"]
    assert f"width: {frames[0].width}, height: {frames[0].height}" in image_format
    assert "channel_datatype: 8" in image_format  # Rerun's ChannelDatatype U16


def test_pipeline_topics_become_points_and_text_log(tmp_path: Path) -> None:
    path = tmp_path / "pipeline.mcap"
    points = np.random.default_rng(0).random((50, 3)).astype("<f4")
    fields = [PackedElementField(name=axis, offset=4 * i, type=PackedElementField.FLOAT32)
              for i, axis in enumerate("xyz")]
    with RecordingWriter(path) as writer:
        frame = make_frame(0)
        writer.write_frame(frame)
        writer.write_message("/points", PointCloud(frame_id="world", point_stride=12, fields=fields,
                                                   data=points.tobytes()), frame.timestamp_ns)
        writer.write_message("/guidance", Log(level=Log.WARNING, message="glass door ahead"), frame.timestamp_ns)
    found = archetypes(convert(path, tmp_path / "pipeline.rrd"))
    assert "Points3D" in found["/points"] and "TextLog" in found["/guidance"]


def test_a_truncated_recording_converts_with_recover(recording: Path, tmp_path: Path) -> None:
    data = recording.read_bytes()
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(data[: len(data) * 2 // 3])
    found = archetypes(convert(cut, tmp_path / "cut.rrd", "--recover"))
    assert "EncodedImage" in found["/camera/rgb"] and "Pinhole" in found["/camera/calibration"]
