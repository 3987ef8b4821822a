"""RecordingInfo: what a recording holds, for `t4t-ar info`."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

from t4t_ar.frames import CameraIntrinsics
from t4t_ar.record.codec import decode_calibration
from t4t_ar.record.errors import RecordingError
from t4t_ar.record.index import RecordingIndex
from t4t_ar.record.schema import is_audio, is_guidance, label_head


@dataclass(frozen=True)
class RecordingInfo:
    """Frames, duration, topics, camera, what is present, and what was lost if the file was damaged."""

    path: Path
    frames: int
    duration_s: float
    topics: dict[str, int]
    width: int | None
    height: int | None
    intrinsics: CameraIntrinsics | None
    labels: tuple[str, ...]
    has_labels: bool
    has_guidance: bool
    has_audio: bool
    recovered: bool
    lost: str | None
    metadata: dict[str, str]

    def as_dict(self) -> dict[str, Any]:
        """Plain values, for JSON."""
        return {
            "path": str(self.path), "frames": self.frames, "duration_s": self.duration_s, "topics": dict(self.topics),
            "width": self.width, "height": self.height,
            "intrinsics": None if self.intrinsics is None else self.intrinsics.as_dict(),
            "labels": list(self.labels), "has_guidance": self.has_guidance, "has_audio": self.has_audio,
            "recovered": self.recovered, "lost": self.lost, "metadata": dict(self.metadata),
        }


def describe(path: Path, index: RecordingIndex, frame_times: list[int], incomplete: int,
             calibration: Any) -> RecordingInfo:
    """The info of an indexed recording; `calibration` is its first CameraCalibration message, if any."""
    topics = index.topic_counts()
    labels = tuple(sorted(head for topic in topics if (head := label_head(topic)) is not None))
    intrinsics = _intrinsics(path, calibration)
    return RecordingInfo(
        path=path, frames=len(frame_times),
        duration_s=(frame_times[-1] - frame_times[0]) / 1e9 if frame_times else 0.0,
        topics=topics, width=None if intrinsics is None else intrinsics.width,
        height=None if intrinsics is None else intrinsics.height, intrinsics=intrinsics,
        labels=labels, has_labels=bool(labels),
        has_guidance=any(is_guidance(topic) for topic in topics), has_audio=any(is_audio(topic) for topic in topics),
        recovered=index.recovered, lost=_lost(index.lost, incomplete), metadata=dict(index.metadata),
    )


def _intrinsics(path: Path, calibration: Any) -> CameraIntrinsics | None:
    if calibration is None:
        return None
    try:
        return decode_calibration(calibration)
    except RecordingError as error:
        raise RecordingError(f"{path}: {error}") from None


def _lost(lost: str | None, incomplete: int) -> str | None:
    if not incomplete:
        return lost
    skipped = f"{incomplete} colour image{'s' if incomplete > 1 else ''} without depth, not counted as frames"
    return skipped if lost is None else f"{lost}; {skipped}"
