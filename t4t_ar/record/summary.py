"""The index of an intact recording, from its footer, summary and per-chunk message indexes.

The summary is read record by record within its own bytes, and every offset and length in it is checked against
the file before it is used to seek or read, so a damaged or hostile summary means a scan, never a huge allocation.
"""

from __future__ import annotations

import struct
import zlib
from dataclasses import dataclass, field
from typing import BinaryIO

from mcap.opcode import Opcode
from mcap.records import Channel, ChunkIndex, Footer, Message, MessageIndex, Metadata, MetadataIndex, Schema, Statistics

from t4t_ar.record.index import Block, RecordingIndex
from t4t_ar.record.records import (
    CAP_TEXT,
    MAGIC,
    MAX_CHUNK_BYTES,
    PREFIX_SIZE,
    DamagedRecord,
    describe_bytes,
    parse,
    read_block_records,
    read_body,
    read_message_indexes,
    read_prefix,
)
from t4t_ar.record.schema import METADATA_NAME

FOOTER_SIZE = PREFIX_SIZE + 8 + 8 + 4
_SUMMARY_RECORDS = {Opcode.SCHEMA, Opcode.CHANNEL, Opcode.CHUNK_INDEX, Opcode.STATISTICS, Opcode.METADATA_INDEX}


class NoSummary(Exception):
    """The file has no usable summary (missing, cut off or damaged); the message says which."""


@dataclass
class _Summary:
    """The records of a summary section that the index is made of."""

    schemas: dict[int, Schema] = field(default_factory=dict)
    channels: dict[int, Channel] = field(default_factory=dict)
    chunk_indexes: list[ChunkIndex] = field(default_factory=list)
    metadata_indexes: list[MetadataIndex] = field(default_factory=list)
    statistics: Statistics | None = None


def index_from_summary(stream: BinaryIO, size: int) -> RecordingIndex:
    """The index of a file whose footer and summary are intact; NoSummary otherwise."""
    footer = _footer(stream, size)
    summary_end = size - len(MAGIC) - FOOTER_SIZE
    if summary_end - footer.summary_start > MAX_CHUNK_BYTES:
        raise NoSummary(f"its summary of {describe_bytes(summary_end - footer.summary_start)} is more than the "
                        f"{CAP_TEXT} a summary may hold")
    _check_summary_crc(stream, size, footer)
    try:
        summary = _read_summary(stream, footer.summary_start, summary_end)
        metadata = _metadata(stream, summary.metadata_indexes, footer.summary_start)
    except DamagedRecord as error:
        raise NoSummary(f"its summary is unreadable: {error}") from None
    if not summary.chunk_indexes and (summary.statistics is None or summary.statistics.message_count):
        raise NoSummary("its summary has no chunk index")
    blocks = [_block(stream, index, footer.summary_start) for index in summary.chunk_indexes]
    return RecordingIndex(schemas=summary.schemas, channels=summary.channels, blocks=blocks, metadata=metadata)


def _read_summary(stream: BinaryIO, start: int, end: int) -> _Summary:
    """The schemas, channels, chunk indexes, metadata indexes and statistics between `start` and `end`."""
    summary, offset = _Summary(), start
    while offset < end:
        opcode, length = read_prefix(stream, offset, end)
        if opcode in _SUMMARY_RECORDS:
            record = parse(opcode, stream.read(length), offset)
            if isinstance(record, Schema):
                summary.schemas[record.id] = record
            elif isinstance(record, Channel):
                summary.channels[record.id] = record
            elif isinstance(record, ChunkIndex):
                summary.chunk_indexes.append(record)
            elif isinstance(record, MetadataIndex):
                summary.metadata_indexes.append(record)
            elif isinstance(record, Statistics):
                summary.statistics = record
        offset += PREFIX_SIZE + length
    return summary


def _metadata(stream: BinaryIO, indexes: list[MetadataIndex], data_end: int) -> dict[str, str]:
    """The t4t_ar metadata record's key-value pairs, from where its index says it is in the data section."""
    for index in indexes:
        if index.name != METADATA_NAME:
            continue
        if not len(MAGIC) <= index.offset < data_end:
            raise DamagedRecord(f"a metadata index points outside the data section, at offset {index.offset}")
        opcode, body = read_body(stream, index.offset, data_end, Opcode.METADATA)
        record = parse(opcode, body, index.offset)
        if isinstance(record, Metadata) and record.name == METADATA_NAME:
            return dict(record.metadata)
    return {}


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
    if index.uncompressed_size > MAX_CHUNK_BYTES:
        raise NoSummary(f"a chunk index declares {describe_bytes(index.uncompressed_size)} uncompressed for the chunk "
                        f"at offset {index.chunk_start_offset}")
    try:
        return Block(index.chunk_start_offset, index.chunk_length, True, _chunk_times(stream, index, data_end))
    except DamagedRecord as error:
        raise NoSummary(f"its message indexes are damaged: {error}") from None


def _chunk_times(stream: BinaryIO, index: ChunkIndex, data_end: int) -> dict[int, tuple[int, ...]]:
    """Log times by channel, from the chunk's message indexes, or from the chunk itself when it has none."""
    if index.message_index_length and index.message_index_offsets:
        start = min(index.message_index_offsets.values())
        indexes: list[MessageIndex] = read_message_indexes(stream, start, index.message_index_length, data_end)
        _check_message_indexes(indexes, index)
        return {record.channel_id: tuple(t for t, _ in record.records) for record in indexes}
    times: dict[int, list[int]] = {}
    for record in read_block_records(stream, index.chunk_start_offset, True, data_end):
        if isinstance(record, Message):
            times.setdefault(record.channel_id, []).append(record.log_time)
    return {channel_id: tuple(found) for channel_id, found in times.items()}


def _check_message_indexes(indexes: list[MessageIndex], index: ChunkIndex) -> None:
    """DamagedRecord unless the message indexes name the chunk's channels, once each, with times inside the chunk's
    and offsets inside its records: a flipped bit there would misplace a frame that is intact."""
    where = f"the message indexes of the chunk at offset {index.chunk_start_offset}"
    channels = [record.channel_id for record in indexes]
    if sorted(channels) != sorted(index.message_index_offsets):
        raise DamagedRecord(f"{where} do not name the channels its chunk index does")
    for record in indexes:
        for time_ns, offset in record.records:
            if not index.message_start_time <= time_ns <= index.message_end_time:
                raise DamagedRecord(f"{where} place a message outside the chunk's times")
            if offset >= index.uncompressed_size:
                raise DamagedRecord(f"{where} place a message past the chunk's end")
