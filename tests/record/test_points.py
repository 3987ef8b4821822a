"""Point clouds round-trip through foxglove.PointCloud, and Rerun reads them from a recording as coloured Points3D."""

from __future__ import annotations

import re
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from foxglove_schemas_protobuf.PackedElementField_pb2 import PackedElementField
from foxglove_schemas_protobuf.PointCloud_pb2 import PointCloud as PointCloudMessage

from t4t_ar.perception.fusion import PointCloud
from t4t_ar.record import RecordingError, RecordingReader, RecordingWriter
from t4t_ar.record.points import decode_points, encode_points
from t4t_ar.record.schema import POINTS_TOPIC
from t4t_ar.sources.synthetic.source import SyntheticSource

RERUN = Path(sys.executable).with_name("rerun")
if not RERUN.exists():
    RERUN = Path(shutil.which("rerun") or RERUN)
COLOURS_ROW = re.compile(r"Points3D:colors\s+┆ \[([\d, ]+)\]")


@pytest.fixture
def cloud() -> PointCloud:
    rng = np.random.default_rng(7)
    return PointCloud(rng.normal(size=(40, 3)).astype(np.float32), rng.integers(0, 256, (40, 3), np.uint8),
                      rng.integers(0, 16, 40, np.uint8))


def test_a_cloud_round_trips_exactly(cloud: PointCloud) -> None:
    message = PointCloudMessage.FromString(encode_points(cloud, 1_234_567_890_123).SerializeToString())
    back = decode_points(message)
    np.testing.assert_array_equal(back.points, cloud.points)
    np.testing.assert_array_equal(back.colours, cloud.colours)
    np.testing.assert_array_equal(back.labels, cloud.labels)
    assert back.points.dtype == np.float32 and back.colours.dtype == np.uint8 and back.labels.dtype == np.uint8


def test_the_message_is_in_the_world_with_foxglove_colour_fields(cloud: PointCloud) -> None:
    message = encode_points(cloud, 1_234_567_890_123)
    assert message.frame_id == "world"
    assert message.timestamp.ToNanoseconds() == 1_234_567_890_123
    assert (message.pose.orientation.w, message.pose.orientation.x, message.pose.position.z) == (1.0, 0.0, 0.0)
    layout = [(field.name, field.offset, PackedElementField.NumericType.Name(field.type)) for field in message.fields]
    assert layout == [("x", 0, "FLOAT32"), ("y", 4, "FLOAT32"), ("z", 8, "FLOAT32"), ("red", 12, "UINT8"),
                      ("green", 13, "UINT8"), ("blue", 14, "UINT8"), ("alpha", 15, "UINT8"), ("label", 16, "UINT8")]
    assert message.point_stride == 17 and len(message.data) == 17 * len(cloud)
    assert set(message.data[15::17]) == {255}


def test_decoding_honours_offsets_stride_types_and_pose() -> None:
    points = np.array([[1.0, 2.0, 3.0], [4.0, 5.0, 6.0]])
    layout = (("label", 0, "UINT8", "u1"), ("z", 4, "FLOAT64", "<f8"), ("blue", 12, "UINT8", "u1"),
              ("x", 16, "FLOAT32", "<f4"), ("y", 20, "FLOAT32", "<f4"))
    packed = np.zeros(2, np.dtype({"names": [name for name, *_ in layout], "formats": [f for *_, f in layout],
                                   "offsets": [offset for _, offset, *_ in layout], "itemsize": 28}))
    packed["x"], packed["y"], packed["z"] = points.T
    packed["blue"], packed["label"] = (9, 200), (3, 4)
    fields = [PackedElementField(name=name, offset=offset, type=getattr(PackedElementField, kind))
              for name, offset, kind, _ in layout]
    message = PointCloudMessage(frame_id="world", point_stride=28, fields=fields, data=packed.tobytes())
    message.pose.position.x = 10.0
    message.pose.orientation.z, message.pose.orientation.w = np.sqrt(0.5), np.sqrt(0.5)  # 90 degrees about z
    back = decode_points(message)
    np.testing.assert_allclose(back.points, [[8.0, 1.0, 3.0], [5.0, 4.0, 6.0]], atol=1e-6)
    np.testing.assert_array_equal(back.colours, [[0, 0, 9], [0, 0, 200]])
    assert back.labels.tolist() == [3, 4]


def test_a_cloud_without_z_or_with_a_short_stride_is_refused() -> None:
    flat = PointCloudMessage(point_stride=8, data=bytes(16), fields=[
        PackedElementField(name=axis, offset=4 * i, type=PackedElementField.FLOAT32) for i, axis in enumerate("xy")])
    with pytest.raises(RecordingError, match="lacks z"):
        decode_points(flat)
    flat.fields.add(name="z", offset=8, type=PackedElementField.FLOAT32)
    with pytest.raises(RecordingError, match="do not fit points of 8 bytes"):
        decode_points(flat)


def rerun(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([str(RERUN), *args], capture_output=True, text=True, timeout=60)


@pytest.mark.skipif(not RERUN.exists(), reason="the rerun command line (rerun-sdk) is not installed")
def test_a_recording_with_points_passes_rerun_and_gives_coloured_points3d(tmp_path: Path) -> None:
    source = SyntheticSource("corridor-glass-door", frames=2, width=64, height=48)
    clouds = [PointCloud(np.array([[0.0, 1.0, 0.0], [0.5, 2.0, 1.5]], np.float32),
                         np.array([[255, 0, 0], [10, 20, 30]], np.uint8), np.array([1, 9], np.uint8)),
              PointCloud(np.array([[1.0, 1.0, 1.0]], np.float32), np.array([[0, 0, 255]], np.uint8),
                         np.array([0], np.uint8))]
    path = tmp_path / "walk.mcap"
    with RecordingWriter(path) as writer:
        for frame, points in zip(source, clouds):
            writer.write_frame(frame)
            writer.write_message(POINTS_TOPIC, encode_points(points, frame.timestamp_ns), frame.timestamp_ns)
    with RecordingReader(path) as reader:
        stored = [decode_points(message) for _, _, message in reader.messages([POINTS_TOPIC])]
    assert [cloud.labels.tolist() for cloud in stored] == [[1, 9], [0]]

    check = rerun("mcap", "check", str(path))
    assert check.returncode == 0, check.stdout + check.stderr
    convert = rerun("mcap", "convert", str(path), "-o", str(tmp_path / "walk.rrd"))
    assert convert.returncode == 0, convert.stderr
    printed = rerun("rrd", "print", "-vvv", "--transposed", "--entity", POINTS_TOPIC, str(tmp_path / "walk.rrd"))
    assert printed.returncode == 0, printed.stderr
    assert "Points3D:positions" in printed.stdout
    # Rerun packs each colour as 0xRRGGBBAA; the label field has no Points3D component and is not imported.
    colours = [[int(value) for value in row.split(",")] for row in COLOURS_ROW.findall(printed.stdout)]
    assert colours == [[0xFF0000FF, 0x0A141EFF], [0x0000FFFF]]
