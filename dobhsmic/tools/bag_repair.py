"""Recover a bag whose writer died: ``dobhsmic bag repair BAG`` (``ros2 bag reindex``).

A writer killed before ``close()`` leaves an MCAP file without its summary and footer (and
no ``metadata.yaml``); readers that seek to the footer refuse it. :func:`scan_mcap` walks the
data section record by record, checking every length against the file size and every chunk
against its CRC32 after decompression, and stops at the first record that is incomplete
or corrupt (what a crash in the middle of a write leaves). :func:`repair_bag` then cuts the
file after the last whole record, writes the message indexes of a last chunk that has none,
appends Data End, the summary (schemas, channels, chunk indexes, statistics) and the footer,
and rebuilds ``metadata.yaml``. Every complete chunk is kept: with
:class:`dobhsmic.tools.bag_writer.BagWriter` that is all but the last ``flush_interval_s``.

A complete file is left untouched (only a missing ``metadata.yaml`` is written), so repairing
twice is harmless.
"""

from __future__ import annotations

from collections import defaultdict
from dataclasses import dataclass, field
import mmap
import os
from pathlib import Path
import struct
import zlib

from dobhsmic.tools import bag_metadata, mcap_records as rec
from dobhsmic.tools.bag_writer import BagError

View = bytes | mmap.mmap
"""The bytes of an MCAP file: read-only memory-mapped while scanning, or in memory."""


@dataclass
class McapScan:
    """What :func:`scan_mcap` found in one MCAP file.

    Attributes:
        size: File size in bytes.
        complete: A Data End record, a footer and the closing magic are present.
        valid_end: Offset after the last whole record of the data section.
        schemas: Schema records (raw) by id.
        channels: ``{id: (schema_id, topic, metadata)}``.
        channel_records: Channel records (raw) by id.
        chunks: Every whole chunk.
        counts: Messages per channel id.
        start_ns: Earliest message time.
        end_ns: Latest message time.
        metadata_record: ``(offset, length, name)`` of a Metadata record.
        missing_index: The last chunk's message indexes are missing (regenerated on repair).
        problems: Why the scan stopped early, if it did.
    """

    size: int
    complete: bool = False
    valid_end: int = 0
    schemas: dict[int, bytes] = field(default_factory=dict)
    schema_names: dict[int, str] = field(default_factory=dict)
    channels: dict[int, tuple[int, str, dict[str, str]]] = field(default_factory=dict)
    channel_records: dict[int, bytes] = field(default_factory=dict)
    chunks: list[rec.ChunkInfo] = field(default_factory=list)
    counts: dict[int, int] = field(default_factory=lambda: defaultdict(int))
    start_ns: int = 2**63 - 1
    end_ns: int = 0
    metadata_record: tuple[int, int, str] | None = None
    missing_index: dict[int, list[tuple[int, int]]] | None = None
    problems: list[str] = field(default_factory=list)

    def topics(self) -> list[bag_metadata.TopicInfo]:
        """The connections, in channel id order, as ``metadata.yaml`` lists them."""
        out = []
        for cid in sorted(self.channels):
            schema_id, topic, meta = self.channels[cid]
            out.append(bag_metadata.TopicInfo(
                topic, self.schema_names.get(schema_id, ''),
                bag_metadata.parse_qos_yaml(meta.get('offered_qos_profiles', '')),
                meta.get('topic_type_hash', '')))
        return out

    def topic_counts(self) -> dict[str, int]:
        """Messages per topic."""
        out: dict[str, int] = {}
        for cid, (_, topic, _) in sorted(self.channels.items()):
            out[topic] = out.get(topic, 0) + self.counts.get(cid, 0)
        return out

    def metadata(self, file_name: str) -> dict[str, object]:
        """The rebuilt ``metadata.yaml`` content."""
        topics = self.topics()
        counts = [self.counts.get(cid, 0) for cid in sorted(self.channels)]
        compression = next((c.compression for c in self.chunks if c.compression), '')
        return bag_metadata.build_metadata(file_name, topics, counts, self.start_ns,
                                           self.end_ns, compression)


@dataclass
class RepairReport:
    """What :func:`repair_bag` did.

    Attributes:
        file: The MCAP file.
        was_complete: The file was whole already.
        cut_bytes: Bytes of an incomplete last record that were removed.
        messages: Messages per topic in the repaired bag.
        duration_s: Time from the first to the last message.
        chunks: Chunks in the file.
        wrote_metadata: ``metadata.yaml`` was (re)written.
        problems: Why the data section ended early.
    """

    file: Path
    was_complete: bool
    cut_bytes: int
    messages: dict[str, int]
    duration_s: float
    chunks: int
    wrote_metadata: bool
    problems: list[str]


def _scan_chunk(scan: McapScan, view: View, pos: int, end: int) -> str | None:
    """Validate one chunk record and add it to ``scan``; an error text when it is bad."""
    try:
        start, stop, size, crc, compression, stored = rec.parse_chunk(view[pos + 9:end])
        records = rec.decompress(stored, compression)
        if len(records) != size:
            return f'chunk at {pos}: expected {size} uncompressed bytes, got {len(records)}'
        if crc and zlib.crc32(records) != crc:
            return f'chunk at {pos}: CRC mismatch'
        index: dict[int, list[tuple[int, int]]] = defaultdict(list)
        for cid, log_time, offset, _ in rec.iter_messages(records):
            index[cid].append((log_time, offset))
    except (ValueError, struct.error, UnicodeDecodeError) as exc:
        return f'chunk at {pos}: {exc}'
    info = rec.ChunkInfo(start, stop, pos, end - pos, {}, 0, compression, len(stored), size,
                         {c: len(v) for c, v in index.items()})
    scan.chunks.append(info)
    for cid, entries in index.items():
        scan.counts[cid] += len(entries)
    if index:
        scan.start_ns = min(scan.start_ns, start)
        scan.end_ns = max(scan.end_ns, stop)
    scan.missing_index = dict(index) if index else None
    return None


def _scan_record(scan: McapScan, view: View, opcode: int, pos: int, end: int) -> str | None:
    """Account for one whole record; an error text when it is bad."""
    content = view[pos + 9:end]
    try:
        if opcode == rec.OP_SCHEMA:
            schema_id, name, _, _ = rec.parse_schema(content)
            scan.schemas[schema_id] = bytes(view[pos:end])
            scan.schema_names[schema_id] = name
        elif opcode == rec.OP_CHANNEL:
            cid, schema_id, topic, _, meta = rec.parse_channel(content)
            scan.channels[cid] = (schema_id, topic, meta)
            scan.channel_records[cid] = bytes(view[pos:end])
        elif opcode == rec.OP_CHUNK:
            return _scan_chunk(scan, view, pos, end)
        elif opcode == rec.OP_MESSAGE_INDEX:
            if not scan.chunks:
                return f'message index at {pos} without a chunk'
            (cid,) = struct.unpack_from('<H', content, 0)
            last = scan.chunks[-1]
            last.index_offsets[cid] = pos
            last.index_length += end - pos
            if scan.missing_index is not None and set(last.index_offsets) >= set(
                    scan.missing_index):
                scan.missing_index = None
        elif opcode == rec.OP_MESSAGE:
            cid, _, log_time, _ = struct.unpack_from('<HIQQ', content, 0)
            scan.counts[cid] += 1
            scan.start_ns = min(scan.start_ns, log_time)
            scan.end_ns = max(scan.end_ns, log_time)
        elif opcode == rec.OP_METADATA:
            (n,) = struct.unpack_from('<I', content, 0)
            scan.metadata_record = (pos, end - pos, bytes(content[4:4 + n]).decode())
    except (ValueError, struct.error, UnicodeDecodeError) as exc:
        return f'record 0x{opcode:02x} at {pos}: {exc}'
    return None


def scan_mcap(path: str | Path) -> McapScan:
    """Walk an MCAP file's data section (see the module docstring).

    Raises:
        BagError: When the file is empty or not an MCAP file.
    """
    path = Path(path)
    size = path.stat().st_size
    if size < len(rec.MAGIC) + 9:
        raise BagError(f'{path}: expected an MCAP file, got {size} bytes (the writer died '
                       'before its header; nothing was recorded)')
    scan = McapScan(size=size)
    with path.open('rb') as f, mmap.mmap(f.fileno(), 0, access=mmap.ACCESS_READ) as view:
        if view[:8] != rec.MAGIC:
            raise BagError(f'{path}: expected the MCAP magic, got {bytes(view[:8])!r}')
        pos = 8
        while True:
            if pos + 9 > size:
                if pos < size:
                    scan.problems.append(f'{size - pos} bytes of an incomplete record at {pos}')
                break
            opcode, length = rec.PREFIX.unpack_from(view, pos)
            end = pos + 9 + length
            if opcode == 0 or opcode > 0x0F:
                scan.problems.append(f'invalid opcode 0x{opcode:02x} at {pos}')
                break
            if end > size:
                scan.problems.append(f'record 0x{opcode:02x} at {pos} needs {length} bytes, '
                                     f'{size - pos - 9} are left')
                break
            if opcode in (rec.OP_DATA_END, rec.OP_FOOTER):
                scan.complete = _has_footer(view, pos, size)
                break
            problem = _scan_record(scan, view, opcode, pos, end)
            if problem is not None:
                scan.problems.append(problem)
                break
            pos = end
        scan.valid_end = pos
    if scan.missing_index is not None:
        scan.valid_end = scan.chunks[-1].offset + scan.chunks[-1].length
    return scan


def _has_footer(view: View, data_end: int, size: int) -> bool:
    if size - data_end < rec.FOOTER_SIZE or view[size - 8:size] != rec.MAGIC:
        return False
    opcode, length = rec.PREFIX.unpack_from(view, size - rec.FOOTER_SIZE)
    if opcode != rec.OP_FOOTER or length != 20:
        return False
    (summary_start,) = struct.unpack_from('<Q', view, size - rec.FOOTER_SIZE + 9)
    return summary_start == 0 or data_end <= summary_start <= size - rec.FOOTER_SIZE


def find_mcap_file(bag: str | Path) -> Path:
    """The MCAP file of a bag directory (or the file itself).

    Raises:
        BagError: When there is none or more than one.
    """
    bag = Path(bag)
    if bag.is_file():
        return bag
    files = sorted(bag.glob('*.mcap')) if bag.is_dir() else []
    if len(files) != 1:
        raise BagError(f'{bag}: expected a bag directory with one .mcap file, got '
                       f'{[f.name for f in files] if bag.is_dir() else "no such directory"}')
    return files[0]


def repair_bag(bag: str | Path, *, rewrite_metadata: bool = False) -> RepairReport:
    """Make a bag whole again (see the module docstring).

    Args:
        bag: Bag directory (or its MCAP file).
        rewrite_metadata: Rebuild ``metadata.yaml`` even when the file was complete.

    Returns:
        What was found and done.

    Raises:
        BagError: When the file is not an MCAP file.
    """
    path = find_mcap_file(bag)
    scan = scan_mcap(path)
    meta_path = path.parent / bag_metadata.METADATA_FILE
    cut = 0
    if not scan.complete:
        cut = scan.size - scan.valid_end
        _finish(path, scan)
    wrote = False
    if not scan.complete or rewrite_metadata or not meta_path.exists():
        bag_metadata.write_metadata(path.parent, scan.metadata(path.name))
        wrote = True
    duration = max(0, scan.end_ns - scan.start_ns) * 1e-9 if scan.chunks else 0.0
    return RepairReport(path, scan.complete, cut, scan.topic_counts(), duration,
                        len(scan.chunks), wrote, scan.problems)


def _finish(path: Path, scan: McapScan) -> None:
    """Cut ``path`` at ``scan.valid_end`` and append indexes, Data End, summary and footer."""
    with path.open('r+b') as f:
        f.truncate(scan.valid_end)
        f.seek(scan.valid_end)
        offset = scan.valid_end
        tail = bytearray()
        if scan.missing_index is not None:
            last = scan.chunks[-1]
            for cid in sorted(scan.missing_index):
                entries = b''.join(struct.pack('<QQ', t, o) for t, o in scan.missing_index[cid])
                index = rec.record(rec.OP_MESSAGE_INDEX,
                                   struct.pack('<HI', cid, len(entries)) + entries)
                last.index_offsets[cid] = offset + len(tail)
                tail += index
            last.index_length = len(tail)
        tail += rec.record(rec.OP_DATA_END, b'\0\0\0\0')
        start, end = (scan.start_ns, scan.end_ns) if scan.chunks else (0, 0)
        tail += rec.summary_bytes(
            offset + len(tail), [scan.schemas[k] for k in sorted(scan.schemas)],
            [scan.channel_records[k] for k in sorted(scan.channel_records)], scan.chunks,
            scan.metadata_record, dict(scan.counts), start, end)
        f.write(tail)
        f.flush()
        os.fsync(f.fileno())
