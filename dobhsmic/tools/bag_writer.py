"""Crash-safe rosbag2 MCAP bag writer (the one bag writer of dobhsmic).

A bag directory ``BAG/`` with ``BAG_0.mcap`` and, once closed, ``metadata.yaml`` (rosbag2
version 9, what ``ros2 bag info/play``, rosbags and the ``mcap`` tools read). Unlike a writer
that keeps everything until ``close()``, this one bounds what a crash can lose:

- Schemas and channels are written to the file the moment a connection is added.
- Messages are collected in a chunk that is closed (zstd-compressed, CRC32) and written with
  its message indexes once it holds ``chunk_size_bytes`` or its first message is
  ``flush_interval_s`` old. That age is checked on every write and by a background thread
  every ``flush_interval_s / 4`` (so a writer whose caller stops writing, or is busy elsewhere,
  still flushes); every chunk is flushed to the operating system at once (a SIGKILL then loses
  at most the open chunk: the messages of the last ``flush_interval_s`` and a little
  scheduling delay) and fsynced every ``fsync_interval_s`` by the same thread (a power loss
  loses at most that much more; a slow disk never stalls the writing thread).
- ``close()`` writes the summary, the footer and ``metadata.yaml``; a file whose writer died
  before that is made whole again by :func:`dobhsmic.tools.bag_repair.repair_bag`
  (``dobhsmic bag repair BAG``).

The API follows ``rosbags.rosbag2.Writer``::

    with BagWriter('out/run_bag') as bag:
        conn = bag.add_connection('/joint_states', 'sensor_msgs/msg/JointState')
        bag.write(conn, stamp_ns, cdr_bytes)

Thread-safe: one lock around every file operation.
"""

from __future__ import annotations

from collections import defaultdict
from collections.abc import Callable
from dataclasses import dataclass
import functools
import os
from pathlib import Path
import threading
import time
from typing import Any

from dobhsmic.core.errors import DobhsmicError
from dobhsmic.tools import bag_metadata, mcap_records as rec

DEFAULT_CHUNK_SIZE_BYTES = 768 * 1024
DEFAULT_FLUSH_INTERVAL_S = 0.25
DEFAULT_FSYNC_INTERVAL_S = 2.0
LIBRARY = 'dobhsmic bag_writer'


class BagError(DobhsmicError):
    """A bag could not be written, read or repaired."""


@dataclass(frozen=True)
class BagConnection:
    """A topic of an open bag (returned by :meth:`BagWriter.add_connection`).

    Attributes:
        id: MCAP channel id (1-based, order of addition).
        topic: Topic name.
        msgtype: ``pkg/msg/Type``.
    """

    id: int
    topic: str
    msgtype: str


def bag_file_name(bag_dir: Path) -> str:
    """The MCAP file name inside a bag directory (rosbag2's ``NAME_0.mcap``)."""
    name = bag_dir.name
    return f'{name[:-5] if name.endswith(".mcap") else name}_0.mcap'


@functools.lru_cache(maxsize=1)
def default_typestore() -> Any:
    """The rosbags Jazzy typestore, loaded once per process (about 0.1 s, more when loaded)."""
    from rosbags.typesys import Stores, get_typestore

    return get_typestore(Stores.ROS2_JAZZY)


def message_definition(msgtype: str, typestore: Any = None) -> tuple[str, str, str]:
    """``(encoding, definition text, RIHS01 hash)`` of a message type from a rosbags typestore.

    An unknown type gives ``('', '', '')`` (the messages stay readable as raw CDR).
    """
    if typestore is None:
        typestore = default_typestore()
    try:
        text, _ = typestore.generate_msgdef(msgtype, ros_version=2)
        digest = typestore.hash_rihs01(msgtype)
    except Exception:  # noqa: BLE001 - any lookup failure: no definition
        return '', '', ''
    encoding = 'ros2idl' if text.startswith('=' * 80 + '\nIDL: ') else 'ros2msg'
    return encoding, text, digest


class BagWriter:
    """Write one rosbag2 MCAP bag, crash-safe (see the module docstring).

    Args:
        path: Bag directory to create (must not exist; its parent is created).
        compression: Chunk compression, ``'zstd'`` or ``''``.
        chunk_size_bytes: Close a chunk once its records reach this size.
        flush_interval_s: Close a chunk once its first message is this old (bounds the loss
            on SIGKILL).
        fsync_interval_s: fsync the file at most this often (bounds the loss on power loss).
        clock: Monotonic clock for the chunk age, s (tests pass a manual one).
    """

    def __init__(self, path: str | Path, *, compression: str = 'zstd',
                 chunk_size_bytes: int = DEFAULT_CHUNK_SIZE_BYTES,
                 flush_interval_s: float = DEFAULT_FLUSH_INTERVAL_S,
                 fsync_interval_s: float = DEFAULT_FSYNC_INTERVAL_S,
                 clock: Callable[[], float] = time.monotonic) -> None:
        if compression not in ('', 'zstd'):
            raise BagError(f'compression: expected "" or "zstd", got {compression!r}')
        if chunk_size_bytes < 1 or flush_interval_s <= 0 or fsync_interval_s <= 0:
            raise BagError('chunk_size_bytes, flush_interval_s, fsync_interval_s: expected > 0, '
                           f'got {chunk_size_bytes}, {flush_interval_s}, {fsync_interval_s}')
        self.path = Path(path)
        self.file_path = self.path / bag_file_name(self.path)
        self.compression = compression
        self.chunk_size_bytes = int(chunk_size_bytes)
        self.flush_interval_s = float(flush_interval_s)
        self.fsync_interval_s = float(fsync_interval_s)
        self._clock = clock
        self.connections: list[BagConnection] = []
        self.topics: list[bag_metadata.TopicInfo] = []
        self.counts: dict[int, int] = {}
        self.on_disk: dict[int, int] = {}
        self.start_ns = 2**63 - 1
        self.end_ns = 0
        self.chunks_written = 0
        self._lock = threading.Lock()
        self._file: Any = None
        self._closed = False
        self._schemas: dict[str, int] = {}
        self._schema_records: list[bytes] = []
        self._channel_records: list[bytes] = []
        self._chunks: list[rec.ChunkInfo] = []
        self._offset = 0
        self._background: threading.Thread | None = None
        self._background_stop = threading.Event()
        self._records = bytearray()
        self._index: dict[int, list[tuple[int, int]]] = defaultdict(list)
        self._chunk_start = 2**63 - 1
        self._chunk_end = 0
        self._first_write: float | None = None  # clock time of the open chunk's 1st message

    # ------------------------------------------------------------------ life cycle

    def open(self) -> BagWriter:
        """Create the bag directory and the MCAP file (magic and header, flushed).

        Raises:
            BagError: When the bag path exists already.
        """
        if self.path.exists():
            raise BagError(f'bag path: expected a new path, got existing {self.path}')
        self.path.mkdir(parents=True)
        self._file = self.file_path.open('xb')
        self._append(rec.MAGIC + rec.header_record(LIBRARY))
        self._sync(force=True)
        self._background = threading.Thread(target=self._background_loop,
                                            name='dobhsmic-bag-flush', daemon=True)
        self._background.start()
        return self

    def __enter__(self) -> BagWriter:
        return self.open()

    def __exit__(self, *exc: object) -> None:
        self.close()

    @property
    def is_open(self) -> bool:
        """True between :meth:`open` and :meth:`close`."""
        return self._file is not None and not self._closed

    # ------------------------------------------------------------------ content

    def add_connection(self, topic: str, msgtype: str, *, typestore: Any = None,
                       offered_qos_profiles: Any = (), msgdef: str | None = None,
                       msgdef_encoding: str = 'ros2msg', type_hash: str = '') -> BagConnection:
        """Add a topic; its schema and channel records reach the file at once.

        Args:
            topic: Topic name.
            msgtype: ``pkg/msg/Type``.
            typestore: rosbags typestore for the message definition (default: Jazzy).
            offered_qos_profiles: v9 QoS dictionaries of the publishers
                (:func:`dobhsmic.tools.bag_metadata.qos_from_rclpy`).
            msgdef: Message definition text, instead of the typestore's.
            msgdef_encoding: Encoding of ``msgdef``.
            type_hash: RIHS01 hash with ``msgdef``.

        Returns:
            The connection to pass to :meth:`write`.
        """
        with self._lock:
            self._require_open()
            if msgdef is None:
                msgdef_encoding, msgdef, type_hash = message_definition(msgtype, typestore)
            records = b''
            if msgtype not in self._schemas:
                self._schemas[msgtype] = len(self._schemas) + 1
                schema = rec.schema_record(self._schemas[msgtype], msgtype, msgdef_encoding,
                                           msgdef)
                self._schema_records.append(schema)
                records += schema
            info = bag_metadata.TopicInfo(topic, msgtype, tuple(offered_qos_profiles),
                                          type_hash)
            conn = BagConnection(len(self.connections) + 1, topic, msgtype)
            meta = {'offered_qos_profiles': info.qos_yaml(), 'topic_type_hash': type_hash}
            channel = rec.channel_record(conn.id, self._schemas[msgtype], topic, 'cdr', meta)
            self._channel_records.append(channel)
            self.connections.append(conn)
            self.topics.append(info)
            self.counts[conn.id] = 0
            self.on_disk[conn.id] = 0
            self._append(records + channel)
            self._file.flush()
            return conn

    def write(self, connection: BagConnection, log_time_ns: int, data: bytes | memoryview,
              publish_time_ns: int | None = None) -> None:
        """Append one serialized (CDR) message.

        Args:
            connection: From :meth:`add_connection`.
            log_time_ns: Bag timestamp (receive time).
            data: The serialized message.
            publish_time_ns: Send time (default: ``log_time_ns``).
        """
        t = int(log_time_ns)
        with self._lock:
            self._require_open()
            n = self.counts.get(connection.id)
            if n is None:
                raise BagError(f'connection: expected one of this bag, got {connection}')
            offset = len(self._records)
            self._records += rec.message_record(connection.id, n, t,
                                                t if publish_time_ns is None
                                                else int(publish_time_ns), bytes(data))
            self._index[connection.id].append((t, offset))
            self.counts[connection.id] = n + 1
            self._chunk_start = min(self._chunk_start, t)
            self._chunk_end = max(self._chunk_end, t)
            now = self._clock()
            if self._first_write is None:
                self._first_write = now
            if (len(self._records) >= self.chunk_size_bytes
                    or now - self._first_write >= self.flush_interval_s):
                self._close_chunk()

    def flush_if_due(self) -> None:
        """Write the open chunk if its first message is ``flush_interval_s`` old.

        The background thread calls it every ``flush_interval_s / 4``; callers may too.
        """
        with self._lock:
            if (self.is_open and self._first_write is not None
                    and self._clock() - self._first_write >= self.flush_interval_s):
                self._close_chunk()

    def flush(self) -> None:
        """Write the open chunk now and fsync."""
        with self._lock:
            if self.is_open:
                self._close_chunk()
                self._sync(force=True)

    def close(self) -> dict[str, int]:
        """Write the last chunk, the summary, the footer and ``metadata.yaml`` (idempotent).

        Returns:
            Messages written per topic.
        """
        with self._lock:
            if self._file is not None and not self._closed:
                self._close_chunk()
                meta = self.metadata()
                body = rec.string('rosbag2') + rec.string_map(
                    {'serialized_metadata': bag_metadata.metadata_text(
                        meta['rosbag2_bagfile_information'])})
                meta_offset = self._offset
                meta_record = rec.record(rec.OP_METADATA, body)
                self._append(meta_record + rec.record(rec.OP_DATA_END, b'\0\0\0\0'))
                start, end = (self.start_ns, self.end_ns) if self._chunks else (0, 0)
                self._append(rec.summary_bytes(
                    self._offset, self._schema_records, self._channel_records, self._chunks,
                    (meta_offset, len(meta_record), 'rosbag2'), self.counts, start, end))
                self._background_stop.set()
                self._sync(force=True)
                self._file.close()
                self._closed = True
                bag_metadata.write_metadata(self.path, meta)
            return self.topic_counts()

    # ------------------------------------------------------------------ reporting

    def topic_counts(self) -> dict[str, int]:
        """Messages written (or pending in the open chunk) per topic."""
        return self._per_topic(self.counts)

    def on_disk_counts(self) -> dict[str, int]:
        """Messages in written chunks per topic (what a SIGKILL now would leave)."""
        return self._per_topic(self.on_disk)

    def _per_topic(self, counts: dict[int, int]) -> dict[str, int]:
        out: dict[str, int] = {}
        for conn in list(self.connections):
            out[conn.topic] = out.get(conn.topic, 0) + counts.get(conn.id, 0)
        return out

    def metadata(self) -> dict[str, Any]:
        """The ``metadata.yaml`` content for what has been written so far."""
        return bag_metadata.build_metadata(
            self.file_path.name, self.topics, [self.counts[c.id] for c in self.connections],
            self.start_ns, self.end_ns, self.compression)

    # ------------------------------------------------------------------ internals

    def _require_open(self) -> None:
        if self._file is None or self._closed:
            raise BagError(f'bag {self.path}: expected an open writer, got a '
                           f'{"closed" if self._closed else "never opened"} one')

    def _new_chunk(self) -> None:
        self._records = bytearray()
        self._index = defaultdict(list)
        self._chunk_start = 2**63 - 1
        self._chunk_end = 0
        self._first_write = None

    def _close_chunk(self) -> None:
        if not self._index:
            return
        data, info = rec.chunk_bytes(bytes(self._records), self._chunk_start, self._chunk_end,
                                     self.compression, self._index, self._offset)
        self.start_ns = min(self.start_ns, self._chunk_start)
        self.end_ns = max(self.end_ns, self._chunk_end)
        self._append(data)
        self._chunks.append(info)
        self.chunks_written += 1
        for cid, entries in self._index.items():
            self.on_disk[cid] += len(entries)
        self._new_chunk()
        self._sync()

    def _append(self, data: bytes) -> None:
        self._file.write(data)
        self._offset += len(data)

    def _sync(self, force: bool = False) -> None:
        """Hand the written bytes to the OS; fsync now (``force``) or leave it to the thread."""
        self._file.flush()
        if force:
            os.fsync(self._file.fileno())

    def _background_loop(self) -> None:
        """Close a due chunk every ``flush_interval_s / 4``; fsync every ``fsync_interval_s``."""
        fd = os.dup(self._file.fileno())  # stays valid however the writer closes its file
        next_fsync = time.monotonic() + self.fsync_interval_s
        try:
            while not self._background_stop.wait(self.flush_interval_s / 4):
                self.flush_if_due()
                if time.monotonic() >= next_fsync:
                    next_fsync = time.monotonic() + self.fsync_interval_s
                    os.fsync(fd)  # outside the lock: a slow disk never stalls the writer
        finally:
            os.close(fd)
