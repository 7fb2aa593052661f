"""The three node executables in lockstep against the in-process run of the same scenario.

One short ``ideal`` scenario (exp3 geometry, 1 s of sim time with the controller engaged at
0.2 s) runs twice: in-process (:func:`sim_experiments.runner.run_experiment`) and through
``servo_bridge``, ``disturbance_observer`` and ``hsmic_controller`` as separate processes
(:func:`sim_experiments.ros_run.run_scenario`, recorded by a ``dobhsmic record`` process).
Sample by sample they must agree.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest

pytestmark = pytest.mark.ros

OVERRIDES = ['profile=ideal', 'motion.length_m=0.005', 'timing.engage_delay_s=0.2',
             'timing.ramp_s=0.3', 'timing.window_start_s=0.4']
N_SAMPLES = 1001  # 1 s at 1 ms, k = 0 .. 1000


@pytest.fixture(scope='module')
def runs(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Any]:
    """In-process result, ROS metrics and the ROS output directory."""
    from sim_experiments.loading import load_scenario
    from sim_experiments.ros_run import run_scenario
    from sim_experiments.runner import run_experiment

    scenario = load_scenario('exp3', OVERRIDES)
    inproc = run_experiment(scenario, None, progress=False)
    out = tmp_path_factory.mktemp('ros_run')
    metrics = run_scenario(scenario, out, timeout_s=150.0, plots=False)
    return {'scenario': scenario, 'inproc': inproc, 'metrics': metrics, 'out': out}


def _bag_series(bag: Path, topic: str) -> tuple[np.ndarray, np.ndarray, str]:
    from rosbags.rosbag2 import Reader
    from rosbags.typesys import Stores, get_typestore

    store = get_typestore(Stores.ROS2_JAZZY)
    stamps, values = [], []
    msgtype = ''
    with Reader(bag) as reader:
        conns = [c for c in reader.connections if c.topic == topic]
        for conn, t_ns, raw in reader.messages(connections=conns):
            msgtype = conn.msgtype
            msg: Any = store.deserialize_cdr(raw, conn.msgtype)
            if hasattr(msg, 'header'):
                stamps.append(msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec)
            else:
                stamps.append(t_ns)
            if msgtype == 'geometry_msgs/msg/WrenchStamped':
                f, m = msg.wrench.force, msg.wrench.torque
                values.append([f.x, f.y, f.z, m.x, m.y, m.z])
            elif msgtype == 'std_msgs/msg/Float64MultiArray':
                values.append(list(msg.data))
            elif msgtype == 'sensor_msgs/msg/JointState':
                values.append(list(msg.position))
            else:
                values.append([])
    return np.array(stamps, dtype=np.int64), np.array(values, dtype=float), msgtype


def test_observer_wrench_matches_in_process(runs: dict[str, Any]) -> None:
    stamps, wrench, msgtype = _bag_series(runs['out'] / 'run.mcap',
                                          '/disturbance_observer/wrench')
    assert msgtype == 'geometry_msgs/msg/WrenchStamped'
    expected = runs['inproc'].series['observer_wrench']
    assert wrench.shape == expected.shape == (N_SAMPLES, 6)
    np.testing.assert_array_equal(stamps, np.arange(N_SAMPLES) * 1_000_000)
    np.testing.assert_allclose(wrench, expected, rtol=0.0, atol=1e-6)
    # The run is not trivial: the tool presses and the controller acts.
    assert expected[-1, 2] < -20.0


def test_commands_match_in_process(runs: dict[str, Any]) -> None:
    _, commands, msgtype = _bag_series(runs['out'] / 'run.mcap',
                                       '/forward_position_controller/commands')
    assert msgtype == 'std_msgs/msg/Float64MultiArray'
    expected = runs['inproc'].series['command']
    assert commands.shape == expected.shape == (N_SAMPLES, 6)
    np.testing.assert_allclose(commands, expected, rtol=0.0, atol=1e-9)
    moved = np.abs(expected[-1] - expected[0]).max()
    assert moved > 1e-4  # the commands do change during the run


def test_bag_contents(runs: dict[str, Any]) -> None:
    from rosbags.rosbag2 import Reader

    bag = runs['out'] / 'run.mcap'
    import yaml

    with Reader(bag) as reader:
        info = {c.topic: (c.msgtype, c.msgcount) for c in reader.connections}
        bag_ns = [t_ns for _, t_ns, _ in reader.messages()]
    meta = yaml.safe_load((bag / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    assert meta['storage_identifier'] == 'mcap'
    assert meta['message_count'] == sum(count for _, count in info.values())
    # Bag time is the receive time on the recorder's /clock (sim) time: within the run's sim
    # time [0, 1 s] (a wall-clock stamp would be ~1.8e18 ns). How far behind the samples'
    # stamps the recorder receives depends on its scheduling, so it is not pinned down here;
    # the sample times are the header stamps, checked exactly below.
    assert 0 <= min(bag_ns) < max(bag_ns) <= 1_000_000_000
    qos = {t['topic_metadata']['name']: t['topic_metadata']['offered_qos_profiles']
           for t in meta['topics_with_message_count']}
    assert qos['/joint_states'][0]['reliability'] == 'reliable'
    expected_types = {
        '/joint_states': 'sensor_msgs/msg/JointState',
        '/disturbance_observer/wrench': 'geometry_msgs/msg/WrenchStamped',
        '/disturbance_observer/naive_wrench': 'geometry_msgs/msg/WrenchStamped',
        '/ft_sensor/wrench': 'geometry_msgs/msg/WrenchStamped',
        '/servo_bridge/contact_wrench': 'geometry_msgs/msg/WrenchStamped',
        '/forward_position_controller/commands': 'std_msgs/msg/Float64MultiArray',
        '/hsmic_controller/state': 'std_msgs/msg/Float64MultiArray',
        '/clock': 'rosgraph_msgs/msg/Clock',
    }
    for topic, msgtype in expected_types.items():
        assert info[topic][0] == msgtype, topic
        assert info[topic][1] == N_SAMPLES, topic
    for topic in ('/joint_states', '/ft_sensor/wrench', '/servo_bridge/contact_wrench'):
        stamps, _, _ = _bag_series(bag, topic)
        np.testing.assert_array_equal(stamps, np.arange(N_SAMPLES) * 1_000_000)
    _, q, _ = _bag_series(bag, '/joint_states')
    np.testing.assert_allclose(q, runs['inproc'].series['q'], rtol=0.0, atol=1e-9)


def test_analyze_reproduces_in_process_metrics(runs: dict[str, Any], tmp_path: Path) -> None:
    from dobhsmic.tools import analyze

    out = tmp_path / 'analysis'
    assert analyze.main([str(runs['out'] / 'run.mcap'), '--out', str(out)]) == 0
    import json

    metrics = json.loads((out / 'metrics.json').read_text())
    expected = runs['inproc'].metrics
    assert metrics['window_s'] == pytest.approx(expected['window_s'])
    for name, pair in expected['pairs'].items():
        assert pair is not None and metrics['pairs'][name] is not None, name
        assert metrics['pairs'][name]['max_dev_n'] == pytest.approx(pair['max_dev_n'],
                                                                    abs=0.05), name
        assert metrics['pairs'][name]['rmse_n'] == pytest.approx(pair['rmse_n'], abs=0.05)
    for axis, values in expected['axes'].items():
        assert metrics['axes'][axis]['rmse'] == pytest.approx(values['rmse'], abs=0.05)
    assert (out / 'force_z.png').is_file()


class _Process:
    """Stands in for a node or recorder process: ``poll()`` gives its exit code."""

    def __init__(self, returncode: int | None = None) -> None:
        self.returncode = returncode

    def poll(self) -> int | None:
        return self.returncode


def test_run_ends_when_the_bag_holds_every_message(tmp_path: Path) -> None:
    from rosbags.typesys import Stores, get_typestore

    from dobhsmic.tools.bag_writer import BagWriter
    from sim_experiments import ros_run

    bag = tmp_path / 'run.mcap'
    writer = BagWriter(bag).open()
    store = get_typestore(Stores.ROS2_JAZZY)
    conns = [writer.add_connection(t, m, typestore=store)
             for t, m in ros_run.RECORD_TOPICS.items()]

    def record(n: int) -> None:
        for conn in conns:
            for _ in range(n):
                writer.write(conn, 1, b'\x00\x01\x00\x00')
        writer.flush()

    running = {'servo_bridge': _Process(), 'recorder': _Process()}
    record(2)
    assert ros_run._bag_counts(bag) == {t: 2 for t in ros_run.RECORD_TOPICS}
    assert not ros_run._wait_for_bag(running, bag, 3, timeout_s=0.3)  # one message short
    record(1)
    assert ros_run._wait_for_bag(running, bag, 3, timeout_s=30.0)
    crashed = dict(running, disturbance_observer=_Process(1))
    assert not ros_run._wait_for_bag(crashed, bag, 3, timeout_s=30.0)
    writer.close()
    assert ros_run._bag_counts(tmp_path / 'missing') == {}
