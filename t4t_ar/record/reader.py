"""RecordingReader: frames and messages of a recording, by seeking on its indexes or, when damaged, by a scan."""

from __future__ import annotations

import bisect
import os
from collections import OrderedDict
from collections.abc import Callable, Iterable, Iterator
from pathlib import Path
from types import TracebackType
from typing import Any, BinaryIO

from mcap.records import Message
from mcap_protobuf.decoder import DecoderFactory

from t4t_ar.frames import RGBDFrame
from t4t_ar.record.codec import decode_frame
from t4t_ar.record.errors import RecordingError
from t4t_ar.record.index import Block, RecordingIndex
from t4t_ar.record.info import RecordingInfo, describe
from t4t_ar.record.records import MAGIC, MAX_CHUNK_BYTES, DamagedRecord, read_block_records
from t4t_ar.record.scan import UnreadableHeader, scan
from t4t_ar.record.schema import CALIBRATION_TOPIC, DEPTH_TOPIC, FRAME_TOPICS, RGB_TOPIC
from t4t_ar.record.summary import NoSummary, index_from_summary

_FRAME_TOPIC_NAMES = {topic.name for topic in FRAME_TOPICS}
_CACHED_BLOCKS = 4
_CACHED_BYTES = MAX_CHUNK_BYTES
"""The cache keeps at most 4 blocks and, beyond the newest, at most this many bytes of messages."""


class RecordingReader:
    """Reads a recording: `len`, `frame(k)` by seeking, iteration, `messages()`, `info()`; a context manager."""

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        self._file: BinaryIO = open(self.path, "rb")
        try:
            self._size = os.fstat(self._file.fileno()).st_size
            self._index = open_index(self._file, self._size, self.path)
        except BaseException:
            self._file.close()
            raise
        self._decoders: dict[int, Callable[[bytes], Any]] = {}
        self._cache: OrderedDict[int, list[Message]] = OrderedDict()
        self._cache_bytes: dict[int, int] = {}
        self._at_time = self._index.blocks_by_time(_FRAME_TOPIC_NAMES)
        depth_times = set(self._index.times(DEPTH_TOPIC))
        rgb_times = sorted(set(self._index.times(RGB_TOPIC)))
        self._frame_times = [t for t in rgb_times if t in depth_times]
        self._incomplete = len(rgb_times) - len(self._frame_times)
        self._calibration_times = sorted(set(self._index.times(CALIBRATION_TOPIC)))

    @property
    def recovered(self) -> bool:
        """True when the summary or footer was missing or damaged and the file was read by scanning."""
        return self._index.recovered

    def __len__(self) -> int:
        return len(self._frame_times)

    @property
    def frame_times(self) -> list[int]:
        """Each frame's time in nanoseconds, first to last, known from the indexes without reading a frame."""
        return list(self._frame_times)

    def frame(self, k: int) -> RGBDFrame:
        """Frame `k` (negative counts from the end), read from its own chunk without reading from the start."""
        if not -len(self) <= k < len(self):
            raise IndexError(f"{self.path}: frame {k} is out of range; the recording has {len(self)} frames")
        t = self._frame_times[k]
        messages = self._messages_at(t)
        if RGB_TOPIC not in messages or DEPTH_TOPIC not in messages:
            raise RecordingError(f"{self.path}: frame {k} is not where the indexes say (at {t} ns); they are damaged")
        calibration = messages.get(CALIBRATION_TOPIC) or self._calibration_before(t)
        if calibration is None:
            raise RecordingError(f"{self.path}: frame {k} has no camera calibration before it")
        try:
            return decode_frame(messages, calibration, t)
        except RecordingError as error:
            raise RecordingError(f"{self.path}: frame {k}: {error}") from None

    def __iter__(self) -> Iterator[RGBDFrame]:
        for k in range(len(self)):
            yield self.frame(k)

    def messages(self, topics: Iterable[str] | None = None) -> Iterator[tuple[str, int, Any]]:
        """(topic, log_time_ns, decoded protobuf message) of every message on `topics` (None: all), in time order."""
        wanted = None if topics is None else set(topics)
        for block in sorted(self._index.blocks, key=lambda b: (b.start_ns, b.offset)):
            for message in sorted(self._records(block), key=lambda m: m.log_time):
                topic = self._index.channels[message.channel_id].topic
                if wanted is None or topic in wanted:
                    yield topic, message.log_time, self._decode(message)

    def info(self) -> RecordingInfo:
        """What the recording holds, and what was lost if it was damaged."""
        first = self._calibration_before(self._calibration_times[0]) if self._calibration_times else None
        return describe(self.path, self._index, self._frame_times, self._incomplete, first)

    def close(self) -> None:
        """Closes the file."""
        self._file.close()

    def __enter__(self) -> RecordingReader:
        return self

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 traceback: TracebackType | None) -> None:
        self.close()

    def _messages_at(self, t: int) -> dict[str, Any]:
        """Decoded frame-topic messages logged at `t`, by topic."""
        found: dict[str, Any] = {}
        for block in self._at_time.get(t, ()):
            for message in self._records(block):
                topic = self._index.channels[message.channel_id].topic
                if message.log_time == t and topic in _FRAME_TOPIC_NAMES:
                    found[topic] = self._decode(message)
        return found

    def _calibration_before(self, t: int) -> Any:
        """The last calibration at or before `t`, else the first after it (a frame keeps the camera it had)."""
        if not self._calibration_times:
            return None
        at = bisect.bisect_right(self._calibration_times, t) - 1
        return self._messages_at(self._calibration_times[max(at, 0)]).get(CALIBRATION_TOPIC)

    def _records(self, block: Block) -> list[Message]:
        """The messages of a block, from a small cache, since a frame and its neighbours share blocks."""
        if block.offset in self._cache:
            self._cache.move_to_end(block.offset)
            return self._cache[block.offset]
        try:
            records = read_block_records(self._file, block.offset, block.is_chunk, self._size)
        except DamagedRecord as error:
            raise RecordingError(f"{self.path}: {error}") from None
        messages = [r for r in records if isinstance(r, Message) and r.channel_id in self._index.channels]
        self._cache[block.offset] = messages
        self._cache_bytes[block.offset] = sum(len(message.data) for message in messages)
        while len(self._cache) > 1 and (len(self._cache) > _CACHED_BLOCKS
                                        or sum(self._cache_bytes.values()) > _CACHED_BYTES):
            oldest, _ = self._cache.popitem(last=False)
            del self._cache_bytes[oldest]
        return messages

    def _decode(self, message: Message) -> Any:
        decoder = self._decoders.get(message.channel_id)
        if decoder is None:
            decoder = self._decoder(message.channel_id)
        try:
            return decoder(message.data)
        except Exception as error:  # protobuf raises DecodeError and others for a damaged message
            topic = self._index.channels[message.channel_id].topic
            raise RecordingError(f"{self.path}: a message on {topic} does not decode ({error})") from None

    def _decoder(self, channel_id: int) -> Callable[[bytes], Any]:
        channel = self._index.channels[channel_id]
        schema = self._index.schemas.get(channel.schema_id)
        try:
            decoder = DecoderFactory().decoder_for(channel.message_encoding, schema)
        except Exception as error:  # a damaged schema fails inside protobuf's descriptor pool
            raise RecordingError(f"{self.path}: the schema of {channel.topic} is unreadable ({error})") from None
        if decoder is None:
            raise RecordingError(f"{self.path}: {channel.topic} is not protobuf with a schema, so it cannot be decoded")
        self._decoders[channel_id] = decoder
        return decoder


def open_index(stream: BinaryIO, size: int, path: Path) -> RecordingIndex:
    """The index of a recording: from its summary when intact, else by scanning; RecordingError when not MCAP."""
    if size == 0:
        raise RecordingError(f"{path}: the file is empty, not an MCAP recording")
    stream.seek(0)
    if stream.read(len(MAGIC)) != MAGIC:
        raise RecordingError(f"{path}: not an MCAP recording (it does not start with the MCAP magic bytes)")
    try:
        return index_from_summary(stream, size)
    except NoSummary as why:
        try:
            return scan(stream, size, str(why))
        except UnreadableHeader as error:
            raise RecordingError(f"{path}: damaged beyond recovery: its header is unreadable ({error})") from None


def read_info(path: str | Path) -> RecordingInfo:
    """What the recording at `path` holds; RecordingError when it is not a readable MCAP file."""
    with RecordingReader(path) as reader:
        return reader.info()
