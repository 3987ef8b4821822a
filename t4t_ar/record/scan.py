"""Recovery: index a recording without a usable summary by reading its data section record by record.

Damage does not end a scan. After a record that is cut off or does not decode, reading resumes at the next chunk
whose own fields check out (a compression name, a records length that fits, and a CRC that passes unless the
length also matches the record's), or at the data end record, so that one damaged chunk costs only its frames.
A length that cannot be checked is not trusted past the next failure: the search starts again where it began.
"""

from __future__ import annotations

import dataclasses
import re
import struct
from dataclasses import dataclass, field
from typing import BinaryIO, NamedTuple

from mcap.opcode import Opcode
from mcap.records import Channel, Chunk, McapRecord, Message, Metadata, Schema

from t4t_ar.record.index import Block, RecordingIndex
from t4t_ar.record.records import (
    CHUNK_HEAD,
    FIRST_USER_OPCODE,
    MAGIC,
    MAX_CHUNK_BYTES,
    PREFIX_SIZE,
    DamagedRecord,
    check_length,
    chunk_extent,
    chunk_records,
    describe_bytes,
    opcode_name,
    parse,
    parse_counted,
    read_prefix,
)
from t4t_ar.record.schema import METADATA_NAME

_WINDOW = 1 << 20
"""Bytes searched at a time for the next chunk."""
_CANDIDATE = re.compile(rb"(?=\x06[\s\S]{36}(?:\x04\x00\x00\x00zstd|\x03\x00\x00\x00lz4|\x00\x00\x00\x00)"
                        rb"|\x0f\x04\x00{7})")
"""Where a chunk (its opcode, then a compression name where a chunk has one) or a data end record may start."""
_DATA_END_PREFIX = struct.pack("<BQ", Opcode.DATA_END, 4)
_SUMMARY_OPCODES = {Opcode.SCHEMA, Opcode.CHANNEL, Opcode.CHUNK_INDEX, Opcode.ATTACHMENT_INDEX,
                    Opcode.METADATA_INDEX, Opcode.STATISTICS, Opcode.SUMMARY_OFFSET, Opcode.FOOTER}


class UnreadableHeader(Exception):
    """The file starts with the MCAP magic but neither a readable header record nor any chunk follows."""


@dataclass
class _Scan:
    """What a scan has found so far."""

    schemas: dict[int, Schema] = field(default_factory=dict)
    channels: dict[int, Channel] = field(default_factory=dict)
    blocks: list[Block] = field(default_factory=list)
    metadata: dict[str, str] = field(default_factory=dict)
    damage: list[str] = field(default_factory=list)
    chunks_seen: set[tuple[int, int, int, int]] = field(default_factory=set)
    offsets: set[int] = field(default_factory=set)

    def add(self, block: Block, damage: str | None = None) -> None:
        """Keeps a block (and its damage) once, though a search after damage may read it again."""
        if block.offset not in self.offsets:
            self.offsets.add(block.offset)
            self.blocks.append(block)
            if damage is not None:
                self.damage.append(damage)


class _Found(NamedTuple):
    """A chunk record where one was looked for: its body length, and its records or why they are unreadable."""

    chunk: Chunk
    body_length: int
    records: list[McapRecord] | None
    damage: str | None


def scan(stream: BinaryIO, size: int, why: str) -> RecordingIndex:
    """Indexes every readable record, skipping damaged ones; `why` tells why there was no summary."""
    found = _Scan()
    offset, anchor, header_damage = _after_header(found, stream, size)
    ended = False
    while offset is not None and offset < size:
        try:
            opcode, end, checked = _read_record(found, stream, offset, size)
        except DamagedRecord as error:
            resume = _skip_damage(found, stream, anchor, offset, size, str(error))
            if resume is None:
                break
            offset = anchor = resume
            continue
        if opcode in (Opcode.DATA_END, Opcode.FOOTER):
            ended = True
            if opcode == Opcode.DATA_END:
                _salvage_summary(found, stream, end, size)
            resume = _resync(stream, end, size)  # a copy of the file's end may lie inside its data
            if resume is None:
                break
            offset = anchor = resume
            continue
        anchor = end if checked else anchor
        offset = end
    if header_damage is not None and not any(set(block.times) & set(found.channels) for block in found.blocks):
        raise UnreadableHeader(header_damage)
    return RecordingIndex(schemas=found.schemas, channels=found.channels, blocks=_placed(found.blocks),
                          metadata=found.metadata, recovered=True, lost=_lost(found, why, ended))


def _after_header(found: _Scan, stream: BinaryIO, size: int) -> tuple[int | None, int, str | None]:
    """Where records start after the header, where a search would start again, and the header's damage if any."""
    offset = len(MAGIC)
    try:
        opcode, length = read_prefix(stream, offset, size)
        if opcode != Opcode.HEADER:
            raise DamagedRecord(f"a {opcode_name(opcode)} where the header should be")
        check_length(opcode, length, offset)
        _, used = parse_counted(opcode, stream.read(length), offset)
    except DamagedRecord as error:
        resume = _resync(stream, offset + 1, size)
        found.damage.append(f"the header ({error})")
        return resume, resume or size, str(error)
    end = offset + PREFIX_SIZE + length
    return end, end if used == length else offset, None


def _read_record(found: _Scan, stream: BinaryIO, offset: int, size: int) -> tuple[int, int, bool]:
    """Takes the record at `offset`: (its opcode, where it ends, whether its length was checked by its fields)."""
    taken = _take_chunk(found, stream, offset, size)
    if taken is not None:
        return Opcode.CHUNK, *taken
    opcode, length = read_prefix(stream, offset, size)
    end = offset + PREFIX_SIZE + length
    if opcode == Opcode.CHUNK:
        raise DamagedRecord(f"an unreadable chunk at offset {offset}")
    if opcode >= FIRST_USER_OPCODE:
        return opcode, end, False
    check_length(opcode, length, offset)
    record, used = parse_counted(opcode, stream.read(length), offset)
    if isinstance(record, (Schema, Channel, Metadata)):
        _register(found, [record])
    elif isinstance(record, Message):
        found.add(Block(offset, PREFIX_SIZE + length, False, _register(found, [record])))
    return opcode, end, used == length and opcode != Opcode.MESSAGE


def _take_chunk(found: _Scan, stream: BinaryIO, offset: int, size: int) -> tuple[int, bool] | None:
    """Adds the chunk at `offset` (its messages, or it as damaged); returns where it ends and whether its records
    were read (a damaged chunk's length is not trusted: bytes may have been lost or added inside it); None if no
    chunk is there."""
    chunk = _chunk_at(stream, offset, size, trusted=True)
    if chunk is None:
        return None
    end = offset + PREFIX_SIZE + chunk.body_length
    if chunk.records is None:
        found.add(Block(offset, PREFIX_SIZE + chunk.body_length, True, {}, damage=chunk.damage,
                        lost_ns=_frame_time(chunk.chunk)),
                  f"{describe_bytes(PREFIX_SIZE + chunk.body_length)}: {chunk.damage}")
        return end, False
    key = (chunk.chunk.message_start_time, chunk.chunk.message_end_time, chunk.chunk.uncompressed_crc,
           chunk.chunk.uncompressed_size)
    if (chunk.chunk.uncompressed_crc and key in found.chunks_seen) or offset in found.offsets:
        return end, True  # a copy of a chunk already read, or that chunk read again
    found.chunks_seen.add(key)
    times = _register(found, chunk.records)
    if times:
        found.add(Block(offset, PREFIX_SIZE + chunk.body_length, True, times))
    return end, True


def _chunk_at(stream: BinaryIO, offset: int, size: int, trusted: bool) -> _Found | None:
    """The chunk record at `offset`, judged by its own fields; None when there is none.

    Untrusted (a search through damage), it must pass its CRC, or at least carry a CRC and a compression and agree
    with its record's length; trusted (right after an intact record), any chunk whose fields fit the file counts."""
    stream.seek(offset)
    extent = chunk_extent(stream.read(CHUNK_HEAD), 0)
    if extent is None:
        return None
    body_length, crc = extent
    if offset + PREFIX_SIZE + body_length > size or body_length > MAX_CHUNK_BYTES or (not trusted and not crc):
        return None
    stream.seek(offset + 1)
    (declared,) = struct.unpack("<Q", stream.read(8))
    try:
        chunk = parse(Opcode.CHUNK, stream.read(body_length), offset)
    except DamagedRecord:
        return None
    assert isinstance(chunk, Chunk)  # parse gives the record of its opcode
    try:
        return _Found(chunk, body_length, chunk_records(chunk, offset), None)
    except DamagedRecord as error:
        if declared != body_length or (not trusted and not chunk.compression):
            return None
        return _Found(chunk, body_length, None, str(error))


def _skip_damage(found: _Scan, stream: BinaryIO, anchor: int, offset: int, size: int, error: str) -> int | None:
    """Notes the damage at `offset` and returns where reading resumes (None: nothing readable follows)."""
    resume = _resync(stream, anchor + 1, size)
    if resume is None:
        found.damage.append(f"the last {describe_bytes(size - offset)}: {error}")
        return None
    start = offset if resume > offset else anchor
    found.damage.append(f"{describe_bytes(resume - start)} at offset {start}: {error}")
    return resume


def _resync(stream: BinaryIO, start: int, size: int) -> int | None:
    """The offset of the next chunk that checks out, or of the data end record, at or after `start`."""
    at = start
    while at < size:
        stream.seek(at)
        window = stream.read(min(_WINDOW, size - at))
        searched = len(window) if at + len(window) >= size else len(window) - CHUNK_HEAD
        for match in _CANDIDATE.finditer(window, 0, searched):
            where = at + match.start()
            if window[match.start()] == Opcode.DATA_END:
                if _data_end_at(stream, where, size):
                    return where
            elif chunk_extent(window, match.start()) is not None and _chunk_at(stream, where, size, False):
                return where
        at += max(searched, 1)
    return None


def _data_end_at(stream: BinaryIO, offset: int, size: int) -> bool:
    """True when a data end record is at `offset`, followed by the end of the file or a summary record."""
    stream.seek(offset)
    if stream.read(PREFIX_SIZE) != _DATA_END_PREFIX:
        return False
    after = offset + PREFIX_SIZE + 4
    if after == size:
        return True
    try:
        opcode, length = read_prefix(stream, after, size)
        if opcode not in _SUMMARY_OPCODES:
            return False
        check_length(opcode, length, after)
        _, used = parse_counted(opcode, stream.read(length), after)
    except DamagedRecord:
        return False
    return used == length


def _salvage_summary(found: _Scan, stream: BinaryIO, offset: int, size: int) -> None:
    """Adds the summary's schemas and channels that the chunks lost; stops quietly at the first unreadable record."""
    while offset < size:
        try:
            opcode, length = read_prefix(stream, offset, size)
            if opcode == Opcode.FOOTER:
                return
            if opcode in (Opcode.SCHEMA, Opcode.CHANNEL):
                check_length(opcode, length, offset)
                record = parse(opcode, stream.read(length), offset)
                if isinstance(record, Schema):
                    found.schemas.setdefault(record.id, record)
                elif isinstance(record, Channel):
                    found.channels.setdefault(record.id, record)
        except DamagedRecord:
            return
        offset += PREFIX_SIZE + length


def _register(found: _Scan, records: list[McapRecord]) -> dict[int, tuple[int, ...]]:
    """Keeps schemas, channels and metadata; returns the log times of the messages by channel."""
    times: dict[int, list[int]] = {}
    for record in records:
        if isinstance(record, Schema):
            found.schemas[record.id] = record
        elif isinstance(record, Channel):
            found.channels[record.id] = record
        elif isinstance(record, Metadata) and record.name == METADATA_NAME:
            found.metadata = dict(record.metadata)
        elif isinstance(record, Message):
            times.setdefault(record.channel_id, []).append(record.log_time)
    return {channel_id: tuple(values) for channel_id, values in times.items()}


def _frame_time(chunk: Chunk) -> int | None:
    """The time of the frame a damaged chunk held, by its header: its last message's (a frame closes its chunk)."""
    return chunk.message_end_time if chunk.message_start_time <= chunk.message_end_time else None


def _placed(blocks: list[Block]) -> list[Block]:
    """The blocks, a damaged chunk's frame time kept only where it lies between its intact neighbours' times."""
    placed = list(blocks)
    for at, block in enumerate(blocks):
        if block.lost_ns is None:
            continue
        before = next((max(max(t) for t in b.times.values() if t) for b in reversed(blocks[:at]) if b.times), None)
        after = next((min(min(t) for t in b.times.values() if t) for b in blocks[at + 1:] if b.times), None)
        if (before is not None and block.lost_ns <= before) or (after is not None and block.lost_ns > after):
            placed[at] = dataclasses.replace(block, lost_ns=None)
    return placed


def _lost(found: _Scan, why: str, ended: bool) -> str:
    parts = list(found.damage)
    orphans = sum(len(times) for block in found.blocks for channel_id, times in block.times.items()
                  if channel_id not in found.channels)
    if orphans:
        parts.append(f"{orphans} messages whose channel definition was lost")
    if not parts:
        parts.append("nothing but the indexes" if ended else "nothing but the summary")
    return f"{'; '.join(parts)}; read by scanning since {why}"
