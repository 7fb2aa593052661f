"""rosbag2 ``metadata.yaml`` (version 9) of a one-file MCAP bag, and QoS conversions.

Written by the bag writer on close and rebuilt from the MCAP file by ``dobhsmic bag repair``
(``ros2 bag reindex``). rosbags and ``ros2 bag info`` read it; each topic's
``offered_qos_profiles`` equals the Channel record's ``offered_qos_profiles`` metadata (the
same YAML text), as rosbag2 writes them.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
import os
from pathlib import Path
from typing import Any

import yaml

BAG_VERSION = 9
METADATA_FILE = 'metadata.yaml'
_ZERO = {'sec': 0, 'nsec': 0}
_HISTORY = {0: 'system_default', 1: 'keep_last', 2: 'keep_all', 3: 'unknown'}
_RELIABILITY = {0: 'system_default', 1: 'reliable', 2: 'best_effort', 3: 'unknown',
                4: 'best_available'}
_DURABILITY = {0: 'system_default', 1: 'transient_local', 2: 'volatile', 3: 'unknown',
               4: 'best_available'}
_LIVELINESS = {0: 'system_default', 1: 'automatic', 2: 'manual_by_node', 3: 'manual_by_topic',
               4: 'unknown',
               5: 'best_available'}


@dataclass(frozen=True)
class TopicInfo:
    """One bag connection as ``metadata.yaml`` lists it.

    Attributes:
        name: Topic name.
        type: ``pkg/msg/Type``.
        offered_qos_profiles: QoS of the publishers, v9 dictionaries.
        type_description_hash: ``RIHS01_...`` or ``''``.
        serialization_format: Always ``cdr`` here.
    """

    name: str
    type: str
    offered_qos_profiles: tuple[dict[str, Any], ...] = ()
    type_description_hash: str = ''
    serialization_format: str = 'cdr'

    def qos_yaml(self) -> str:
        """The ``offered_qos_profiles`` text of the MCAP Channel record."""
        if not self.offered_qos_profiles:
            return ''
        return yaml.safe_dump(list(self.offered_qos_profiles), sort_keys=False).strip()


def _duration(ns: int) -> dict[str, int]:
    # As rosbag2 writes them: 0 = unspecified, 2**63 - 1 ns = infinite (9223372036 s).
    ns = min(max(int(ns), 0), 0x7FFFFFFFFFFFFFFF)
    return {'sec': ns // 1_000_000_000, 'nsec': ns % 1_000_000_000}


def qos_from_rclpy(profile: Any) -> dict[str, Any]:
    """One rclpy ``QoSProfile`` (a publisher's offered QoS) as a v9 dictionary."""
    return {
        'history': _HISTORY.get(int(profile.history), 'unknown'),
        'depth': int(profile.depth),
        'reliability': _RELIABILITY.get(int(profile.reliability), 'unknown'),
        'durability': _DURABILITY.get(int(profile.durability), 'unknown'),
        'deadline': _duration(int(profile.deadline.nanoseconds)),
        'lifespan': _duration(int(profile.lifespan.nanoseconds)),
        'liveliness': _LIVELINESS.get(int(profile.liveliness), 'unknown'),
        'liveliness_lease_duration': _duration(int(profile.liveliness_lease_duration.nanoseconds)),
        'avoid_ros_namespace_conventions': bool(profile.avoid_ros_namespace_conventions),
    }


def default_qos(reliable: bool = True, depth: int = 10) -> dict[str, Any]:
    """The QoS recorded for a topic whose publishers are not known (a volatile profile)."""
    return {'history': 'keep_last', 'depth': depth,
            'reliability': 'reliable' if reliable else 'best_effort',
            'durability': 'volatile', 'deadline': dict(_ZERO),
            'lifespan': dict(_ZERO), 'liveliness': 'automatic',
            'liveliness_lease_duration': dict(_ZERO),
            'avoid_ros_namespace_conventions': False}


def parse_qos_yaml(text: str) -> tuple[dict[str, Any], ...]:
    """The profiles of a Channel record's ``offered_qos_profiles`` text."""
    if not text.strip():
        return ()
    loaded = yaml.safe_load(text)
    return tuple(loaded) if isinstance(loaded, list) else ()


def build_metadata(file_name: str, topics: Sequence[TopicInfo], counts: Sequence[int],
                   start_ns: int, end_ns: int, compression: str = '') -> dict[str, Any]:
    """The ``metadata.yaml`` content.

    Args:
        file_name: The MCAP file's name inside the bag directory.
        topics: Connections, in channel order.
        counts: Messages per connection.
        start_ns: Earliest message time.
        end_ns: Latest message time.
        compression: Chunk compression (storage-level: not a rosbag2 compression mode).

    Returns:
        ``{'rosbag2_bagfile_information': {...}}``.
    """
    total = int(sum(counts))
    start = int(start_ns) if total else 0
    duration = max(0, int(end_ns) - int(start_ns)) if total else 0
    return {'rosbag2_bagfile_information': {
        'version': BAG_VERSION,
        'storage_identifier': 'mcap',
        'relative_file_paths': [file_name],
        'duration': {'nanoseconds': duration},
        'starting_time': {'nanoseconds_since_epoch': start},
        'message_count': total,
        'topics_with_message_count': [
            {'topic_metadata': {'name': t.name, 'type': t.type,
                                'serialization_format': t.serialization_format,
                                'offered_qos_profiles': list(t.offered_qos_profiles),
                                'type_description_hash': t.type_description_hash},
             'message_count': int(n)}
            for t, n in zip(topics, counts)],
        'compression_format': '',
        'compression_mode': '',
        'files': [{'path': file_name, 'starting_time': {'nanoseconds_since_epoch': start},
                   'duration': {'nanoseconds': duration}, 'message_count': total}],
        'custom_data': {'dobhsmic.chunk_compression': compression} if compression else None,
        'ros_distro': 'jazzy',
    }}


def metadata_text(metadata: Mapping[str, Any]) -> str:
    """The YAML text of a metadata dictionary."""
    return yaml.safe_dump(dict(metadata), sort_keys=False)


def write_metadata(bag_dir: Path, metadata: Mapping[str, Any]) -> Path:
    """Write ``bag_dir/metadata.yaml`` atomically (temporary file, fsync, rename)."""
    path = Path(bag_dir) / METADATA_FILE
    tmp = path.with_suffix('.yaml.tmp')
    with tmp.open('w', encoding='utf-8') as f:
        f.write(metadata_text(metadata))
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)
    return path
