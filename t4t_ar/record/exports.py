"""Exports of a recording: the wearer's view as PNG frames or an MP4 video, and the world map as PLY.

The wearer's view of a frame is the overlay the pipeline recorded; a recording without overlays (raw RGB-D from
`t4t-ar synth` or `record`) gets one drawn from its labels by a palette, and one without labels its colour.
"""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import cv2
import numpy as np

from t4t_ar.perception.fusion import PointCloud, VoxelMap, frame_cloud, write_ply
from t4t_ar.record.codec import decode_rgb
from t4t_ar.record.errors import RecordingError
from t4t_ar.record.points import decode_points
from t4t_ar.record.reader import RecordingReader
from t4t_ar.record.schema import OVERLAY_TOPIC, POINTS_TOPIC
from t4t_ar.render.overlay import OverlayRenderer

MP4_CODEC = "mp4v"
"""MPEG-4 Part 2, which the OpenCV wheels' FFmpeg writes without any codec installed on the system."""
DEFAULT_FPS = 30.0
MAP_STRIDE = 8
"""Every 8th pixel of a frame's depth joins the map when the recording has no point clouds."""


def wearer_views(reader: RecordingReader, renderer: OverlayRenderer) -> Iterator[np.ndarray]:
    """Per frame, in order, what the wearer saw (RGB uint8)."""
    overlays = reader.messages([OVERLAY_TOPIC])
    pending = next(overlays, None)
    for index, time_ns in enumerate(reader.frame_times):
        while pending is not None and pending[1] < time_ns:
            pending = next(overlays, None)
        if pending is not None and pending[1] == time_ns:
            yield _overlay(reader, pending[2])  # the recorded overlay: the frame itself need not be read
            continue
        frame = reader.frame(index)
        if frame.labels:
            yield renderer.render(frame.rgb, frame.labels, frame.depth)
        else:
            yield frame.rgb


def _overlay(reader: RecordingReader, message) -> np.ndarray:
    try:
        return decode_rgb(message, what="overlay")
    except RecordingError as error:
        raise RecordingError(f"{reader.path}: {error}") from None


def write_png_frames(pictures: Iterator[np.ndarray], folder: Path) -> int:
    """Writes frame_00000.png, frame_00001.png ... into `folder`; returns how many."""
    folder.mkdir(parents=True, exist_ok=True)
    count = 0
    for count, picture in enumerate(pictures, start=1):
        path = folder / f"frame_{count - 1:05d}.png"
        if not cv2.imwrite(str(path), cv2.cvtColor(picture, cv2.COLOR_RGB2BGR)):
            raise RecordingError(f"{path}: could not be written")
    return count


def write_mp4(pictures: Iterator[np.ndarray], path: Path, fps: float) -> int:
    """Writes the pictures as an MP4 video at `fps` (through a .partial file); returns the frame count."""
    partial = path.with_name(path.stem + ".partial.mp4")  # OpenCV picks the container by the extension
    writer = None
    count = 0
    try:
        for picture in pictures:
            if writer is None:
                height, width = picture.shape[:2]
                writer = cv2.VideoWriter(str(partial), cv2.VideoWriter_fourcc(*MP4_CODEC), fps, (width, height))
                if not writer.isOpened():
                    raise RecordingError(f"{path}: OpenCV could not open an MP4 writer")
            writer.write(cv2.cvtColor(picture, cv2.COLOR_RGB2BGR))
            count += 1
    finally:
        if writer is not None:
            writer.release()
    if count:
        partial.replace(path)
    return count


def frame_rate(reader: RecordingReader) -> float:
    """The recording's frames a second (30 when it has fewer than two frames)."""
    times = reader.frame_times
    if len(times) < 2:
        return DEFAULT_FPS
    duration = (times[-1] - times[0]) / 1e9
    return (len(reader) - 1) / duration if duration > 0 else DEFAULT_FPS


def world_map(reader: RecordingReader, renderer: OverlayRenderer, voxel_m: float = 0.05) -> PointCloud:
    """The majority-label voxel map of the recording's point clouds, or of its depth and poses without them."""
    world = VoxelMap(voxel_m)
    for _topic, _time, message in reader.messages([POINTS_TOPIC]):
        world.integrate(decode_points(message))
    if len(world) == 0:
        for frame in reader:
            if frame.pose is None:
                continue
            regions = renderer.regions(frame.labels) if frame.labels else None
            world.integrate(frame_cloud(frame.depth, frame.intrinsics, frame.pose.world_from_camera, frame.rgb,
                                        regions, renderer.tables.colour if regions is not None else None,
                                        stride=MAP_STRIDE))
    return world.cloud()


def export_ply(reader: RecordingReader, renderer: OverlayRenderer, path: Path) -> int:
    """Writes the world map as PLY; returns its voxel count (RecordingError when nothing could be mapped)."""
    cloud = world_map(reader, renderer)
    if len(cloud) == 0:
        raise RecordingError(f"{reader.path}: nothing to map (no point clouds, and no frame with a pose and depth)")
    write_ply(cloud, path)
    return len(cloud)
