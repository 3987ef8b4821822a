"""Exports of a recording: the wearer's view as PNG frames or an MP4 video, and the world map as PLY.

The wearer's view of a frame is the overlay the pipeline recorded; a recording without overlays (raw RGB-D from
`t4t-ar synth` or `record`) gets one drawn from its labels by a palette, and one without labels its colour.
"""

from __future__ import annotations

import os
import shutil
from collections.abc import Iterator
from pathlib import Path

import cv2
import numpy as np

from t4t_ar.outputs import FRAME_NAME, own_frames, replaced_when_done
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
FRAMES_STAGING = ".t4t-ar-frames.partial"
"""The folder, inside the frames folder, where new frames wait until all of them are written."""


def wearer_views(reader: RecordingReader, renderer: OverlayRenderer) -> Iterator[np.ndarray]:
    """Per frame, in order, what the wearer saw (RGB uint8)."""
    overlays = reader.messages([OVERLAY_TOPIC])
    pending = next(overlays, None)
    for index, time_ns in enumerate(reader.frame_times):
        while pending is not None and pending[1] < time_ns:
            pending = next(overlays, None)
        if pending is not None and pending[1] == time_ns:
            picture = _overlay(reader, pending[2], time_ns)  # the recorded overlay: the frame need not be read
            if picture is not None:
                yield picture
            continue
        try:
            frame = reader.frame(index)
        except RecordingError:  # a damaged frame is skipped; the reader lists it in `damaged`
            continue
        if frame.labels:
            yield renderer.render(frame.rgb, frame.labels, frame.depth)
        else:
            yield frame.rgb


def _overlay(reader: RecordingReader, message, time_ns: int) -> np.ndarray | None:
    """The recorded overlay; None when it does not decode (its frame is then listed as damaged)."""
    try:
        return decode_rgb(message, what="overlay")
    except RecordingError as error:
        reader.mark_damaged(time_ns, str(error))
        return None


def write_png_frames(pictures: Iterator[np.ndarray], folder: Path) -> int:
    """Writes frame_00000.png, frame_00001.png ... into `folder`, in place of the frames an earlier export left
    there (no other file is touched), once all are written; returns how many."""
    created = not folder.exists()
    folder.mkdir(parents=True, exist_ok=True)
    staging = folder / FRAMES_STAGING
    shutil.rmtree(staging, ignore_errors=True)  # a leftover of an export that was killed
    staging.mkdir()
    try:
        count = _write_pngs(pictures, staging)
        for old in own_frames(folder):
            old.unlink()
        for index in range(count):
            os.replace(staging / FRAME_NAME.format(index), folder / FRAME_NAME.format(index))
    except BaseException:
        shutil.rmtree(staging, ignore_errors=True)
        if created and not any(folder.iterdir()):
            folder.rmdir()
        raise
    staging.rmdir()
    return count


def _write_pngs(pictures: Iterator[np.ndarray], folder: Path) -> int:
    count = 0
    for count, picture in enumerate(pictures, start=1):
        path = folder / FRAME_NAME.format(count - 1)
        if not cv2.imwrite(str(path), cv2.cvtColor(picture, cv2.COLOR_RGB2BGR)):
            raise RecordingError(f"{path}: could not be written")
    return count


def write_mp4(pictures: Iterator[np.ndarray], path: Path, fps: float) -> int:
    """Writes the pictures as an MP4 video at `fps` (under a temporary name until done); returns the frame count."""
    with replaced_when_done(path) as partial:  # which keeps .mp4 at the end: OpenCV picks the container by it
        count = _write_video(pictures, partial, fps)
        if count == 0:
            raise RecordingError(f"{path}: no frames to write")
    return count


def _write_video(pictures: Iterator[np.ndarray], path: Path, fps: float) -> int:
    writer = None
    count = 0
    try:
        for picture in pictures:
            if writer is None:
                height, width = picture.shape[:2]
                writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*MP4_CODEC), fps, (width, height))
                if not writer.isOpened():
                    raise RecordingError(f"{path}: OpenCV could not open an MP4 writer")
            writer.write(cv2.cvtColor(picture, cv2.COLOR_RGB2BGR))
            count += 1
    finally:
        if writer is not None:
            writer.release()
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
    for _topic, time_ns, message in reader.messages([POINTS_TOPIC]):
        try:
            world.integrate(decode_points(message))
        except RecordingError as error:  # a malformed cloud costs its frame only
            reader.mark_damaged(time_ns, str(error))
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
