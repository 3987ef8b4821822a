"""Sources of RGB-D frames, chosen by one string: a folder, an .mcap file, synthetic:SCENE or realsense."""

from __future__ import annotations

from collections.abc import Iterator
from itertools import islice
from pathlib import Path

from t4t_ar.frames import RGBDFrame
from t4t_ar.sources.base import FrameSource, SourceError

SYNTHETIC_PREFIX = "synthetic:"
SOURCE_HELP = "a folder (TUM RGB-D or color/ + depth/), a recording .mcap, synthetic:SCENE, or realsense"


class LimitedSource(FrameSource):
    """The first `frames` frames of another source."""

    def __init__(self, source: FrameSource, frames: int) -> None:
        self.source, self.frames = source, frames

    @property
    def description(self) -> str:
        return f"{self.source.description}, first {self.frames} frames"

    @property
    def length(self) -> int:
        known = self.source.length
        return self.frames if known is None else min(known, self.frames)

    def frame_times(self) -> list[int] | None:
        times = self.source.frame_times()
        return None if times is None else times[: self.frames]

    def read(self, index: int) -> RGBDFrame:
        """Frame `index` of the source (within the first `frames`)."""
        if not 0 <= index < self.length:
            raise IndexError(f"frame {index} is outside the first {self.length}")
        return self.source.read(index)

    def __iter__(self) -> Iterator[RGBDFrame]:
        return islice(iter(self.source), self.frames)

    def close(self) -> None:
        self.source.close()


def open_source(
    spec: str,
    *,
    frames: int | None = None,
    seed: int = 0,
    depth_scale: float | None = None,
    glass_depth: str = "through",
    size: tuple[int, int] = (640, 480),
) -> FrameSource:
    """The source named by `spec`; `frames` is the length of a synthetic walk and a maximum for the others.

    `seed`, `glass_depth` and `size` (width, height) apply to synthetic scenes, `depth_scale` to folders.
    """
    if frames is not None and frames < 1:
        raise SourceError(f"--frames {frames} must be at least 1")
    if spec.startswith(SYNTHETIC_PREFIX):
        from t4t_ar.sources.synthetic import SyntheticSource

        return SyntheticSource(spec[len(SYNTHETIC_PREFIX):], frames=frames or 90, seed=seed, glass_depth=glass_depth,
                               width=size[0], height=size[1])
    source = _open_other(spec, depth_scale)
    return source if frames is None else LimitedSource(source, frames)


def _open_other(spec: str, depth_scale: float | None) -> FrameSource:
    if spec == "realsense":
        from t4t_ar.sources.realsense import RealSenseSource

        return RealSenseSource()
    path = Path(spec)
    if path.suffix.lower() == ".mcap":
        if not path.is_file():
            raise SourceError(f"{path}: no such recording")
        from t4t_ar.sources.recording import RecordingSource

        return RecordingSource(path)
    if path.is_dir():
        from t4t_ar.sources.folder import FolderSource

        return FolderSource(path, depth_scale)
    if path.exists():
        raise SourceError(f"{path}: not a source; expected {SOURCE_HELP}")
    raise SourceError(f"{spec}: no such file or folder; a source is {SOURCE_HELP}")


__all__ = ["FrameSource", "SourceError", "open_source", "SOURCE_HELP", "LimitedSource"]
