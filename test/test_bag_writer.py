"""dobhsmic.tools.bag_writer and bag_repair: crash-safe MCAP bags, read by rosbags and mcap."""

from __future__ import annotations

from pathlib import Path
import random
import shutil
import time
from typing import Any

import pytest
import yaml

from dobhsmic.tools import bag
from dobhsmic.tools.bag_repair import repair_bag, scan_mcap
from dobhsmic.tools.bag_writer import BagError, BagWriter

WRENCH = 'geometry_msgs/msg/WrenchStamped'
ARRAY = 'std_msgs/msg/Float64MultiArray'


@pytest.fixture(scope='module')
def store() -> Any:
    from rosbags.typesys import Stores, get_typestore

    return get_typestore(Stores.ROS2_JAZZY)


def _wrench(store: Any, i: int) -> bytes:
    t = store.types
    vec = t['geometry_msgs/msg/Vector3']
    msg = t[WRENCH](header=t['std_msgs/msg/Header'](
        stamp=t['builtin_interfaces/msg/Time'](sec=i, nanosec=0), frame_id='tool0'),
        wrench=t['geometry_msgs/msg/Wrench'](force=vec(x=0.0, y=0.0, z=-1.5 * i),
                                            torque=vec(x=0.0, y=0.0, z=0.0)))
    return bytes(store.serialize_cdr(msg, WRENCH))


def _array(store: Any, i: int) -> bytes:
    import numpy as np

    t = store.types
    layout = t['std_msgs/msg/MultiArrayLayout'](dim=[], data_offset=0)
    msg = t[ARRAY](layout=layout, data=np.array([float(i), 2.0 * i]))
    return bytes(store.serialize_cdr(msg, ARRAY))


def _write_bag(store: Any, path: Path, n: int, **kwargs: Any) -> BagWriter:
    """Write ``n`` wrenches on /w, from n/2 arrays on /a (a late topic), 1 ms apart."""
    w = BagWriter(path, chunk_size_bytes=kwargs.pop('chunk_size_bytes', 2048), **kwargs).open()
    cw = w.add_connection('/w', WRENCH, typestore=store)
    ca = None
    for i in range(n):
        w.write(cw, 1_000_000_000 + 1_000_000 * i, _wrench(store, i))
        if i == n // 2:
            ca = w.add_connection('/a', ARRAY, typestore=store)
        if ca is not None:
            w.write(ca, 1_000_000_000 + 1_000_000 * i, _array(store, i))
    return w


def read_rosbags(path: Path, store: Any) -> dict[str, list[int]]:
    """Per topic, the message index each message carries (rosbags reader)."""
    from rosbags.rosbag2 import Reader

    out: dict[str, list[int]] = {}
    with Reader(path) as reader:
        for conn, _, raw in reader.messages():
            msg = store.deserialize_cdr(raw, conn.msgtype)
            i = msg.header.stamp.sec if conn.msgtype == WRENCH else int(msg.data[0])
            out.setdefault(conn.topic, []).append(i)
        counts = {c.topic: c.msgcount for c in reader.connections if c.msgcount}
    assert counts == {t: len(v) for t, v in out.items()}
    return out


def read_mcap(path: Path) -> dict[str, int]:
    """Per topic, the number of messages (``mcap`` reader, through the summary)."""
    from mcap.reader import make_reader

    out: dict[str, int] = {}
    with next(path.glob('*.mcap')).open('rb') as f:
        reader = make_reader(f)
        for _, channel, _ in reader.iter_messages():
            out[channel.topic] = out.get(channel.topic, 0) + 1
        stats = reader.get_summary().statistics
    assert stats.message_count == sum(out.values())
    return out


def test_closed_bag_is_read_by_rosbags_and_mcap(tmp_path: Path, store: Any) -> None:
    w = _write_bag(store, tmp_path / 'bag', 400)
    assert w.close() == {'/w': 400, '/a': 200}
    assert w.close() == {'/w': 400, '/a': 200}  # idempotent
    got = read_rosbags(tmp_path / 'bag', store)
    assert got == {'/w': list(range(400)), '/a': list(range(200, 400))}
    assert read_mcap(tmp_path / 'bag') == {'/w': 400, '/a': 200}
    meta = yaml.safe_load((tmp_path / 'bag' / 'metadata.yaml').read_text())
    info = meta['rosbag2_bagfile_information']
    assert info['version'] == 9 and info['storage_identifier'] == 'mcap'
    assert info['relative_file_paths'] == ['bag_0.mcap']
    assert info['message_count'] == 600
    assert info['duration']['nanoseconds'] == 399 * 1_000_000
    assert info['starting_time']['nanoseconds_since_epoch'] == 1_000_000_000
    assert w.chunks_written > 10  # the 2 KiB chunk size was applied
    with pytest.raises(BagError, match='expected an open writer'):
        w.write(w.connections[0], 0, b'')
    with pytest.raises(BagError, match='expected a new path'):
        BagWriter(tmp_path / 'bag').open()


class ManualClock:
    """A monotonic clock that moves only when told (deterministic chunk ages)."""

    def __init__(self) -> None:
        self.now_s = 100.0

    def __call__(self) -> float:
        return self.now_s


def test_open_chunk_reaches_the_file_after_the_flush_interval(tmp_path: Path,
                                                              store: Any) -> None:
    """Without another write or call: the writer's own thread writes the due chunk."""
    clock = ManualClock()
    w = BagWriter(tmp_path / 'bag', flush_interval_s=0.04, clock=clock).open()
    conn = w.add_connection('/w', WRENCH, typestore=store)
    silent = w.add_connection('/silent', ARRAY, typestore=store)  # never gets a message
    size0 = w.file_path.stat().st_size  # header, schemas and channels are on disk already
    assert size0 > 100 and len(scan_mcap(w.file_path).channels) == 2
    clock.now_s += 10.0  # the age counts from the chunk's first message, not from open()
    w.write(conn, 1, _wrench(store, 1))
    time.sleep(0.2)  # 20 background checks
    assert w.file_path.stat().st_size == size0  # still in the open chunk: 0 s old
    assert w.on_disk_counts() == {'/w': 0, '/silent': 0} and w.topic_counts()['/w'] == 1
    clock.now_s += 0.039
    time.sleep(0.2)
    assert w.file_path.stat().st_size == size0  # 39 ms old
    clock.now_s += 0.002
    deadline = time.monotonic() + 30.0
    while w.file_path.stat().st_size == size0 and time.monotonic() < deadline:
        time.sleep(0.01)
    assert w.on_disk_counts() == {'/w': 1, '/silent': 0}
    # What a SIGKILL now leaves: the message and the silent topic, reported with 0.
    shutil.copy(w.file_path, tmp_path / 'copy.mcap')
    scan = scan_mcap(tmp_path / 'copy.mcap')
    assert scan.topic_counts() == {'/w': 1, '/silent': 0} and not scan.complete
    w.write(silent, 2, _array(store, 2))
    w.close()
    assert scan_mcap(w.file_path).complete
    victim = tmp_path / 'victim'
    victim.mkdir()
    shutil.copy(tmp_path / 'copy.mcap', victim / 'victim_0.mcap')
    report = repair_bag(victim)
    assert report.messages == {'/w': 1, '/silent': 0}
    meta = yaml.safe_load((victim / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    assert {t['topic_metadata']['name']: t['message_count']
            for t in meta['topics_with_message_count']} == {'/w': 1, '/silent': 0}
    assert read_mcap(victim) == {'/w': 1} and read_rosbags(victim, store) == {'/w': [1]}


def test_repair_keeps_every_whole_chunk_at_any_cut(tmp_path: Path, store: Any) -> None:
    """A writer that died at any byte: the repaired bag holds a prefix of whole chunks."""
    w = _write_bag(store, tmp_path / 'full', 300)
    w.close()
    data = w.file_path.read_bytes()
    full = scan_mcap(w.file_path).chunks
    chunk_ends = sorted(c.offset + c.length for c in full)
    rng = random.Random(11)
    cuts = sorted(rng.sample(range(200, len(data)), 25)) + chunk_ends[3:5]
    for cut in cuts:
        bag_dir = tmp_path / f'cut{cut}'
        bag_dir.mkdir()
        (bag_dir / w.file_path.name).write_bytes(data[:cut])
        with pytest.raises(Exception):  # noqa: B017 - the unrepaired file is refused
            read_rosbags(bag_dir, store)
        report = repair_bag(bag_dir)
        got = read_rosbags(bag_dir, store)
        n_w = len(got.get('/w', []))
        whole = [c for c in full if c.offset + c.length <= cut]
        assert report.chunks == len(whole), cut
        assert sum(len(v) for v in got.values()) == sum(sum(c.counts.values()) for c in whole)
        # A prefix, in order, nothing duplicated; what was in the whole chunks is kept.
        assert got.get('/w', []) == list(range(n_w)), cut
        assert got.get('/a', []) == list(range(150, 150 + len(got.get('/a', [])))), cut
        assert read_mcap(bag_dir) == {t: len(v) for t, v in got.items()}, cut
        assert {t: n for t, n in report.messages.items() if n} == {
            t: len(v) for t, v in got.items()}, cut
        second = repair_bag(bag_dir)
        assert second.was_complete and not second.wrote_metadata


def test_repair_of_a_complete_bag_changes_nothing(tmp_path: Path, store: Any) -> None:
    w = _write_bag(store, tmp_path / 'bag', 50)
    w.close()
    before = w.file_path.read_bytes()
    (tmp_path / 'bag' / 'metadata.yaml').unlink()
    report = repair_bag(tmp_path / 'bag')
    assert report.was_complete and report.wrote_metadata and report.cut_bytes == 0
    assert w.file_path.read_bytes() == before
    assert read_rosbags(tmp_path / 'bag', store)['/w'] == list(range(50))


def test_repair_cuts_garbage_and_regenerates_missing_indexes(tmp_path: Path,
                                                             store: Any) -> None:
    w = _write_bag(store, tmp_path / 'bag', 100, chunk_size_bytes=10**9,
                   flush_interval_s=3600.0)
    w.flush()  # one chunk with its message indexes
    scan = scan_mcap(w.file_path)
    chunk = scan.chunks[-1]
    data = w.file_path.read_bytes()
    # Died after the chunk but before its message indexes, then zeros (a power loss).
    (tmp_path / 'bag' / w.file_path.name).write_bytes(
        data[:chunk.offset + chunk.length] + b'\0' * 64)
    report = repair_bag(tmp_path / 'bag')
    assert report.cut_bytes == 64 and report.chunks == 1
    assert any('opcode 0x00' in p for p in report.problems)
    assert read_rosbags(tmp_path / 'bag', store) == {'/w': list(range(100)),
                                                     '/a': list(range(50, 100))}
    assert read_mcap(tmp_path / 'bag') == {'/w': 100, '/a': 50}


def test_repair_refuses_what_is_not_a_bag(tmp_path: Path) -> None:
    (tmp_path / 'empty').mkdir()
    (tmp_path / 'empty' / 'empty_0.mcap').write_bytes(b'')
    with pytest.raises(BagError, match='expected an MCAP file, got 0 bytes'):
        repair_bag(tmp_path / 'empty')
    (tmp_path / 'other').mkdir()
    (tmp_path / 'other' / 'x.mcap').write_bytes(b'not an mcap file at all')
    with pytest.raises(BagError, match='expected the MCAP magic'):
        repair_bag(tmp_path / 'other')
    with pytest.raises(BagError, match='one .mcap file'):
        repair_bag(tmp_path / 'missing')


def test_bag_command_repairs_and_reports(tmp_path: Path, store: Any,
                                         capsys: pytest.CaptureFixture[str]) -> None:
    w = _write_bag(store, tmp_path / 'bag', 200)
    w.flush()
    shutil.copy(w.file_path, tmp_path / 'copy.mcap')  # as a SIGKILL leaves it
    w.close()
    victim = tmp_path / 'victim'
    victim.mkdir()
    shutil.copy(tmp_path / 'copy.mcap', victim / 'victim_0.mcap')
    assert bag.main(['info', str(victim)]) == 0
    out = capsys.readouterr().out
    assert 'INCOMPLETE' in out and '/w: 200 messages' in out
    assert bag.main(['repair', str(victim)]) == 0
    out = capsys.readouterr().out
    assert 'repaired' in out and '/w: 200 messages' in out and '/a: 100 messages' in out
    assert read_rosbags(victim, store) == read_rosbags(tmp_path / 'bag', store)
    assert bag.main(['repair', str(victim)]) == 0
    assert 'nothing to repair' in capsys.readouterr().out
    assert bag.main(['repair', str(tmp_path / 'nothing')]) == 1
    assert 'expected a bag directory' in capsys.readouterr().err


def test_unknown_type_is_written_without_a_definition(tmp_path: Path) -> None:
    w = BagWriter(tmp_path / 'bag').open()
    conn = w.add_connection('/x', 'no_such_pkg/msg/Thing')
    w.write(conn, 5, b'\x00\x01\x00\x00')
    w.close()
    scan = scan_mcap(w.file_path)
    assert scan.complete and scan.topic_counts() == {'/x': 1}
    assert read_mcap(tmp_path / 'bag') == {'/x': 1}
