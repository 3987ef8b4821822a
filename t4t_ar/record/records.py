"""Reading single MCAP records at known offsets, with truncation and damage told apart from a bug.

Nothing here allocates what a file merely claims. A record is read only when it lies inside the file and holds at
most MAX_CHUNK_BYTES, and a chunk is inflated as a stream, never past MAX_CHUNK_BYTES nor past the size it
declares: a 156 kB chunk that would inflate to 1.5 GB is refused as damaged, as a chunk failing its CRC is.
"""

from __future__ import annotations

import struct
import zlib
from io import BytesIO
from typing import BinaryIO, Protocol

import lz4.frame
import zstandard
from mcap import records
from mcap.data_stream import ReadDataStream
from mcap.opcode import Opcode
from mcap.records import Chunk, McapRecord, Message, MessageIndex

MAGIC = b"\x89MCAP0\r\n"
PREFIX_SIZE = 9
"""Every record starts with a 1-byte opcode and an 8-byte little-endian length."""
MAX_CHUNK_BYTES = 256 * 1024 * 1024
"""The most a chunk may inflate to, and the most a record may hold: 256 MiB. The writer's chunks are a frame each,
a few MB; a chunk that declares or inflates to more is refused as damaged."""
CAP_TEXT = f"{MAX_CHUNK_BYTES // 2**20} MiB"
FIRST_USER_OPCODE = 0x80
"""Opcodes from 0x80 up are the MCAP spec's user-defined records, which a reader skips."""
KNOWN_OPCODES = frozenset(int(opcode) for opcode in Opcode)
_CHUNK_FIXED = 8 + 8 + 8 + 4 + 4
"""A chunk's body: start and end time, uncompressed size, CRC, the compression's length; its name, records length."""
_COMPRESSIONS = (b"", b"zstd", b"lz4")
_COMPRESSION_LENGTHS = {len(name) for name in _COMPRESSIONS}
CHUNK_HEAD = PREFIX_SIZE + _CHUNK_FIXED + 4 + 8
"""The most bytes `chunk_extent` reads: the prefix and a chunk's fields up to its records."""


class DamagedRecord(Exception):
    """A record that is cut off or does not decode; the message says which and where."""


def opcode_name(opcode: int) -> str:
    """'chunk', 'message', ... for a known opcode, else 'unknown record'."""
    try:
        return Opcode(opcode).name.lower().replace("_", " ")
    except ValueError:
        return "unknown record"


def describe_bytes(count: int) -> str:
    """'512 bytes', '12.0 kB', '2.3 MB'."""
    if count < 1000:
        return f"{count} bytes" if count != 1 else "1 byte"
    if count < 1_000_000:
        return f"{count / 1000:.1f} kB"
    return f"{count / 1_000_000:.1f} MB"


def read_prefix(stream: BinaryIO, offset: int, size: int) -> tuple[int, int]:
    """The opcode and body length of the record at `offset`; DamagedRecord if it runs past `size` bytes."""
    if offset + PREFIX_SIZE > size:
        raise DamagedRecord(f"a partial record at offset {offset}")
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
    """The opcode and body of the complete record at `offset`, of at most MAX_CHUNK_BYTES."""
    opcode, length = read_prefix(stream, offset, size)
    if expected is not None and opcode != expected:
        raise DamagedRecord(f"expected a {opcode_name(expected)} at offset {offset}, found a {opcode_name(opcode)}")
    check_length(opcode, length, offset)
    return opcode, stream.read(length)


def check_length(opcode: int, length: int, offset: int) -> None:
    """DamagedRecord for a record of more than MAX_CHUNK_BYTES, before it is read."""
    if length > MAX_CHUNK_BYTES:
        raise DamagedRecord(f"a {opcode_name(opcode)} of {describe_bytes(length)} at offset {offset}, "
                            f"more than the {CAP_TEXT} a record may hold")


def parse(opcode: int, body: bytes, offset: int) -> McapRecord:
    """The record of one opcode and body, parsed by the mcap library."""
    return parse_counted(opcode, body, offset)[0]


def parse_counted(opcode: int, body: bytes, offset: int) -> tuple[McapRecord, int]:
    """The record of one opcode and body, and how many bytes of the body its fields took (a message: all)."""
    data = ReadDataStream(BytesIO(body))
    try:
        if opcode == Opcode.MESSAGE:
            return Message.read(data, len(body)), len(body)
        return _RECORD_TYPES[opcode].read(data), data.count
    except Exception as error:  # a damaged body fails in struct, utf-8 or EOF checks alike; all mean damage
        raise DamagedRecord(
            f"an unreadable {opcode_name(opcode)} at offset {offset} ({error or type(error).__name__})") from error


def chunk_extent(data: bytes, at: int) -> tuple[int, int] | None:
    """(body length, uncompressed CRC) that the fields of a chunk record starting at `at` in `data` imply, or None
    when they are not a chunk's: the opcode, a compression of "", "zstd" or "lz4", and a records length. `data`
    needs CHUNK_HEAD bytes from `at`, or the rest of the file."""
    head = data[at: at + CHUNK_HEAD]
    fixed = PREFIX_SIZE + _CHUNK_FIXED
    if len(head) < fixed or head[0] != Opcode.CHUNK:
        return None
    crc, name_length = struct.unpack_from("<II", head, PREFIX_SIZE + 24)
    if name_length not in _COMPRESSION_LENGTHS or len(head) < fixed + name_length + 8:
        return None
    if head[fixed: fixed + name_length] not in _COMPRESSIONS:
        return None
    (records_length,) = struct.unpack_from("<Q", head, fixed + name_length)
    return _CHUNK_FIXED + name_length + 8 + records_length, crc


def chunk_records(chunk: Chunk, offset: int) -> list[McapRecord]:
    """The schemas, channels and messages of a chunk, inflated within its declared size and MAX_CHUNK_BYTES, after
    checking its CRC."""
    try:
        data = inflate(chunk)
        if chunk.uncompressed_crc and zlib.crc32(data) != chunk.uncompressed_crc:
            raise DamagedRecord("its records fail their CRC")
        return _chunk_contents(data)
    except Exception as error:  # bounds, CRC, zstd, lz4 and struct failures all mean the chunk is damaged
        raise DamagedRecord(f"a damaged chunk at offset {offset} ({error or type(error).__name__})") from None


def inflate(chunk: Chunk) -> bytes:
    """The chunk's records, uncompressed; DamagedRecord when it declares more than MAX_CHUNK_BYTES or inflates to
    more than it declares, found before more than that is inflated."""
    declared = chunk.uncompressed_size
    if declared > MAX_CHUNK_BYTES:
        raise DamagedRecord(f"it declares {describe_bytes(declared)} uncompressed, more than the {CAP_TEXT} "
                            "a chunk may inflate to")
    if chunk.compression == "":
        data = chunk.data
    elif chunk.compression == "zstd":
        # A stream reader, unlike zstandard.decompress, never sizes its output by the frame header's claim.
        with zstandard.ZstdDecompressor().stream_reader(chunk.data, read_across_frames=True) as reader:
            data = reader.read(declared + 1)
    elif chunk.compression == "lz4":
        data = lz4.frame.LZ4FrameDecompressor().decompress(chunk.data, max_length=declared + 1)
    else:
        raise DamagedRecord(f"it is compressed with {chunk.compression!r}, which is neither zstd nor lz4")
    if len(data) > declared:
        raise DamagedRecord(f"it inflates to more than the {declared} bytes it declares")
    return data


def _chunk_contents(data: bytes) -> list[McapRecord]:
    """The schemas, channels and messages among a chunk's inflated records; each must lie inside the chunk."""
    buffer = BytesIO(data)
    stream = ReadDataStream(buffer)
    found: list[McapRecord] = []
    at = 0
    while at < len(data):
        if at + PREFIX_SIZE > len(data):
            raise DamagedRecord(f"a partial record at byte {at} of its {len(data)}")
        opcode, length = struct.unpack_from("<BQ", data, at)
        end = at + PREFIX_SIZE + length
        if end > len(data):
            raise DamagedRecord(f"a {opcode_name(opcode)} at byte {at} runs past its end")
        if opcode == Opcode.MESSAGE or opcode in _CHUNK_RECORD_TYPES:
            buffer.seek(at + PREFIX_SIZE)
            found.append(Message.read(stream, length) if opcode == Opcode.MESSAGE
                         else _CHUNK_RECORD_TYPES[opcode].read(stream))
            if buffer.tell() > end:
                raise DamagedRecord(f"a {opcode_name(opcode)} at byte {at} runs past its own length")
        at = end
    return found


def read_block_records(stream: BinaryIO, offset: int, is_chunk: bool, size: int) -> list[McapRecord]:
    """The records of the chunk, or the single message, at `offset`."""
    opcode, body = read_body(stream, offset, size, Opcode.CHUNK if is_chunk else Opcode.MESSAGE)
    record = parse(opcode, body, offset)
    return chunk_records(record, offset) if isinstance(record, Chunk) else [record]  # a chunk's opcode made it one


def read_message_indexes(stream: BinaryIO, offset: int, length: int, end: int) -> list[MessageIndex]:
    """The message index records in the `length` bytes at `offset`, which must lie before `end`."""
    if offset + length > end:
        raise DamagedRecord(f"message indexes of {length} bytes at offset {offset} run past the end of the data "
                            f"section, at offset {end}")
    check_length(Opcode.MESSAGE_INDEX, length, offset)
    stream.seek(offset)
    data = stream.read(length)
    if len(data) < length:
        raise DamagedRecord(f"partial message indexes at offset {offset}")
    indexes: list[MessageIndex] = []
    at = 0
    while at + PREFIX_SIZE <= length:
        opcode, body_length = struct.unpack_from("<BQ", data, at)
        body = data[at + PREFIX_SIZE: at + PREFIX_SIZE + body_length]
        if opcode != Opcode.MESSAGE_INDEX or len(body) < body_length:
            raise DamagedRecord(f"a damaged message index at offset {offset + at}")
        index = parse(opcode, body, offset + at)
        assert isinstance(index, MessageIndex)  # parse gives the record of its opcode
        indexes.append(index)
        at += PREFIX_SIZE + body_length
    return indexes


class _RecordType(Protocol):
    """An mcap record class: it reads its record's fields from a stream."""

    @staticmethod
    def read(stream: ReadDataStream) -> McapRecord: ...


_RECORD_TYPES: dict[int, _RecordType] = {
    Opcode.HEADER: records.Header, Opcode.FOOTER: records.Footer, Opcode.SCHEMA: records.Schema,
    Opcode.CHANNEL: records.Channel, Opcode.CHUNK: records.Chunk, Opcode.MESSAGE_INDEX: records.MessageIndex,
    Opcode.CHUNK_INDEX: records.ChunkIndex, Opcode.ATTACHMENT: records.Attachment,
    Opcode.ATTACHMENT_INDEX: records.AttachmentIndex, Opcode.STATISTICS: records.Statistics,
    Opcode.METADATA: records.Metadata, Opcode.METADATA_INDEX: records.MetadataIndex,
    Opcode.SUMMARY_OFFSET: records.SummaryOffset, Opcode.DATA_END: records.DataEnd,
}
# With messages (their read takes a length too), what a chunk may hold.
_CHUNK_RECORD_TYPES: dict[int, _RecordType] = {Opcode.SCHEMA: records.Schema, Opcode.CHANNEL: records.Channel}
