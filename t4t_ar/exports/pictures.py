"""Exports of what the wearer saw: the overlay of each frame as PNG frames or an H.264 MP4 video.

The wearer's view of a frame is the overlay the pipeline recorded; a recording without overlays (raw RGB-D from
`t4t-ar synth` or `record`) gets one drawn from its labels by a palette, and one without labels its colour.
"""

from __future__ import annotations

import os
import shutil
from collections.abc import Iterator
from fractions import Fraction
from pathlib import Path
from typing import Final

import cv2
import numpy as np

from t4t_ar.outputs import FRAME_NAME, own_frames, replaced_when_done
from t4t_ar.record.codec import decode_rgb
from t4t_ar.record.errors import RecordingError
from t4t_ar.record.reader import RecordingReader
from t4t_ar.record.schema import OVERLAY_TOPIC
from t4t_ar.render.overlay import OverlayRenderer

MP4_CODEC: Final = "libx264"
"""H.264 (yuv420p), what browsers play, by the x264 that PyAV's wheels bundle: nothing to install on the system."""
DEFAULT_FPS = 30.0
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
    """Writes the pictures as an H.264 MP4 at `fps` (under a temporary name until done); returns the frame count."""
    with replaced_when_done(path) as partial:
        count = _write_video(pictures, partial, fps)
        if count == 0:
            raise RecordingError(f"{path}: no frames to write")
    return count


def _write_video(pictures: Iterator[np.ndarray], path: Path, fps: float) -> int:
    import av  # here, not above: only this export needs FFmpeg

    # A frame rate the MP4's time base can hold exactly (29.97 as 30000/1001), never 0 for a very slow recording.
    rate = max(Fraction(fps).limit_denominator(1001), Fraction(1, 1001))
    count = 0
    # +faststart moves the index before the frames, so that a browser starts playing before the whole file has come.
    with av.open(str(path), "w", format="mp4", options={"movflags": "+faststart"}) as container:
        stream = None
        for picture in pictures:
            picture = _even_sides(picture)
            if stream is None:
                stream = container.add_stream(MP4_CODEC, rate=rate)
                stream.height, stream.width = picture.shape[:2]
                stream.pix_fmt = "yuv420p"
                # FFmpeg's AVCOL_SPC_SMPTE170M and AVCOL_RANGE_MPEG: BT.601 colours in the limited (TV) range, which
                # OpenCV's conversion below writes, and players would otherwise guess (as BT.709 for HD, some do)
                stream.codec_context.colorspace = 6
                stream.codec_context.color_range = 1
            # OpenCV, not FFmpeg's swscale: it averages each 2x2 block's colour, which keeps the overlay's fine
            # hatching far better (about a third less error on the high-contrast palette).
            planes: np.ndarray = cv2.cvtColor(picture, cv2.COLOR_RGB2YUV_I420)
            frame = av.VideoFrame.from_ndarray(planes, format="yuv420p")
            frame.pts = count
            container.mux(stream.encode(frame))
            count += 1
        if stream is not None:
            container.mux(stream.encode())  # what the encoder still holds back for its look-ahead
    return count


def _even_sides(picture: np.ndarray) -> np.ndarray:
    """The picture with even sides, as yuv420p needs: an odd side gets a copy of its last row or column."""
    # Padded, not cropped: every pixel the wearer saw stays in the video, and the copy shows no seam.
    height, width = picture.shape[:2]
    return np.pad(picture, ((0, height % 2), (0, width % 2), (0, 0)), mode="edge")


def frame_rate(reader: RecordingReader) -> float:
    """The recording's frames a second (30 when it has fewer than two frames)."""
    times = reader.frame_times
    if len(times) < 2:
        return DEFAULT_FPS
    duration = (times[-1] - times[0]) / 1e9
    return (len(reader) - 1) / duration if duration > 0 else DEFAULT_FPS
