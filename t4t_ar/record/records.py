"""Reading single MCAP records at known offsets, with truncation and damage told apart from a bug."""

from __future__ import annotations

import struct
from io import BytesIO
from typing import BinaryIO

from mcap import records
from mcap.data_stream import ReadDataStream
from mcap.opcode import Opcode
from mcap.records import Chunk, McapRecord, Message, MessageIndex
from mcap.stream_reader import breakup_chunk

MAGIC = b"\x89MCAP0\r\n"
PREFIX_SIZE = 9
"""Every record starts with a 1-byte opcode and an 8-byte little-endian length."""
FIRST_USER_OPCODE = 0x80
"""Opcodes from 0x80 up are the MCAP spec's user-defined records, which a reader skips."""
KNOWN_OPCODES = frozenset(int(opcode) for opcode in Opcode)


class DamagedRecord(Exception):
    """A record that is cut off or does not decode; the message says which and where."""


def opcode_name(opcode: int) -> str:
    """'chunk', 'message', ... for a known opcode, else 'unknown record'."""
    try:
        return Opcode(opcode).name.lower().replace("_", " ")
    except ValueError:
        return "unknown record"


def read_prefix(stream: BinaryIO, offset: int, size: int) -> tuple[int, int]:
    """The opcode and body length of the record at `offset`; DamagedRecord if it runs past `size` bytes."""
    stream.seek(offset)
    prefix = stream.read(PREFIX_SIZE)
    if len(prefix) < PREFIX_SIZE:
        raise DamagedRecord(f"a partial record at offset {offset}")
    opcode, length = struct.unpack("<BQ", prefix)
    if opcode < FIRST_USER_OPCODE and opcode not in KNOWN_OPCODES:
        raise DamagedRecord(f"an unreadable record at offset {offset}")
    if offset + PREFIX_SIZE + length > size:
        raise DamagedRecord(f"a partial {opcode_name(opcode)} at offset {offset}")
    return opcode, length


def read_body(stream: BinaryIO, offset: int, size: int, expected: Opcode | None = None) -> tuple[int, bytes]:
    """The opcode and body of the complete record at `offset`."""
    opcode, length = read_prefix(stream, offset, size)
    if expected is not None and opcode != expected:
        raise DamagedRecord(f"expected a {opcode_name(expected)} at offset {offset}, found a {opcode_name(opcode)}")
    return opcode, stream.read(length)


def parse(opcode: int, body: bytes, offset: int) -> McapRecord:
    """The record of one opcode and body, parsed by the mcap library."""
    data = ReadDataStream(BytesIO(body))
    try:
        if opcode == Opcode.MESSAGE:
            return Message.read(data, len(body))
        return _RECORD_TYPES[opcode].read(data)
    except Exception as error:  # a damaged body fails in struct, utf-8 or EOF checks alike; all mean damage
        raise DamagedRecord(f"an unreadable {opcode_name(opcode)} at offset {offset} ({error or type(error).__name__})")


def chunk_records(chunk: Chunk, offset: int) -> list[McapRecord]:
    """The schemas, channels and messages of a chunk, after checking its CRC."""
    try:
        return breakup_chunk(chunk, validate_crc=True)
    except Exception as error:  # CRC, zstd, lz4 and struct failures all mean the chunk is damaged
        raise DamagedRecord(f"a damaged chunk at offset {offset} ({error or type(error).__name__})")


def read_block_records(stream: BinaryIO, offset: int, is_chunk: bool, size: int) -> list[McapRecord]:
    """The records of the chunk, or the single message, at `offset`."""
    opcode, body = read_body(stream, offset, size, Opcode.CHUNK if is_chunk else Opcode.MESSAGE)
    record = parse(opcode, body, offset)
    return chunk_records(record, offset) if is_chunk else [record]


def read_message_indexes(stream: BinaryIO, offset: int, length: int) -> list[MessageIndex]:
    """The message index records in the `length` bytes at `offset`."""
    stream.seek(offset)
    data = stream.read(length)
    if len(data) < length:
        raise DamagedRecord(f"partial message indexes at offset {offset}")
    indexes, at = [], 0
    while at + PREFIX_SIZE <= length:
        opcode, body_length = struct.unpack_from("<BQ", data, at)
        body = data[at + PREFIX_SIZE: at + PREFIX_SIZE + body_length]
        if opcode != Opcode.MESSAGE_INDEX or len(body) < body_length:
            raise DamagedRecord(f"a damaged message index at offset {offset + at}")
        indexes.append(parse(opcode, body, offset + at))
        at += PREFIX_SIZE + body_length
    return indexes


_RECORD_TYPES = {
    Opcode.HEADER: records.Header, Opcode.FOOTER: records.Footer, Opcode.SCHEMA: records.Schema,
    Opcode.CHANNEL: records.Channel, Opcode.CHUNK: records.Chunk, Opcode.MESSAGE_INDEX: records.MessageIndex,
    Opcode.CHUNK_INDEX: records.ChunkIndex, Opcode.ATTACHMENT: records.Attachment,
    Opcode.ATTACHMENT_INDEX: records.AttachmentIndex, Opcode.STATISTICS: records.Statistics,
    Opcode.METADATA: records.Metadata, Opcode.METADATA_INDEX: records.MetadataIndex,
    Opcode.SUMMARY_OFFSET: records.SummaryOffset, Opcode.DATA_END: records.DataEnd,
}
