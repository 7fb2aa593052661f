"""The MCAP records a rosbag2 bag file is made of: encoders and a forward scanner.

Only what the bag writer (:mod:`dobhsmic.tools.bag_writer`) and the repair
(:mod:`dobhsmic.tools.bag_repair`) need, after the MCAP specification (version 0): every
record is ``opcode (u8) | length (u64) | content``, little endian, strings and byte arrays
prefixed with their length (u32, chunk data u64), maps with their byte length (u32).

Layout written here (all readers accept it): magic, Header, then for every connection its
Schema and Channel records at top level (flushed at once, before any message that uses
them), then Chunk records (messages, optionally zstd-compressed, CRC32 of the uncompressed
records) each followed by its Message Index records; at the end Metadata ``rosbag2``,
Data End, the summary (schemas, channels, chunk indexes, metadata index, statistics,
summary offsets) and the Footer.
"""

from __future__ import annotations

from collections.abc import Iterator, Mapping
from dataclasses import dataclass, field
import struct
from typing import Any
import zlib

MAGIC = b'\x89MCAP0\r\n'
OP_HEADER = 0x01
OP_FOOTER = 0x02
OP_SCHEMA = 0x03
OP_CHANNEL = 0x04
OP_MESSAGE = 0x05
OP_CHUNK = 0x06
OP_MESSAGE_INDEX = 0x07
OP_CHUNK_INDEX = 0x08
OP_STATISTICS = 0x0B
OP_METADATA = 0x0C
OP_METADATA_INDEX = 0x0D
OP_SUMMARY_OFFSET = 0x0E
OP_DATA_END = 0x0F
#: Record prefix: opcode (1 byte) and content length (8 bytes).
PREFIX = struct.Struct('<BQ')
#: Footer record with its prefix and the closing magic.
FOOTER_SIZE = PREFIX.size + 20 + len(MAGIC)
_MSG_HEAD = struct.Struct('<HIQQ')
_CHUNK_HEAD = struct.Struct('<QQQI')


def _zstd() -> Any:
    try:
        from compression import zstd
    except ImportError:
        from backports import zstd
    return zstd


def compress(data: bytes, compression: str) -> bytes:
    """Compress chunk records (``''`` or ``'zstd'``)."""
    return _zstd().compress(data) if compression == 'zstd' else data


def decompress(data: bytes, compression: str) -> bytes:
    """Decompress chunk records.

    Raises:
        ValueError: On an unknown compression or corrupt data.
    """
    if compression == '':
        return data
    if compression == 'zstd':
        try:
            return bytes(_zstd().decompress(data))
        except Exception as exc:  # noqa: BLE001 - any codec error means corrupt data
            raise ValueError(f'expected zstd data, got a decoding error ({exc})') from exc
    if compression == 'lz4':
        import lz4.frame  # rosbag2 writes lz4 chunks on request

        return bytes(lz4.frame.decompress(data))
    raise ValueError(f'expected chunk compression "", "zstd" or "lz4", got {compression!r}')


def string(text: str) -> bytes:
    """Encode a string (u32 length + UTF-8)."""
    raw = text.encode()
    return struct.pack('<I', len(raw)) + raw


def byte_array(data: bytes) -> bytes:
    """Encode a byte array (u32 length + bytes)."""
    return struct.pack('<I', len(data)) + data


def string_map(entries: Mapping[str, str]) -> bytes:
    """Encode a ``map<string, string>`` (u32 byte length + entries)."""
    body = b''.join(string(k) + string(v) for k, v in sorted(entries.items()))
    return struct.pack('<I', len(body)) + body


def record(opcode: int, content: bytes) -> bytes:
    """One record: opcode, content length and content."""
    return PREFIX.pack(opcode, len(content)) + content


def header_record(library: str) -> bytes:
    """Header record of a rosbag2 (``ros2`` profile) file."""
    return record(OP_HEADER, string('ros2') + string(library))


def schema_record(schema_id: int, name: str, encoding: str, data: str) -> bytes:
    """Schema record (``ros2msg``/``ros2idl`` message definition)."""
    return record(OP_SCHEMA, struct.pack('<H', schema_id) + string(name) + string(encoding)
                  + byte_array(data.encode()))


def channel_record(channel_id: int, schema_id: int, topic: str, encoding: str,
                   metadata: Mapping[str, str]) -> bytes:
    """Channel record (one per bag connection)."""
    return record(OP_CHANNEL, struct.pack('<HH', channel_id, schema_id) + string(topic)
                  + string(encoding) + string_map(metadata))


def message_record(channel_id: int, sequence: int, log_time_ns: int, publish_time_ns: int,
                   data: bytes) -> bytes:
    """Message record (inside a chunk)."""
    return (PREFIX.pack(OP_MESSAGE, _MSG_HEAD.size + len(data))
            + _MSG_HEAD.pack(channel_id, sequence & 0xFFFFFFFF, log_time_ns, publish_time_ns)
            + data)


@dataclass
class ChunkInfo:
    """What the summary needs of one chunk (its Chunk Index record).

    Attributes:
        start_ns: Earliest message log time.
        end_ns: Latest message log time.
        offset: File offset of the chunk record.
        length: Length of the chunk record (prefix included).
        index_offsets: ``{channel_id: file offset of its Message Index record}``.
        index_length: Total length of the Message Index records after the chunk.
        compression: Chunk compression.
        compressed_size: Size of the stored records.
        uncompressed_size: Size of the records uncompressed.
        counts: ``{channel_id: messages}`` in the chunk.
    """

    start_ns: int
    end_ns: int
    offset: int
    length: int
    index_offsets: dict[int, int]
    index_length: int
    compression: str
    compressed_size: int
    uncompressed_size: int
    counts: dict[int, int] = field(default_factory=dict)

    def index_record(self) -> bytes:
        """The Chunk Index record."""
        offsets = b''.join(struct.pack('<HQ', c, o) for c, o in sorted(self.index_offsets.items()))
        return record(OP_CHUNK_INDEX, struct.pack('<QQQQ', self.start_ns, self.end_ns,
                                                  self.offset, self.length)
                      + struct.pack('<I', len(offsets)) + offsets
                      + struct.pack('<Q', self.index_length) + string(self.compression)
                      + struct.pack('<QQ', self.compressed_size, self.uncompressed_size))


def chunk_bytes(records: bytes, start_ns: int, end_ns: int, compression: str,
                index: Mapping[int, list[tuple[int, int]]],
                offset: int) -> tuple[bytes, ChunkInfo]:
    """Encode a chunk and its Message Index records.

    Args:
        records: The uncompressed message records.
        start_ns: Earliest log time in the chunk.
        end_ns: Latest log time in the chunk.
        compression: ``''`` or ``'zstd'``.
        index: ``{channel_id: [(log_time_ns, offset in records), ...]}``.
        offset: File offset at which the chunk record will be written.

    Returns:
        The bytes to append (chunk record, then its message indexes) and its summary entry.
    """
    stored = compress(records, compression)
    chunk = record(OP_CHUNK, _CHUNK_HEAD.pack(start_ns, end_ns, len(records),
                                              zlib.crc32(records))
                   + string(compression) + struct.pack('<Q', len(stored)) + stored)
    parts = [chunk]
    index_offsets: dict[int, int] = {}
    position = offset + len(chunk)
    for channel_id in sorted(index):
        entries = b''.join(struct.pack('<QQ', t, o) for t, o in index[channel_id])
        rec = record(OP_MESSAGE_INDEX, struct.pack('<HI', channel_id, len(entries)) + entries)
        index_offsets[channel_id] = position
        position += len(rec)
        parts.append(rec)
    info = ChunkInfo(start_ns, end_ns, offset, len(chunk), index_offsets,
                     position - offset - len(chunk), compression, len(stored), len(records),
                     {c: len(v) for c, v in index.items()})
    return b''.join(parts), info


def parse_chunk(content: bytes) -> tuple[int, int, int, int, str, bytes]:
    """Split a chunk record's content.

    Returns:
        ``(start_ns, end_ns, uncompressed_size, crc, compression, stored records)``.

    Raises:
        ValueError: When the content is shorter than its fields say.
    """
    start, end, size, crc = _CHUNK_HEAD.unpack_from(content, 0)
    pos = _CHUNK_HEAD.size
    (n,) = struct.unpack_from('<I', content, pos)
    compression = content[pos + 4:pos + 4 + n].decode()
    pos += 4 + n
    (stored_size,) = struct.unpack_from('<Q', content, pos)
    stored = content[pos + 8:pos + 8 + stored_size]
    if len(stored) != stored_size:
        raise ValueError(f'expected {stored_size} bytes of chunk data, got {len(stored)}')
    return start, end, size, crc, compression, stored


def iter_messages(records: bytes) -> Iterator[tuple[int, int, int, int]]:
    """Yield ``(channel_id, log_time_ns, offset, length)`` of the message records in a chunk.

    Raises:
        ValueError: On a record that runs past the end of the chunk.
    """
    pos = 0
    while pos < len(records):
        if pos + PREFIX.size > len(records):
            raise ValueError(f'expected a record at chunk offset {pos}, got the chunk end')
        opcode, length = PREFIX.unpack_from(records, pos)
        end = pos + PREFIX.size + length
        if end > len(records):
            raise ValueError(f'expected {length} bytes of record at chunk offset {pos}, got '
                             f'{len(records) - pos - PREFIX.size}')
        if opcode == OP_MESSAGE:
            channel_id, _, log_time, _ = _MSG_HEAD.unpack_from(records, pos + PREFIX.size)
            yield channel_id, log_time, pos, end - pos
        pos = end


def parse_channel(content: bytes) -> tuple[int, int, str, str, dict[str, str]]:
    """Decode a Channel record: ``(id, schema_id, topic, encoding, metadata)``."""
    channel_id, schema_id = struct.unpack_from('<HH', content, 0)
    pos = 4
    topic, pos = _read_string(content, pos)
    encoding, pos = _read_string(content, pos)
    (size,) = struct.unpack_from('<I', content, pos)
    pos += 4
    end = pos + size
    metadata: dict[str, str] = {}
    while pos < end:
        key, pos = _read_string(content, pos)
        metadata[key], pos = _read_string(content, pos)
    return channel_id, schema_id, topic, encoding, metadata


def parse_schema(content: bytes) -> tuple[int, str, str, str]:
    """Decode a Schema record: ``(id, name, encoding, data)``."""
    (schema_id,) = struct.unpack_from('<H', content, 0)
    name, pos = _read_string(content, 2)
    encoding, pos = _read_string(content, pos)
    data, _ = _read_string(content, pos)
    return schema_id, name, encoding, data


def _read_string(content: bytes, pos: int) -> tuple[str, int]:
    (n,) = struct.unpack_from('<I', content, pos)
    raw = content[pos + 4:pos + 4 + n]
    if len(raw) != n:
        raise ValueError(f'expected a string of {n} bytes, got {len(raw)}')
    return raw.decode(), pos + 4 + n


def summary_bytes(summary_start: int, schemas: list[bytes], channels: list[bytes],
                  chunks: list[ChunkInfo], metadata: tuple[int, int, str] | None,
                  counts: Mapping[int, int], start_ns: int, end_ns: int) -> bytes:
    """Encode the summary section and the footer (the Data End record comes before it).

    Args:
        summary_start: File offset where the summary will begin.
        schemas: Schema records, in id order.
        channels: Channel records, in id order.
        chunks: Every chunk of the data section.
        metadata: ``(offset, length, name)`` of the Metadata record, if any.
        counts: Messages per channel id.
        start_ns: Earliest log time (0 for an empty bag).
        end_ns: Latest log time (0 for an empty bag).

    Returns:
        The summary records, summary offsets, footer and closing magic.
    """
    groups: list[tuple[int, bytes]] = [
        (OP_SCHEMA, b''.join(schemas)), (OP_CHANNEL, b''.join(channels)),
        (OP_CHUNK_INDEX, b''.join(c.index_record() for c in chunks))]
    if metadata is not None:
        offset, length, name = metadata
        groups.append((OP_METADATA_INDEX, record(OP_METADATA_INDEX, struct.pack(
            '<QQ', offset, length) + string(name))))
    stats_map = b''.join(struct.pack('<HQ', c, n) for c, n in sorted(counts.items()))
    groups.append((OP_STATISTICS, record(OP_STATISTICS, struct.pack(
        '<QHIIIIQQ', sum(counts.values()), len(schemas), len(channels), 0,
        0 if metadata is None else 1, len(chunks), start_ns, end_ns)
        + struct.pack('<I', len(stats_map)) + stats_map)))
    body = bytearray()
    offsets = bytearray()
    for opcode, data in groups:
        if data:
            offsets += record(OP_SUMMARY_OFFSET, struct.pack(
                '<BQQ', opcode, summary_start + len(body), len(data)))
            body += data
    offset_start = summary_start + len(body)
    footer = record(OP_FOOTER, struct.pack('<QQI', summary_start, offset_start, 0))
    return bytes(body + offsets) + footer + MAGIC
