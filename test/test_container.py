"""The composed process (:mod:`dobhsmic.nodes.container`): the three nodes on one executor.

Its command line and the per-node arguments without ROS; with ROS, the closed loop composed
in lockstep against the in-process run of the same scenario, sample by sample (as
``test_ros_run.py`` checks the separate processes), and a clean stop on SIGINT/SIGTERM at a
start-up moment and in the loop.
"""

from __future__ import annotations

import json
from pathlib import Path
import re
import signal
import time
from typing import Any

import numpy as np
import pytest

from dobhsmic.core.errors import ConfigError
from dobhsmic.nodes.container import Component, parse_component, split_argv
from dobhsmic.tools.bringup import COMPONENTS, COMPOSED, BringUp, node_targeted, run_failures

OVERRIDES = ['profile=ideal', 'motion.length_m=0.005', 'timing.engage_delay_s=0.2',
             'timing.ramp_s=0.3', 'timing.window_start_s=0.4', 'motion.hold_after_s=0.0']
BAD = re.compile(r'Traceback|FATAL|KeyboardInterrupt|terminate called|Segmentation fault|'
                 r'context is invalid|Failed to publish|RCLError|Exception ignored')
EXIT_TIMEOUT_S = 10.0
LINE_TIMEOUT_S = 120.0
"""Bound on the wait for the line a stop trial signals after (start-up under load)."""


def test_components_parse_and_malformed_ones_are_named() -> None:
    assert parse_component('a_node=pkg.mod:Factory') == Component('a_node', 'pkg.mod',
                                                                   'Factory')
    for bad in ('a_node', 'a_node=pkg.mod', '=pkg:F', 'a node=pkg:F', 'a=pkg:F:G'):
        with pytest.raises(ConfigError, match='expected NAME=MODULE:FACTORY'):
            parse_component(bad)


def test_the_command_line_splits_into_components_ros_arguments_and_executor() -> None:
    components, ros_args, executor = split_argv(
        ['--executor=single', 'a=m:A', 'b=m:B', '--ros-args', '-p', 'a:x:=1'])
    assert [c.spec for c in components] == ['a=m:A', 'b=m:B']
    assert ros_args == ['--ros-args', '-p', 'a:x:=1']
    assert executor == 'single'
    assert split_argv(['a=m:A'])[1:] == ([], 'events')
    with pytest.raises(ConfigError, match='expected distinct node names'):
        split_argv(['a=m:A', 'a=m:B'])
    with pytest.raises(ConfigError, match='at least one'):
        split_argv(['--ros-args', '-p', 'x:=1'])
    with pytest.raises(ConfigError, match='--executor'):
        split_argv(['--executor=threads', 'a=m:A'])


def test_a_node_s_own_ros_arguments_target_it_in_the_shared_process() -> None:
    args = ['-r', '/joint_states:=/arm/joint_states', '-p', 'seed:=3', '--log-level', 'debug',
            '--params-file', '/x.yaml']
    assert node_targeted('servo_bridge', args) == [
        '-r', 'servo_bridge:/joint_states:=/arm/joint_states', '-p', 'servo_bridge:seed:=3',
        '--log-level', 'servo_bridge:=debug', '--params-file', '/x.yaml']
    with pytest.raises(ConfigError, match='no node rename'):
        node_targeted('servo_bridge', ['-r', '__node:=other'])
    with pytest.raises(ConfigError, match='expected -r/-p'):
        node_targeted('servo_bridge', ['--enclave', '/e'])


def test_composed_log_lines_go_to_the_node_that_logged_them() -> None:
    up = BringUp(composed=True, output=None)
    line = '[INFO] [1797444107.858655802] [disturbance_observer]: observing ...'
    assert up.line_node(COMPOSED, line) == 'disturbance_observer'
    sub = '[WARN] [1.5] [hsmic_controller.guard]: held'
    assert up.line_node(COMPOSED, sub) == 'hsmic_controller'
    assert up.line_node(COMPOSED, 'Traceback (most recent call last):') == COMPOSED
    assert up.line_node('servo_bridge', line) == 'servo_bridge'  # separate: by process
    assert up.process_of('hsmic_controller') == COMPOSED


def test_the_composed_process_finishing_with_the_bridge_is_a_clean_run() -> None:
    assert run_failures({COMPOSED: 0}, {COMPOSED: 0}) == []
    assert run_failures({COMPOSED: 1}, {COMPOSED: 1}) == [
        "node 'composed' died: it exited with code 1"]


def test_every_node_has_a_component() -> None:
    from dobhsmic.tools.bringup import NODES

    assert set(COMPONENTS) == set(NODES)


# --------------------------------------------------------------------------- with ROS


@pytest.fixture(scope='module')
def composed_run(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Any]:
    """In-process result and the composed ROS run's output directory."""
    from sim_experiments.loading import load_scenario
    from sim_experiments.ros_run import run_scenario
    from sim_experiments.runner import run_experiment

    scenario = load_scenario('exp3', OVERRIDES)
    inproc = run_experiment(scenario, None, progress=False)
    out = tmp_path_factory.mktemp('composed_run')
    metrics = run_scenario(scenario, out, timeout_s=150.0, plots=False, composed=True)
    return {'inproc': inproc, 'metrics': metrics, 'out': out}


def _series(bag: Path, topic: str) -> np.ndarray:
    from rosbags.rosbag2 import Reader
    from rosbags.typesys import Stores, get_typestore

    store = get_typestore(Stores.ROS2_JAZZY)
    rows = []
    with Reader(bag) as reader:
        conns = [c for c in reader.connections if c.topic == topic]
        for conn, _, raw in reader.messages(connections=conns):
            msg: Any = store.deserialize_cdr(raw, conn.msgtype)
            if hasattr(msg, 'wrench'):
                f, m = msg.wrench.force, msg.wrench.torque
                rows.append([f.x, f.y, f.z, m.x, m.y, m.z])
            else:
                rows.append(list(msg.data))
    return np.array(rows, dtype=float)


@pytest.mark.ros
def test_the_composed_closed_loop_in_lockstep_is_the_in_process_run(
        composed_run: dict[str, Any]) -> None:
    bag = composed_run['out'] / 'run.mcap'
    info = json.loads((bag / 'run_info.json').read_text())
    assert info['exit_codes'] == {COMPOSED: 0}  # one process ran the three nodes
    inproc = composed_run['inproc'].series
    commands = _series(bag, '/forward_position_controller/commands')
    assert commands.shape == inproc['command'].shape
    np.testing.assert_allclose(commands, inproc['command'], rtol=0.0, atol=1e-9)
    wrench = _series(bag, '/disturbance_observer/wrench')
    np.testing.assert_allclose(wrench, inproc['observer_wrench'], rtol=0.0, atol=1e-6)
    assert inproc['observer_wrench'][-1, 2] < -20.0  # the tool presses, the loop acts
    assert np.abs(inproc['command'][-1] - inproc['command'][0]).max() > 1e-4


def _seen(up: BringUp, text: str) -> bool:
    return any(text in ln for lines in list(up.lines.values()) for ln in list(lines))


def _stop_trial(sig: signal.Signals, after_line: str | None, delay_s: float) -> tuple[
        int | None, float, list[str]]:
    """Start the composed nodes (real time, no end); signal them; exit code, time, bad lines.

    ``after_line``: the signal goes ``delay_s`` after the first output line containing it
    (the trial fails if none does within :data:`LINE_TIMEOUT_S`: it would not be the moment
    the case names).
    """
    up = BringUp(mode='realtime', output=None, composed=True,
                 overrides={'servo_bridge': {'duration_s': 0.0}})
    up.start()
    try:
        deadline = time.monotonic() + LINE_TIMEOUT_S
        while after_line is not None and time.monotonic() < deadline and not _seen(
                up, after_line):
            time.sleep(0.05)
        assert after_line is None or _seen(up, after_line), (
            f'expected a line with {after_line!r} within {LINE_TIMEOUT_S} s, got '
            f'{[ln for lines in up.lines.values() for ln in lines][-20:]}')
        time.sleep(delay_s)
        proc = up.processes[COMPOSED]
        t_sig = time.monotonic()
        proc.send_signal(sig)
        try:
            code: int | None = proc.wait(EXIT_TIMEOUT_S)
        except Exception:  # noqa: BLE001 - a timeout is the failure reported below
            code = None
        exit_s = time.monotonic() - t_sig
    finally:
        up.stop()
    lines = [ln for lines in up.lines.values() for ln in lines]
    return code, exit_s, [ln for ln in lines if BAD.search(ln)]


@pytest.mark.ros
@pytest.mark.parametrize(('sig', 'after_line', 'delay_s'), [
    (signal.SIGINT, None, 0.5),                     # during the imports
    (signal.SIGTERM, '-> waiting', 0.5),            # in the 1 kHz loop (controller up)
    (signal.SIGINT, 'realtime mode', 0.0),          # the bridge waits for its peers
])
def test_the_composed_process_stops_cleanly(sig: signal.Signals, after_line: str | None,
                                            delay_s: float) -> None:
    code, exit_s, bad = _stop_trial(sig, after_line, delay_s)
    assert code == 0, (code, bad)
    assert exit_s <= EXIT_TIMEOUT_S
    assert not bad, bad
