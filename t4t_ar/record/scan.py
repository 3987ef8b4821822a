"""Recovery: index a recording without a usable summary by reading its data section record by record."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import BinaryIO

from mcap.opcode import Opcode
from mcap.records import Channel, Chunk, McapRecord, Message, Metadata, Schema

from t4t_ar.record.index import Block, RecordingIndex
from t4t_ar.record.records import (
    KNOWN_OPCODES, MAGIC, PREFIX_SIZE, DamagedRecord, check_length, chunk_records, describe_bytes, opcode_name, parse,
    read_prefix,
)
from t4t_ar.record.schema import METADATA_NAME

_END_OF_DATA = {Opcode.DATA_END, Opcode.FOOTER}
_SKIPPED = {Opcode.MESSAGE_INDEX, Opcode.CHUNK_INDEX, Opcode.ATTACHMENT, Opcode.ATTACHMENT_INDEX,
            Opcode.STATISTICS, Opcode.METADATA_INDEX, Opcode.SUMMARY_OFFSET}


class UnreadableHeader(Exception):
    """The file starts with the MCAP magic but not with a readable header record."""


@dataclass
class _Scan:
    """What a scan has found so far."""

    schemas: dict[int, Schema] = field(default_factory=dict)
    channels: dict[int, Channel] = field(default_factory=dict)
    blocks: list[Block] = field(default_factory=list)
    metadata: dict[str, str] = field(default_factory=dict)
    damage: list[str] = field(default_factory=list)
    orphans: int = 0


def scan(stream: BinaryIO, size: int, why: str) -> RecordingIndex:
    """Indexes every complete record up to the first partial or unreadable one; `why` tells why there was no summary."""
    found = _Scan()
    offset = len(MAGIC)
    _check_header(stream, offset, size)
    ended = False
    while offset < size:
        try:
            opcode, length = read_prefix(stream, offset, size)
        except DamagedRecord as error:
            found.damage.append(f"the last {describe_bytes(size - offset)}: {error}")
            break
        if opcode in _END_OF_DATA:
            ended = True
            break
        _take(found, stream, opcode, length, offset)
        offset += PREFIX_SIZE + length
    return RecordingIndex(schemas=found.schemas, channels=found.channels, blocks=found.blocks,
                          metadata=found.metadata, recovered=True, lost=_lost(found, why, ended))


def _check_header(stream: BinaryIO, offset: int, size: int) -> None:
    try:
        opcode, length = read_prefix(stream, offset, size)
        if opcode != Opcode.HEADER:
            raise DamagedRecord(f"a {opcode_name(opcode)} where the header should be")
        check_length(opcode, length, offset)
        parse(opcode, stream.read(length), offset)
    except DamagedRecord as error:
        raise UnreadableHeader(str(error)) from None


def _take(found: _Scan, stream: BinaryIO, opcode: int, length: int, offset: int) -> None:
    """Adds the complete record at `offset` to what was found, noting it as damage if it does not decode."""
    if opcode in _SKIPPED or opcode not in KNOWN_OPCODES or opcode == Opcode.HEADER:
        return
    try:
        check_length(opcode, length, offset)
        record = parse(opcode, stream.read(length), offset)
        records = chunk_records(record, offset) if isinstance(record, Chunk) else [record]
    except DamagedRecord as error:
        found.damage.append(f"{describe_bytes(PREFIX_SIZE + length)}: {error}")
        return
    times = _register(found, records)
    if times:
        found.blocks.append(Block(offset, PREFIX_SIZE + length, isinstance(record, Chunk), times))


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
            if record.channel_id in found.channels:
                times.setdefault(record.channel_id, []).append(record.log_time)
            else:
                found.orphans += 1
    return {channel_id: tuple(values) for channel_id, values in times.items()}


def _lost(found: _Scan, why: str, ended: bool) -> str:
    parts = list(found.damage)
    if found.orphans:
        parts.append(f"{found.orphans} messages whose channel definition was lost")
    if not parts:
        parts.append("nothing but the indexes" if ended else "nothing but the summary")
    return f"{'; '.join(parts)}; read by scanning since {why}"
