"""Replay of this project's MCAP recordings as a frame source."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

from t4t_ar.frames import RGBDFrame
from t4t_ar.record import RecordingError, RecordingReader
from t4t_ar.sources.base import FrameSource, SourceError


class RecordingSource(FrameSource):
    """The frames of a t4t-ar recording, in order; a damaged file yields what could be recovered."""

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        try:
            self._reader = RecordingReader(self.path)
        except RecordingError as error:
            raise SourceError(str(error)) from None
        if len(self._reader) == 0:
            self._reader.close()
            raise SourceError(f"{self.path}: the recording holds no camera frames")

    @property
    def description(self) -> str:
        recovered = ", recovered from a damaged file" if self._reader.recovered else ""
        return f"{self.path} ({len(self._reader)} frames{recovered})"

    @property
    def length(self) -> int:
        return len(self._reader)

    @property
    def recovered(self) -> bool:
        """True when the file was damaged and read by scanning."""
        return self._reader.recovered

    def __iter__(self) -> Iterator[RGBDFrame]:
        return iter(self._reader)

    def close(self) -> None:
        self._reader.close()
