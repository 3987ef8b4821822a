"""FrameSource: what every source of RGB-D frames is, and the error a bad source gives."""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Iterator

from t4t_ar.errors import UserError
from t4t_ar.frames import RGBDFrame


class SourceError(UserError, ValueError):
    """A source cannot be opened or read; the message names the file and the problem."""


class FrameSource(ABC):
    """An iterable of RGBDFrames, in time order, with a length when it is known."""

    @property
    @abstractmethod
    def description(self) -> str:
        """A short human-readable name of where the frames come from."""

    @property
    def length(self) -> int | None:
        """The number of frames, or None for a live source."""
        return None

    def frame_times(self) -> list[int] | None:
        """Every frame's timestamp_ns, known without reading the frames, for sources that `read` any frame by its
        index (recordings, folders, synthetic scenes); None for a live source."""
        return None

    @abstractmethod
    def __iter__(self) -> Iterator[RGBDFrame]:
        """The frames, first to last."""

    def close(self) -> None:
        """Releases files or devices; iterating again after it is not supported."""

    def __enter__(self) -> FrameSource:
        return self

    def __exit__(self, *exc_info: object) -> None:
        self.close()
