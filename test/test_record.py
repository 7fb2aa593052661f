"""dobhsmic record killed with SIGINT / SIGKILL while 1 kHz traffic flows.

The publishers run in this test process (their send times are known): ``/joint_states``
from before the recorder starts, ``/disturbance_observer/wrench`` appearing 0.3 s after it
(a contract topic: subscribed before it exists) and ``/rec_test/array`` (an unknown topic,
found through the graph) whose publisher waits for a subscriber, as the lockstep bridge
does. Every message carries its index. The bag is read back with rosbags and with the
``mcap`` reader; the figures (messages lost per kill, stop time) are printed (``-s``).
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
from typing import Any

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


def _start_recorder(bag: Path) -> subprocess.Popen[str]:
    proc = subprocess.Popen([sys.executable, '-m', 'dobhsmic.tools.record', '-o', str(bag),
                             *TOPICS], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True, env=dict(os.environ, PYTHONUNBUFFERED='1'))
    assert proc.stderr is not None
    line = proc.stderr.readline()  # 'recording ... (Ctrl-C to stop)' once the bag is open
    assert 'recording' in line, line
    return proc


def _run(tmp_path: Path, sig: signal.Signals, seed: int) -> tuple[Path, Traffic, float, str,
                                                                    float]:
    """Record, send ``sig`` at a random moment of traffic, return what is needed to check."""
    bag = tmp_path / f'bag_{sig.name}_{seed}'
    traffic = Traffic()
    proc = _start_recorder(bag)
    traffic.start()
    try:
        # /joint_states starts once the recorder matched it (discovery time is not measured
        # here); the two other topics appear 0.3 s later.
        assert traffic.matched.wait(60.0), 'the recorder never matched /joint_states'
        time.sleep(random.Random(seed).uniform(0.8, 2.5))
        t_signal = time.monotonic()
        proc.send_signal(sig)
        _, err = proc.communicate(timeout=20.0)
        stop_s = time.monotonic() - t_signal
    finally:
        if proc.poll() is None:
            proc.kill()
        traffic.stop()
    assert proc.returncode == (0 if sig == signal.SIGINT else -signal.SIGKILL), err
    return bag, traffic, t_signal, err, stop_s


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
    bag, traffic, t_signal, err, stop_s = _run(tmp_path, signal.SIGINT, seed)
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
    assert 'drops: none' in err


@pytest.mark.parametrize('seed', [4, 5, 6])
def test_sigkill_loses_at_most_the_last_second_after_repair(tmp_path: Path, seed: int) -> None:
    bag, traffic, t_kill, err, _ = _run(tmp_path, signal.SIGKILL, seed)
    mcap_file = next(bag.glob('*.mcap'))
    assert not scan_mcap(mcap_file).complete and not (bag / 'metadata.yaml').exists()
    report = repair_bag(bag)
    assert not report.was_complete and report.wrote_metadata
    got = _indices_rosbags(bag)
    assert _counts_mcap(bag) == {t: len(v) for t, v in got.items()}
    assert report.messages == {t: len(v) for t, v in got.items()}
    _check_contiguous(got, err)
    lost_s = {t: t_kill - traffic.sent[t][got[t][-1]] for t in TOPICS}
    lost_n = {t: sum(1 for s in traffic.sent[t] if s < t_kill) - (got[t][-1] + 1)
              for t in TOPICS}
    print(f'\nSIGKILL seed {seed}: lost {lost_n} messages, {lost_s} s')
    for topic in TOPICS:
        assert lost_s[topic] <= 1.0, (topic, lost_s)
