"""The index of an intact recording, from its footer, summary and per-chunk message indexes."""

from __future__ import annotations

import struct
import zlib
from typing import BinaryIO

from mcap.opcode import Opcode
from mcap.reader import SeekingReader
from mcap.records import ChunkIndex, Footer, Message, MessageIndex

from t4t_ar.record.index import Block, RecordingIndex
from t4t_ar.record.records import MAGIC, PREFIX_SIZE, DamagedRecord, read_block_records, read_message_indexes
from t4t_ar.record.schema import METADATA_NAME

FOOTER_SIZE = PREFIX_SIZE + 8 + 8 + 4


class NoSummary(Exception):
    """The file has no usable summary (missing, cut off or damaged); the message says which."""


def index_from_summary(stream: BinaryIO, size: int) -> RecordingIndex:
    """The index of a file whose footer and summary are intact; NoSummary otherwise."""
    footer = _footer(stream, size)
    _check_summary_crc(stream, size, footer)
    try:
        stream.seek(0)
        reader = SeekingReader(stream)
        summary = reader.get_summary()
        metadata = [record for record in reader.iter_metadata() if record.name == METADATA_NAME]
    except Exception as error:  # any parse failure of the summary means it cannot be trusted
        raise NoSummary(f"its summary is unreadable: {error or type(error).__name__}") from None
    if summary is None:
        raise NoSummary("it has no summary")
    if not summary.chunk_indexes and (summary.statistics is None or summary.statistics.message_count):
        raise NoSummary("its summary has no chunk index")
    blocks = [_block(stream, index, footer.summary_start) for index in summary.chunk_indexes]
    return RecordingIndex(schemas=dict(summary.schemas), channels=dict(summary.channels), blocks=blocks,
                          metadata=dict(metadata[0].metadata) if metadata else {})


def _footer(stream: BinaryIO, size: int) -> Footer:
    if size < len(MAGIC) * 2 + FOOTER_SIZE:
        raise NoSummary("it is too short to hold a footer")
    stream.seek(size - len(MAGIC) - FOOTER_SIZE)
    tail = stream.read(FOOTER_SIZE + len(MAGIC))
    if tail[-len(MAGIC):] != MAGIC:
        raise NoSummary("it has no footer, so the writer did not finish")
    opcode, length, summary_start, summary_offset_start, summary_crc = struct.unpack("<BQQQI", tail[:FOOTER_SIZE])
    if opcode != Opcode.FOOTER or length != FOOTER_SIZE - PREFIX_SIZE:
        raise NoSummary("its footer is damaged")
    if summary_start == 0:
        raise NoSummary("it has no summary")
    if not len(MAGIC) <= summary_start <= size - len(MAGIC) - FOOTER_SIZE:
        raise NoSummary("its footer points outside the file")
    return Footer(summary_start=summary_start, summary_offset_start=summary_offset_start, summary_crc=summary_crc)


def _check_summary_crc(stream: BinaryIO, size: int, footer: Footer) -> None:
    if footer.summary_crc == 0:
        return
    stream.seek(footer.summary_start)
    # The CRC covers the summary and the footer up to (not including) the CRC field itself.
    covered = stream.read(size - len(MAGIC) - 4 - footer.summary_start)
    if zlib.crc32(covered) != footer.summary_crc:
        raise NoSummary("its summary fails its CRC")


def _block(stream: BinaryIO, index: ChunkIndex, data_end: int) -> Block:
    if not len(MAGIC) <= index.chunk_start_offset < index.chunk_start_offset + index.chunk_length <= data_end:
        raise NoSummary(f"a chunk index points outside the data section, at offset {index.chunk_start_offset}")
    try:
        return Block(index.chunk_start_offset, index.chunk_length, True, _chunk_times(stream, index, data_end))
    except DamagedRecord as error:
        raise NoSummary(f"its message indexes are damaged: {error}") from None


def _chunk_times(stream: BinaryIO, index: ChunkIndex, data_end: int) -> dict[int, tuple[int, ...]]:
    """Log times by channel, from the chunk's message indexes, or from the chunk itself when it has none."""
    if index.message_index_length and index.message_index_offsets:
        start = min(index.message_index_offsets.values())
        indexes: list[MessageIndex] = read_message_indexes(stream, start, index.message_index_length)
        return {record.channel_id: tuple(t for t, _ in record.records) for record in indexes}
    times: dict[int, list[int]] = {}
    for record in read_block_records(stream, index.chunk_start_offset, True, data_end):
        if isinstance(record, Message):
            times.setdefault(record.channel_id, []).append(record.log_time)
    return {channel_id: tuple(found) for channel_id, found in times.items()}
