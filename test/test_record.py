"""dobhsmic record killed with SIGINT / SIGKILL while 1 kHz traffic flows.

The publishers run in this test process (their send times are known): ``/joint_states``
from before the recorder starts, ``/disturbance_observer/wrench`` appearing 0.3 s after it
(a contract topic: subscribed before it exists) and ``/rec_test/array`` (an unknown topic,
found through the graph) whose publisher waits for a subscriber, as the lockstep bridge
does. Every message carries its index. The bag is read back with rosbags and with the
``mcap`` reader; the figures (messages lost per kill, stop time) are printed (``-s``).

The signal is sent at a random moment once the recorder reported (its progress line) that
it receives every topic: what a publisher sends before the recorder's side of the DDS match
is complete never reaches the recorder (on a loaded host that took up to 1.8 s after the
publisher's side had matched, measured) and is no loss of the recorder's. SIGKILL may lose
at most the last second of what the recorder received: everything its progress lines
reported at least 1 s before the kill (line arrival times here bound their emission times
from above), and everything they reported on disk, must be in the repaired bag.
"""

from __future__ import annotations

import os
from pathlib import Path
import random
import re
import signal
import subprocess
import sys
import threading
import time
from typing import Any, NamedTuple

import pytest

rclpy = pytest.importorskip('rclpy')
from geometry_msgs.msg import WrenchStamped  # noqa: E402
from rclpy.qos import QoSProfile, ReliabilityPolicy  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402
from std_msgs.msg import Float64MultiArray  # noqa: E402

from dobhsmic.tools.bag_repair import repair_bag, scan_mcap  # noqa: E402

pytestmark = pytest.mark.ros
# Deep publisher queues: a loaded machine must not lose messages in the publishers (what
# is tested is the recorder; its own drops are reported).
QOS = QoSProfile(depth=10000, reliability=ReliabilityPolicy.RELIABLE)
TOPICS = ['/joint_states', '/disturbance_observer/wrench', '/rec_test/array']
PERIOD_S = 1e-3
#: The recorder's progress line period in these tests, s.
PROGRESS_S = 0.2
PROGRESS = re.compile(r'progress: [\d.]+ s, (\d+) messages \((\d+) on disk in \d+ chunks\); (.*)')


class Traffic:
    """Three 1 kHz publishers in a thread of this process; ``sent[topic]`` = send times.

    ``/joint_states`` publishes once a subscriber matched; ``/disturbance_observer/wrench``
    0.3 s later at once (a late topic: what the recorder misses is reported);
    ``/rec_test/array`` 0.3 s later too, once a subscriber matched (as a lockstep bridge).
    """

    def __init__(self) -> None:
        self.ctx = rclpy.Context()
        rclpy.init(context=self.ctx)
        self.node = rclpy.create_node('rec_test_traffic', context=self.ctx)
        self.sent: dict[str, list[float]] = {t: [] for t in TOPICS}
        self._stop = threading.Event()
        self.matched = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)
        self.started = time.monotonic()

    def start(self) -> Traffic:
        self.started = time.monotonic()
        self._thread.start()
        return self

    def stop(self) -> None:
        self._stop.set()
        self._thread.join(10.0)
        self.node.destroy_node()
        self.ctx.try_shutdown()

    def _recorder_matched(self, pub: Any) -> bool:
        """The recorder (not any other node of this domain) has subscribed."""
        names = {i.node_name for i in self.node.get_subscriptions_info_by_topic('/joint_states')}
        return 'dobhsmic_recorder' in names and pub.get_subscription_count() >= 1

    def _run(self) -> None:
        js = self.node.create_publisher(JointState, '/joint_states', QOS)
        deadline = time.monotonic() + 60.0
        while not self._recorder_matched(js) and not self._stop.is_set():
            if time.monotonic() > deadline:
                return  # the test fails on an empty bag
            time.sleep(0.005)
        pubs: dict[str, Any] = {'/joint_states': js}
        t0 = time.monotonic()
        self.matched.set()
        i = 0
        waiting: Any = None  # the /rec_test/array publisher until a subscriber matched
        while not self._stop.is_set():
            now = time.monotonic()
            if '/disturbance_observer/wrench' not in pubs and now - t0 > 0.3:
                pubs['/disturbance_observer/wrench'] = self.node.create_publisher(
                    WrenchStamped, '/disturbance_observer/wrench', QOS)
            if waiting is None and '/rec_test/array' not in pubs and now - t0 > 0.3:
                waiting = self.node.create_publisher(Float64MultiArray, '/rec_test/array', QOS)
            if waiting is not None and waiting.get_subscription_count() >= 1:
                pubs['/rec_test/array'], waiting = waiting, None
            for topic, pub in pubs.items():
                pub.publish(_message(topic, len(self.sent[topic])))
                self.sent[topic].append(time.monotonic())
            i += 1
            delay = t0 + i * PERIOD_S - time.monotonic()
            if delay > 0:
                time.sleep(delay)


def _message(topic: str, n: int) -> Any:
    if topic == '/joint_states':
        msg = JointState()
        msg.header.stamp.sec = n
        msg.name = ['joint_1']
        msg.position = [0.001 * n]
        return msg
    if topic == '/disturbance_observer/wrench':
        msg = WrenchStamped()
        msg.header.stamp.sec = n
        msg.header.frame_id = 'tool0'
        return msg
    return Float64MultiArray(data=[float(n)])


def _indices_rosbags(bag: Path) -> dict[str, list[int]]:
    from rosbags.rosbag2 import Reader
    from rosbags.typesys import Stores, get_typestore

    store = get_typestore(Stores.ROS2_JAZZY)
    out: dict[str, list[int]] = {t: [] for t in TOPICS}
    with Reader(bag) as reader:
        for conn, _, raw in reader.messages():
            msg = store.deserialize_cdr(raw, conn.msgtype)
            n = int(msg.data[0]) if conn.topic == '/rec_test/array' else msg.header.stamp.sec
            out[conn.topic].append(n)
    return out


def _counts_mcap(bag: Path) -> dict[str, int]:
    from mcap.reader import make_reader

    out: dict[str, int] = {t: 0 for t in TOPICS}
    with next(bag.glob('*.mcap')).open('rb') as f:
        for _, channel, _ in make_reader(f).iter_messages():
            out[channel.topic] += 1
    return out


class Progress(NamedTuple):
    """One progress line of the recorder, with the time it arrived here."""

    arrived_s: float
    on_disk: int
    counts: dict[str, int]


class RecorderProcess:
    """``dobhsmic record`` in a subprocess; its stderr lines are read as they arrive."""

    def __init__(self, bag: Path) -> None:
        self.proc = subprocess.Popen(
            [sys.executable, '-m', 'dobhsmic.tools.record', '-o', str(bag), *TOPICS,
             '--progress-interval', str(PROGRESS_S)], stdout=subprocess.DEVNULL,
            stderr=subprocess.PIPE, text=True, env=dict(os.environ, PYTHONUNBUFFERED='1'))
        assert self.proc.stderr is not None
        line = self.proc.stderr.readline()  # 'recording ... (Ctrl-C to stop)': bag open
        assert 'recording' in line, line
        self.lines: list[str] = [line]
        self.progress: list[Progress] = []
        self._reader = threading.Thread(target=self._read, daemon=True)
        self._reader.start()

    def _read(self) -> None:
        assert self.proc.stderr is not None
        for line in self.proc.stderr:
            now = time.monotonic()
            self.lines.append(line)
            match = PROGRESS.fullmatch(line.strip())
            if match:
                counts = dict(item.rsplit(' ', 1) for item in match.group(3).split(', '))
                self.progress.append(Progress(now, int(match.group(2)),
                                              {t: int(n) for t, n in counts.items()}))

    def wait_receiving_all(self, timeout_s: float) -> bool:
        """Wait for a progress line with messages on every topic."""
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline and self.proc.poll() is None:
            if self.progress and all(self.progress[-1].counts.get(t, 0) for t in TOPICS):
                return True
            time.sleep(0.02)
        return False

    def finish(self, timeout_s: float) -> str:
        """Wait for the exit (killed if it does not come) and return the whole stderr."""
        try:
            self.proc.wait(timeout_s)
        finally:
            if self.proc.poll() is None:
                self.proc.kill()
                self.proc.wait(10.0)
            self._reader.join(10.0)
        return ''.join(self.lines)


class Run(NamedTuple):
    """What one recording that ended with a signal left."""

    bag: Path
    traffic: Traffic
    t_signal: float
    err: str
    stop_s: float
    progress: list[Progress]


def _run(tmp_path: Path, sig: signal.Signals, seed: int) -> Run:
    """Record, send ``sig`` at a random moment of traffic, return what is needed to check."""
    bag = tmp_path / f'bag_{sig.name}_{seed}'
    traffic = Traffic()
    rec = RecorderProcess(bag)
    traffic.start()
    try:
        # /joint_states starts once the recorder matched it; the two other topics appear
        # 0.3 s later. The signal comes once the recorder reported receiving all three
        # (the DDS match and discovery time is not the recorder's), 1.2-2.5 s later.
        assert traffic.matched.wait(60.0), 'the recorder never matched /joint_states'
        assert rec.wait_receiving_all(60.0), ''.join(rec.lines)
        time.sleep(random.Random(seed).uniform(1.2, 2.5))
        t_signal = time.monotonic()
        rec.proc.send_signal(sig)
        err = rec.finish(20.0)
        stop_s = time.monotonic() - t_signal
    finally:
        if rec.proc.poll() is None:
            rec.proc.kill()
        traffic.stop()
    assert rec.proc.returncode == (0 if sig == signal.SIGINT else -signal.SIGKILL), err
    return Run(bag, traffic, t_signal, err, stop_s, list(rec.progress))


def _check_contiguous(got: dict[str, list[int]], err: str) -> None:
    """No gap, no duplicate; in order unless the topic was subscribed twice."""
    for topic, idx in got.items():
        assert idx, topic
        full = set(range(idx[0], max(idx) + 1))
        missing = sorted(full - set(idx))
        dup = len(idx) - len(set(idx))
        swapped = sum(1 for a, b in zip(idx, idx[1:]) if b < a)
        assert (missing, dup) == ([], 0), (topic, missing[:20], dup)
        if f'{topic}: subscribed a second time' not in err:
            assert swapped == 0, topic


@pytest.mark.parametrize('seed', [1, 2, 3])
def test_sigint_finishes_a_readable_bag_and_loses_nothing(tmp_path: Path, seed: int) -> None:
    bag, traffic, t_signal, err, stop_s, _ = _run(tmp_path, signal.SIGINT, seed)
    assert 'Traceback' not in err and 'terminate called' not in err, err
    assert scan_mcap(next(bag.glob('*.mcap'))).complete  # no repair needed
    got = _indices_rosbags(bag)
    assert _counts_mcap(bag) == {t: len(v) for t, v in got.items()}
    _check_contiguous(got, err)
    # Nothing sent before the signal (after the subscription matched) is missing.
    lost = {t: sum(1 for s in traffic.sent[t][got[t][0]:] if s < t_signal)
            - sum(1 for n in got[t] if traffic.sent[t][n] < t_signal) for t in TOPICS}
    finished = re.search(r'finished ([\d.]+) s after the stop', err)
    assert finished, err
    print(f'\nSIGINT seed {seed}: bag finished {finished.group(1)} s after the stop, exit '
          f'{stop_s:.2f} s after the signal, lost {lost}, first {dict((t, v[0]) for t, v in got.items())}')  # noqa: E501
    assert lost == {t: 0 for t in TOPICS}
    # The summary tells the truth: one "TOPIC: N messages" line per topic, and what each
    # publisher sent before the subscription matched (volatile DDS readers do not get the
    # samples sent while only the writer side had matched: a few at most here).
    for topic in TOPICS:
        assert f'{topic}: {len(got[topic])} messages' in err
        first = got[topic][0]
        if first:
            assert f'{topic}: its publisher sent {first} messages before' in err, err
        else:
            assert f'{topic}: its publisher sent' not in err, err
    assert 'drops: none' in err and 'drain: stopped' not in err


@pytest.mark.parametrize('seed', [4, 5, 6])
def test_sigkill_loses_at_most_the_last_second_after_repair(tmp_path: Path, seed: int) -> None:
    bag, traffic, t_kill, err, _, progress = _run(tmp_path, signal.SIGKILL, seed)
    mcap_file = next(bag.glob('*.mcap'))
    assert not scan_mcap(mcap_file).complete and not (bag / 'metadata.yaml').exists()
    report = repair_bag(bag)
    assert not report.was_complete and report.wrote_metadata
    got = _indices_rosbags(bag)
    assert _counts_mcap(bag) == {t: len(v) for t, v in got.items()}
    assert report.messages == {t: len(v) for t, v in got.items()}
    _check_contiguous(got, err)
    # What the recorder had received 1 s before the kill is in the bag (the waits before the
    # kill guarantee such a report), and so is what it reported on disk before the kill.
    early = [p for p in progress if p.arrived_s <= t_kill - 1.0]
    last = [p for p in progress if p.arrived_s < t_kill][-1]
    assert early and all(early[-1].counts[t] for t in TOPICS), progress
    kept = {t: len(got[t]) for t in TOPICS}
    lost_s = {t: round(t_kill - traffic.sent[t][got[t][-1]], 3) for t in TOPICS}
    lost_n = {t: sum(1 for s in traffic.sent[t] if s < t_kill) - (got[t][-1] + 1)
              for t in TOPICS}
    print(f'\nSIGKILL seed {seed}: bag {kept}; received by the recorder >= 1 s before the kill '
          f'{early[-1].counts}, on disk {t_kill - last.arrived_s:.2f} s before the kill '
          f'{last.on_disk}; after the last message in the bag the publishers sent {lost_n} '
          f'messages, {lost_s} s, before the kill')
    for topic in TOPICS:
        assert kept[topic] >= early[-1].counts[topic], (topic, kept, early[-1])
    assert sum(kept.values()) >= last.on_disk, (kept, last)
