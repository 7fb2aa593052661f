"""dobhsmic echo / record / run tools (no ros2cli on this machine)."""

from __future__ import annotations

import os
from pathlib import Path
import subprocess
import sys
import time
from typing import Any

import numpy as np
import pytest
import yaml

rclpy = pytest.importorskip('rclpy')
from geometry_msgs.msg import WrenchStamped  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402

from dobhsmic.tools import bringup, import_message_type  # noqa: E402
from dobhsmic.tools.echo import message_to_yaml  # noqa: E402


def _wrench(i: int) -> WrenchStamped:
    msg = WrenchStamped()
    msg.header.stamp.sec = i
    msg.header.frame_id = 'tool0'
    msg.wrench.force.z = -1.5 * i
    return msg


def test_message_to_yaml_like_ros2_topic_echo() -> None:
    text = message_to_yaml(_wrench(2))
    assert text == ('header:\n  stamp:\n    sec: 2\n    nanosec: 0\n  frame_id: tool0\n'
                    'wrench:\n  force:\n    x: 0.0\n    y: 0.0\n    z: -3.0\n'
                    '  torque:\n    x: 0.0\n    y: 0.0\n    z: 0.0\n')
    js = JointState()
    js.name = ['joint_1', 'joint_2']
    js.position = [0.5, -0.25]
    text = message_to_yaml(js)
    assert 'name:\n- joint_1\n- joint_2\n' in text
    assert 'position:\n- 0.5\n- -0.25\n' in text
    assert 'velocity: []\n' in text
    assert yaml.safe_load(text)['position'] == [0.5, -0.25]


def test_import_message_type() -> None:
    assert import_message_type('geometry_msgs/msg/WrenchStamped') is WrenchStamped
    assert import_message_type('sensor_msgs/JointState') is JointState
    with pytest.raises(ValueError, match='expected'):
        import_message_type('no_such_pkg/msg/Foo')


def test_resolve_command_and_set_parsing(tmp_path: Path, monkeypatch: Any) -> None:
    exe = tmp_path / 'lib' / 'dobhsmic' / 'servo_bridge'
    exe.parent.mkdir(parents=True)
    exe.write_text('#!/bin/sh\n')
    exe.chmod(0o755)
    monkeypatch.setenv('AMENT_PREFIX_PATH', str(tmp_path))
    assert bringup.resolve_command('servo_bridge', 'x') == [str(exe)]
    monkeypatch.setenv('AMENT_PREFIX_PATH', '')
    monkeypatch.setenv('PATH', str(tmp_path / 'none'))
    assert bringup.resolve_command('servo_bridge', 'sim_bridge.servo_bridge_node') == [
        sys.executable, '-m', 'sim_bridge.servo_bridge_node']
    assert bringup.resolve_command('servo_bridge', 'sim_bridge.entry:servo_bridge') == [
        sys.executable, '-c',
        'import sys; from sim_bridge.entry import servo_bridge; sys.exit(servo_bridge())']
    parsed = bringup._parse_set(['hsmic_controller.desired_force_n:=-60',
                                 'servo_bridge.mode:=realtime'])
    assert parsed == {'hsmic_controller': {'desired_force_n': -60},
                      'servo_bridge': {'mode': 'realtime'}}
    with pytest.raises(Exception, match='NODE.PARAM'):
        bringup._parse_set(['desired_force_n:=-60'])


def test_ensure_ros_environment_keeps_user_settings() -> None:
    env = {'ROS_DOMAIN_ID': '42'}
    bringup.ensure_ros_environment(env)
    assert env == {'ROS_DOMAIN_ID': '42', 'ROS_AUTOMATIC_DISCOVERY_RANGE': 'LOCALHOST'}
    env = {'ROS_AUTOMATIC_DISCOVERY_RANGE': 'SUBNET'}
    bringup.ensure_ros_environment(env)
    assert env['ROS_AUTOMATIC_DISCOVERY_RANGE'] == 'SUBNET'
    assert 1 <= int(env['ROS_DOMAIN_ID']) <= 101


def test_bringup_clock_parameters_and_cpu_pinning(tmp_path: Path) -> None:
    up = bringup.BringUp(mode='lockstep', cpus='0', output=None,
                         overrides={'disturbance_observer': {'use_sim_time': True}})
    # Only the controller reads the node clock; an override still wins.
    assert up.node_parameters('hsmic_controller')['use_sim_time'] is True
    assert up.node_parameters('servo_bridge')['use_sim_time'] is False
    assert up.node_parameters('disturbance_observer')['use_sim_time'] is True
    argv = up.command('servo_bridge', tmp_path / 'overrides.yaml')
    assert argv[:2] == [sys.executable, '-S'] and 'sched_setaffinity(0, {0})' in argv[3]
    assert argv[4:].index('--ros-args') >= 1  # the node command follows the trampoline
    plain = bringup.BringUp(output=None).command('servo_bridge', tmp_path / 'o.yaml')
    assert plain[1] != '-S' and 'sched_setaffinity' not in ' '.join(plain)
    available = sorted(os.sched_getaffinity(0))
    assert bringup.parse_cpus(','.join(map(str, reversed(available)))) == tuple(available)
    assert bringup.parse_cpus(None) is None
    with pytest.raises(Exception, match='expected CPUs among'):
        bringup.parse_cpus('4096')
    with pytest.raises(Exception, match='expected integers'):
        bringup.parse_cpus('one')
    # The trampoline really pins the exec'd program.
    code = bringup._AFFINITY_TRAMPOLINE.format(cpus={0})
    out = subprocess.run([sys.executable, '-S', '-c', code, sys.executable, '-S', '-c',
                          'import os; print(sorted(os.sched_getaffinity(0)))'],
                         capture_output=True, text=True, timeout=30, check=True)
    assert out.stdout.strip() == '[0]'


@pytest.mark.ros
def test_recorder_writes_a_readable_mcap_bag(tmp_path: Path) -> None:
    from rosbags.rosbag2 import Reader
    from rosbags.typesys import Stores, get_typestore

    from dobhsmic.tools.record import Recorder

    ctx = rclpy.Context()
    rclpy.init(context=ctx)
    node = rclpy.create_node('record_test_pub', context=ctx)
    pub = node.create_publisher(WrenchStamped, '/record_test/wrench', 10)
    silent = node.create_publisher(WrenchStamped, '/record_test/silent', 10)  # never publishes
    bag = tmp_path / 'bag'
    rec = Recorder(bag, ['/record_test/wrench', '/record_test/missing', '/record_test/silent'])
    try:
        rec.start()
        deadline = time.monotonic() + 30.0
        while (pub.get_subscription_count() < 1 or silent.get_subscription_count() < 1
               or '/record_test/silent' not in rec.writer.topic_counts()) and (
                   time.monotonic() < deadline):
            time.sleep(0.02)  # the recorder matched the silent topic: it is in the bag
        time.sleep(0.2)
        for i in range(25):
            pub.publish(_wrench(i))
            time.sleep(0.005)
        time.sleep(0.3)
    finally:
        counts = rec.stop()
        node.destroy_node()
        ctx.try_shutdown()
    assert counts == {'/record_test/wrench': 25, '/record_test/missing': 0,
                      '/record_test/silent': 0}
    assert rec.summary is not None
    lines = rec.summary.lines()
    assert '/record_test/missing: 0 messages (not in the bag: no publisher was matched)' in lines
    assert '/record_test/silent: 0 messages' in lines  # in the bag, with 0 messages
    store = get_typestore(Stores.ROS2_JAZZY)
    with Reader(bag) as reader:
        conns = {c.topic: c for c in reader.connections}
        assert set(conns) == {'/record_test/wrench', '/record_test/silent'}
        assert conns['/record_test/silent'].msgcount == 0
        assert conns['/record_test/wrench'].msgtype == 'geometry_msgs/msg/WrenchStamped'
        assert conns['/record_test/wrench'].msgcount == 25
        msgs: list[Any] = [store.deserialize_cdr(raw, c.msgtype)
                for c, _, raw in reader.messages(connections=list(conns.values()))]
    # `dobhsmic bag info` (the MCAP records) and metadata.yaml agree with the summary.
    from dobhsmic.tools.bag_repair import find_mcap_file, scan_mcap

    in_bag = {'/record_test/wrench': 25, '/record_test/silent': 0}
    assert scan_mcap(find_mcap_file(bag)).topic_counts() == in_bag
    assert [m.header.stamp.sec for m in msgs] == list(range(25))
    np.testing.assert_allclose([m.wrench.force.z for m in msgs], -1.5 * np.arange(25))
    meta = yaml.safe_load((bag / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    assert meta['storage_identifier'] == 'mcap' and meta['message_count'] == 25
    assert {t['topic_metadata']['name']: t['message_count']
            for t in meta['topics_with_message_count']} == in_bag
    topic_meta = next(t['topic_metadata'] for t in meta['topics_with_message_count']
                      if t['message_count'])
    assert topic_meta['offered_qos_profiles'][0]['reliability'] == 'reliable'
    assert meta['duration']['nanoseconds'] > 0


@pytest.mark.ros
def test_echo_prints_messages(tmp_path: Path) -> None:
    env = dict(os.environ)
    proc = subprocess.Popen([sys.executable, '-m', 'dobhsmic.tools.echo', '/echo_test/wrench',
                             '--count', '2', '--timeout', '30'], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, env=env)
    ctx = rclpy.Context()
    rclpy.init(context=ctx)
    node = rclpy.create_node('echo_test_pub', context=ctx)
    pub = node.create_publisher(WrenchStamped, '/echo_test/wrench', 10)
    try:
        deadline = time.monotonic() + 30.0
        i = 0
        while proc.poll() is None and time.monotonic() < deadline:
            pub.publish(_wrench(i))
            i += 1
            time.sleep(0.05)
        out, err = proc.communicate(timeout=10)
    finally:
        if proc.poll() is None:
            proc.kill()
        node.destroy_node()
        ctx.try_shutdown()
    assert proc.returncode == 0, err
    docs = [d for d in out.split('---\n') if d.strip()]
    assert len(docs) == 2
    first = yaml.safe_load(docs[0])
    assert first['header']['frame_id'] == 'tool0'
    assert first['wrench']['force']['z'] == pytest.approx(-1.5 * first['header']['stamp']['sec'])


@pytest.mark.ros
def test_bringup_reports_a_crashed_node_and_stops_cleanly(tmp_path: Path) -> None:
    # A bad parameter makes the controller exit with code 2; the observer keeps running
    # until stop() sends SIGINT, which it handles cleanly (exit code 0).
    lines: list[str] = []

    class Sink:
        def write(self, text: str) -> int:
            lines.append(text)
            return len(text)

        def flush(self) -> None:
            pass

    up = bringup.BringUp(nodes=['disturbance_observer', 'hsmic_controller'], mode='realtime',
                         overrides={'hsmic_controller': {'desired_force_n': -900.0}},
                         output=Sink())  # type: ignore[arg-type]
    up.start()
    try:
        assert not up.wait(timeout_s=60.0, node=None)  # returns early: a node crashed
        assert up.crashed() == ['hsmic_controller']
        deadline = time.monotonic() + 60.0  # let the observer finish starting up
        while not any('observing' in ln for ln in up.lines['disturbance_observer']):
            assert time.monotonic() < deadline
            time.sleep(0.05)
        assert up.poll()['disturbance_observer'] is None
    finally:
        codes = up.stop(grace_s=10.0)
    assert codes == {'disturbance_observer': 0, 'hsmic_controller': 2}
    text = ''.join(lines)
    assert '[hsmic_controller]' in text and 'desired_force_n' in text
    assert '[disturbance_observer]' in text


def test_ft_sensor_adapter_matches_the_exact_contact_wrench() -> None:
    """Static ideal contact: raw F/T -> payload removed -> eq. 12 = exact contact wrench."""
    from dobhsmic.core.dynamics import RobotDynamics
    from dobhsmic.core.ft_sensor import FtSensorAdapter
    from sim_bridge.profile import SimProfile
    from sim_bridge.simulator import SimulatedRobot
    from sim_experiments.loading import load_scenario
    from sim_experiments.world import build_world

    scenario = load_scenario('exp3', ['profile=ideal'])
    profile = SimProfile.load('ideal')
    world, q0 = build_world(scenario, profile)
    sim = SimulatedRobot(world, profile, seed=0, q_initial=q0)
    sig = sim.settle(300)
    dyn = RobotDynamics.from_urdf('description/rb03a1_like.urdf')
    rot = dyn.frame_pose(sig.q_rad, 'ft_sensor')[:3, :3]
    adapter = FtSensorAdapter()
    tool0 = adapter.to_tool0(sig.ft_wrench_sensor, rot)
    assert sig.contact_wrench_tool0[2] < -5.0  # pressing: fz < 0 on the robot
    np.testing.assert_allclose(tool0, sig.contact_wrench_tool0, atol=1e-3)
    np.testing.assert_allclose(adapter.to_tool0_series(sig.ft_wrench_sensor[None], rot[None]),
                               tool0[None], atol=1e-12)
    # Without contact the payload compensation leaves zero.
    np.testing.assert_allclose(adapter.to_tool0(adapter.payload_wrench_sensor(rot), rot),
                               np.zeros(6), atol=1e-12)
