"""The ``servo_bridge`` node: the simulated arm (:class:`SimulatedRobot`) behind ROS topics.

Subscriptions:
    ``/forward_position_controller/commands`` (std_msgs/Float64MultiArray): 6 joint positions
    (rad) in ``joint_names`` order. Wrong length, NaN/Inf, or a command after the bridge
    stopped is rejected with a throttled error; the last valid command is held.

Publications (header stamp = sim time of the signals; ``/clock`` first, then
``/joint_states`` (what the observer and the controller wait for), then the wrenches; a
wrench topic without a matched subscription is not serialised):
    ``/clock`` (rosgraph_msgs/Clock); ``/joint_states`` (sensor_msgs/JointState: position =
    encoder, velocity = motor velocity signal, effort = joint torque from motor current);
    ``/ft_sensor/wrench`` (WrenchStamped, raw, frame ``ft_sensor``, on the robot, shaft
    weight included); ``~/contact_wrench`` (WrenchStamped, exact contact wrench on the
    robot, frame ``tool0``, evaluation only).

Modes:
    ``lockstep``: cycle ``k`` publishes the signals at ``t_k`` and waits until a command
    arrives (that command is ``command_k``) or ``lockstep_timeout_s`` of wall time passes
    (then the last command is held and the timeout counted); then it steps. Deterministic.
    Start-up handshake: before the first cycle the bridge waits until ``/joint_states`` has
    ``min_subscribers`` matched subscriptions and the command topic a publisher (or
    ``startup_timeout_s``), then ``startup_settle_s``; the initial state is re-sent every
    ``startup_resend_s`` until the first command arrives (the nodes treat an identical
    stamp as a resend).
    ``realtime``: wall-clock paced at 1 kHz with the latest command; a cycle that starts
    more than one period late is counted as late (``late_cycles``).

Timing report (the final log lines, parsed by ``benchmarks/ros_loop.py``): lockstep: the
wall time of the cycles after the start-up handshake, sim time over wall time, and the
round-trip latency of each cycle, from ``/joint_states`` published to the first command
received (observer + controller + DDS); real time: the late-cycle count.

The run ends at ``duration_s`` of sim time (0: never): the final state is published, then
the node exits (``on_finish: exit``) or stays idle rejecting commands (``on_finish: idle``).

Initial pose and world: from the scenario (:func:`sim_bridge.experiment.build_world`);
``q_initial`` overrides the initial joints.
"""

from __future__ import annotations

import math
import os
from pathlib import Path
import re
import signal
import subprocess
import sys
import time
from typing import Any

from geometry_msgs.msg import WrenchStamped
import numpy as np
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

from dobhsmic.core.description import JOINT_NAMES
from dobhsmic.core.errors import ConfigError
from dobhsmic.nodes.common import (
    THROTTLE_S,
    ParameterTable,
    ParamSpec,
    ns_to_stamp,
    run_node,
    seconds_to_ns,
    wrench_to_msg,
)

NODE_NAME = 'servo_bridge'
QOS = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
MODES = ('lockstep', 'realtime')

PARAMS = (
    ParamSpec('scenario', 'exp3', 'scenario name (config/scenarios/NAME.yaml) or file: world, '
              'initial pose, profile and seed', kind='str', read_only=True),
    ParamSpec('profile', '', "simulation profile name or file ('' = the scenario's)",
              kind='str', read_only=True),
    ParamSpec('seed', -1, "random seed (-1 = the scenario's)", kind='int', low=-1,
              high=2**31 - 1, read_only=True),
    ParamSpec('mode', 'lockstep', 'lockstep (deterministic, waits for each command) or '
              'realtime (wall-clock paced)', kind='str', choices=MODES, read_only=True),
    ParamSpec('joint_names', list(JOINT_NAMES), 'joint order of commands and joint states',
              kind='str_array', length=6, read_only=True),
    ParamSpec('q_initial', [], "initial joint positions, rad ([] = the scenario's contact "
              'pose)', kind='float_array', length=6, allow_empty=True, low=-10.0, high=10.0,
              read_only=True),
    ParamSpec('duration_s', 0.0, 'sim time after which the run ends (0 = never), s',
              low=0.0, high=1e6),
    ParamSpec('on_finish', 'exit', 'at duration_s: exit the process, or stay idle',
              kind='str', choices=('exit', 'idle')),
    ParamSpec('finish_linger_s', 0.5, 'on_finish exit: keep the node alive this long after '
              'the final state so reliable deliveries complete, s', low=0.0, high=60.0),
    ParamSpec('ft_publish_divisor', 1, 'publish /ft_sensor/wrench every N cycles', kind='int',
              low=1, high=1000),
    ParamSpec('contact_publish_divisor', 1, 'publish ~/contact_wrench every N cycles',
              kind='int', low=1, high=1000),
    ParamSpec('lockstep_timeout_s', 1.0, 'lockstep: wall time to wait for a command before '
              'holding the last one, s', low=1e-3, high=600.0),
    ParamSpec('min_subscribers', 2, 'lockstep start-up: matched /joint_states subscriptions '
              'to wait for', kind='int', low=0, high=100, read_only=True),
    ParamSpec('startup_timeout_s', 30.0, 'start-up: wall time to wait for subscribers and '
              'for the first command, s', low=0.0, high=3600.0, read_only=True),
    ParamSpec('startup_settle_s', 0.3, 'start-up: extra wall time after discovery, s',
              low=0.0, high=60.0, read_only=True),
    ParamSpec('startup_resend_s', 0.5, 'lockstep start-up: re-send the initial state this '
              'often until the first command arrives, s', low=0.01, high=60.0,
              read_only=True),
    ParamSpec('late_tolerance_s', 0.001, 'realtime: a cycle starting later than this after '
              'its deadline counts as late, s', low=0.0, high=1.0),
)


def _scenario_world(values: dict[str, Any]) -> tuple[Any, Any, np.ndarray, int]:
    """Return ``(world_config, profile, q_initial, seed)`` for the bridge parameters."""
    from sim_bridge.experiment import build_world, load_scenario, scenario_profile

    scenario = load_scenario(values['scenario'])
    profile = scenario_profile(scenario, values['profile'] or None)
    world, q0 = build_world(scenario, profile)
    if values['q_initial']:
        q0 = np.array(values['q_initial'], dtype=float)
    seed = scenario.seed if values['seed'] < 0 else values['seed']
    return world, profile, q0, int(seed)


def _build(values: dict[str, Any]) -> dict[str, Any]:
    names = tuple(values['joint_names'])
    if len(set(names)) != len(names):
        raise ConfigError(f'joint_names: expected distinct names, got {list(names)}')
    return dict(values)


class ServoBridgeNode(Node):
    """rclpy node wrapping :class:`sim_bridge.simulator.SimulatedRobot`."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(NODE_NAME, **kwargs)
        from sim_bridge.simulator import SimulatedRobot

        self.params = ParameterTable(self, PARAMS, _build)
        cfg = self.params.config
        world, profile, q0, seed = _scenario_world(cfg)
        self.sim = SimulatedRobot(world, profile, seed=seed, q_initial=q0)
        self.dt_s = float(profile.control_dt_s)
        self.joint_names = list(cfg['joint_names'])
        self.mode = cfg['mode']
        self.signals = self.sim.signals()
        self.command = np.array(q0, dtype=float)
        self.pub_clock = self.create_publisher(Clock, '/clock', QOS)
        self.pub_js = self.create_publisher(JointState, '/joint_states', QOS)
        self.pub_ft = self.create_publisher(WrenchStamped, '/ft_sensor/wrench', QOS)
        self.pub_contact = self.create_publisher(WrenchStamped, '~/contact_wrench', QOS)
        self.sub_cmd = self.create_subscription(
            Float64MultiArray, '/forward_position_controller/commands', self._on_command, QOS)
        self.cycle = 0
        self.commands_received = 0
        self.commands_rejected = 0
        self.timeouts = 0
        self.late_cycles = 0
        self.clamped_cycles = 0
        self.finished = False
        self.exit_requested = False
        self._exit_at: float | None = None
        self.exit_code = 0
        self._fresh_command = False
        self._t_published: float | None = None  # lockstep: wall time of the last state
        self.latencies_s: list[float] = []  # lockstep: joint state -> command, per cycle
        self.loop_wall_s = 0.0  # wall time of the cycles after the start-up handshake
        self.loop_cycles = 0
        self._js = JointState()
        self._js.name = self.joint_names
        self._ft = WrenchStamped()
        self._ft.header.frame_id = 'ft_sensor'
        self._contact = WrenchStamped()
        self._contact.header.frame_id = 'tool0'
        self._clock_msg = Clock()  # (Node._clock is the node clock: do not shadow it)
        self.get_logger().info(
            f'{self.mode} mode, scenario {cfg["scenario"]!r}, profile {profile.name!r}, '
            f'seed {seed}, dt {self.dt_s * 1e3:.3f} ms, duration '
            f'{cfg["duration_s"] or "unlimited"} s')

    # ------------------------------------------------------------------ commands

    def _reject(self, why: str) -> None:
        self.commands_rejected += 1
        self.get_logger().error(f'rejected command: {why}; holding the last valid command '
                                f'({self.commands_rejected} rejected so far)',
                                throttle_duration_sec=THROTTLE_S)

    def _on_command(self, msg: Float64MultiArray) -> None:
        if self.finished:
            self._reject('the bridge has stopped (duration_s reached)')
            return
        values = msg.data
        if len(values) != len(self.joint_names):
            self._reject(f'expected {len(self.joint_names)} joint positions, got '
                         f'{len(values)}')
            return
        # A sum is finite iff every term is (unless it overflows: then check each).
        if not math.isfinite(sum(values)) and not all(map(math.isfinite, values)):
            self._reject(f'expected finite joint positions, got {list(values)}')
            return
        self.command = np.array(values, dtype=np.float64)
        self.commands_received += 1
        self._fresh_command = True
        if self._t_published is not None:
            self.latencies_s.append(time.perf_counter() - self._t_published)
            self._t_published = None

    # ------------------------------------------------------------------ signals

    def publish_signals(self) -> None:
        """Publish ``/clock``, ``/joint_states``, then the F/T and contact wrenches.

        ``/joint_states`` goes right after ``/clock`` because the observer and the controller
        wait for it; the wrenches follow (the controller's exact input sync accepts its
        wrench before or after the joint state of the same stamp). A wrench topic without
        a matched subscription is skipped (volatile QoS: the message would be lost anyway).
        """
        sig = self.signals
        stamp_ns = seconds_to_ns(sig.t_s)
        ns_to_stamp(stamp_ns, self._clock_msg.clock)
        self.pub_clock.publish(self._clock_msg)
        js = self._js
        ns_to_stamp(stamp_ns, js.header.stamp)
        js.position = sig.q_rad.tolist()
        js.velocity = sig.dq_rad_s.tolist()
        js.effort = sig.tau_nm.tolist()
        self.pub_js.publish(js)
        cfg = self.params.config
        if self.cycle % cfg['ft_publish_divisor'] == 0 and self.pub_ft.get_subscription_count():
            ns_to_stamp(stamp_ns, self._ft.header.stamp)
            wrench_to_msg(sig.ft_wrench_sensor, self._ft)
            self.pub_ft.publish(self._ft)
        if (self.cycle % cfg['contact_publish_divisor'] == 0
                and self.pub_contact.get_subscription_count()):
            ns_to_stamp(stamp_ns, self._contact.header.stamp)
            wrench_to_msg(sig.contact_wrench_tool0, self._contact)
            self.pub_contact.publish(self._contact)

    def step_once(self) -> None:
        """Advance one control cycle with the current command."""
        self.signals = self.sim.step(self.command)
        self.cycle += 1
        if self.signals.command_clamped:
            self.clamped_cycles += 1
            self.get_logger().warning('command outside the joint limits: clamped '
                                      f'({self.clamped_cycles} cycles so far)',
                                      throttle_duration_sec=THROTTLE_S)

    def _done(self) -> bool:
        duration = self.params.config['duration_s']
        return bool(duration > 0.0 and self.signals.t_s >= duration - 0.5 * self.dt_s)

    def _finish(self) -> None:
        self.finished = True
        self.get_logger().info(
            f'finished at t = {self.signals.t_s:.3f} s after {self.cycle} cycles: '
            f'{self.commands_received} commands, {self.commands_rejected} rejected, '
            f'{self.timeouts} lockstep timeouts, {self.late_cycles} late cycles')
        if self.mode == 'lockstep' and self.loop_cycles:
            self.get_logger().info(self.timing_report())
        if self.params.config['on_finish'] == 'exit':
            self._exit_at = time.monotonic() + self.params.config['finish_linger_s']

    def timing_report(self) -> str:
        """One line: cycles, wall time, sim/wall and the lockstep round-trip latency."""
        wall = self.loop_wall_s
        ratio = self.loop_cycles * self.dt_s / wall if wall > 0.0 else math.nan
        text = (f'timing: {self.loop_cycles} cycles in {wall:.3f} s wall, sim/wall '
                f'{ratio:.3f}')
        lat = np.array(self.latencies_s) * 1e3
        if lat.size:
            text += (f'; latency joint state -> command over {lat.size} cycles: median '
                     f'{float(np.median(lat)):.3f} ms, p99 {float(np.percentile(lat, 99)):.3f}'
                     f' ms, max {float(lat.max()):.3f} ms')
        return text

    # ------------------------------------------------------------------ loops

    def wait_for_peers(self, ex: Any) -> None:
        """Start-up: wait for subscribers / a command publisher, then settle."""
        cfg = self.params.config
        deadline = time.monotonic() + cfg['startup_timeout_s']
        while time.monotonic() < deadline:
            if (self.pub_js.get_subscription_count() >= cfg['min_subscribers']
                    and (cfg['min_subscribers'] == 0
                         or self.sub_cmd.get_publisher_count() >= 1)):
                break
            ex.spin_once(timeout_sec=0.02)
        else:
            self.get_logger().warning(
                f'start-up: expected {cfg["min_subscribers"]} /joint_states subscribers and '
                f'a command publisher, got {self.pub_js.get_subscription_count()} and '
                f'{self.sub_cmd.get_publisher_count()}; starting anyway')
        settle = time.monotonic() + cfg['startup_settle_s']
        while time.monotonic() < settle:
            ex.spin_once(timeout_sec=0.01)
        self._fresh_command = False

    def run(self, ex: Any, ok: Any) -> None:
        """Main loop (called by :func:`main`); ``ok()`` is ``rclpy.ok``."""
        self.wait_for_peers(ex)
        if self.mode == 'lockstep':
            self._run_lockstep(ex, ok)
        else:
            self._run_realtime(ex, ok)
        while ok() and not self.exit_requested:  # idle after the end (or linger, then exit)
            ex.spin_once(timeout_sec=0.05)
            if self._exit_at is not None and time.monotonic() >= self._exit_at:
                self.exit_requested = True

    def _run_lockstep(self, ex: Any, ok: Any) -> None:
        cfg = self.params.config
        self.publish_signals()
        # Start-up: re-send the initial state until the first command arrives.
        deadline = time.monotonic() + cfg['startup_timeout_s']
        resend = time.monotonic() + cfg['startup_resend_s']
        while ok() and not self._fresh_command:
            ex.spin_once(timeout_sec=0.01)
            now = time.monotonic()
            if now > deadline:
                self.get_logger().warning('start-up: no command received; holding q_initial')
                break
            if now > resend:
                resend = now + cfg['startup_resend_s']
                self.publish_signals()
        t_loop = time.perf_counter()
        cycle0 = self.cycle
        while ok() and not self._done():
            if not self._fresh_command:
                wait_until = time.monotonic() + cfg['lockstep_timeout_s']
                while ok() and not self._fresh_command:
                    ex.spin_once(timeout_sec=cfg['lockstep_timeout_s'])
                    if not self._fresh_command and time.monotonic() > wait_until:
                        self.timeouts += 1
                        self.get_logger().warning(
                            f'lockstep: no command for cycle {self.cycle} within '
                            f'{cfg["lockstep_timeout_s"]} s; holding the last command '
                            f'({self.timeouts} timeouts)', throttle_duration_sec=THROTTLE_S)
                        break
            self._fresh_command = False
            self._t_published = None
            self.step_once()
            self.publish_signals()
            self._t_published = time.perf_counter()
        self._t_published = None
        self.loop_wall_s = time.perf_counter() - t_loop
        self.loop_cycles = self.cycle - cycle0
        if ok():
            self._finish()

    def _run_realtime(self, ex: Any, ok: Any) -> None:
        cfg = self.params.config
        period = self.dt_s
        self.publish_signals()
        next_t = time.monotonic() + period
        while ok() and not self._done():
            while True:
                remaining = next_t - time.monotonic()
                if remaining <= 0.0:
                    break
                ex.spin_once(timeout_sec=min(remaining, period))
            late = time.monotonic() - next_t
            if late > cfg['late_tolerance_s']:
                self.late_cycles += 1
            if late > 0.1:  # far behind (e.g. suspended): resynchronise
                next_t = time.monotonic()
            next_t += period
            self.step_once()
            self.publish_signals()
        if ok():
            self._finish()


def main(args: list[str] | None = None) -> int:
    """Run the ``servo_bridge`` executable (the Jazzy main pattern of the other nodes).

    :func:`dobhsmic.nodes.common.run_node` with the bridge's own timed loop
    (:meth:`ServoBridgeNode.run`) in place of the ``spin_once`` loop.
    """
    import rclpy

    def spin(node: ServoBridgeNode, ex: Any) -> None:
        node.run(ex, rclpy.ok)

    return run_node(ServoBridgeNode, args, spin=spin, logger_name=NODE_NAME,
                    flush_timeout_s=5.0)


if __name__ == '__main__':
    sys.exit(main())


# ---------------------------------------------------------------------------- scenario runs


def scenario_node_parameters(scenario: Any) -> dict[str, dict[str, Any]]:
    """Parameters of the three nodes that reproduce ``run_experiment(scenario)`` over ROS.

    Observer and controller get the same model, gains, friction, start-up timing, start pose
    (``q_start`` = the scenario's initial joints) and straight-line trajectory as the
    in-process runner builds (:mod:`sim_bridge.experiment`).

    Args:
        scenario: A :class:`sim_bridge.experiment.Scenario`.

    Returns:
        ``{node: {parameter: value}}`` (the bridge's ``scenario`` is set by the caller).
    """
    from sim_bridge import experiment as exp

    profile = exp.scenario_profile(scenario)
    urdf = str(exp.nominal_urdf(scenario.profile, scenario.observer.model))
    friction = exp.nominal_friction(profile, scenario.observer.model)
    _, q0 = exp.build_world(scenario, profile)
    motion = scenario.motion
    duration = float(exp._default_trajectory(scenario, np.eye(4)).duration_s) if \
        motion.length_m > 0 else 0.0
    t_end = duration + float(getattr(motion, 'hold_after_s', 0.0))
    comp = scenario.observer.compensation_file or ''
    ctrl = scenario.controller
    return {
        'servo_bridge': {'profile': scenario.profile, 'seed': int(scenario.seed),
                         'duration_s': t_end, 'on_finish': 'exit'},
        'disturbance_observer': {
            'model_file': urdf, 'gains_per_s': [float(v) for v in exp.observer_gains(scenario)],
            'dt_s': exp.CONTROL_DT_S,
            'friction.viscous_nm_s_rad': [float(v) for v in friction.viscous_nm_s_rad],
            'friction.coulomb_nm': [float(v) for v in friction.coulomb_nm],
            'friction.sign_velocity_rad_s': float(friction.sign_velocity_rad_s),
            'compensation_file': str(comp)},
        'hsmic_controller': {
            'model_file': urdf, 'controller_type': ctrl.type, 'gain_set': ctrl.gain_set,
            'desired_force_n': float(ctrl.desired_force_n), 'dt_s': exp.CONTROL_DT_S,
            'q_start': [float(v) for v in q0],
            'trajectory.direction': [float(v) for v in motion.unit_direction],
            'trajectory.length_m': float(motion.length_m),
            'trajectory.speed_m_s': float(motion.speed_m_s),
            'startup.engage_delay_s': float(scenario.timing.engage_delay_s),
            'startup.ramp_s': float(scenario.timing.ramp_s),
            'wrench_source': ctrl.force_source},
    }


RECORD_TOPICS = {
    '/joint_states': 'sensor_msgs/msg/JointState',
    '/disturbance_observer/wrench': 'geometry_msgs/msg/WrenchStamped',
    '/disturbance_observer/naive_wrench': 'geometry_msgs/msg/WrenchStamped',
    '/ft_sensor/wrench': 'geometry_msgs/msg/WrenchStamped',
    '/servo_bridge/contact_wrench': 'geometry_msgs/msg/WrenchStamped',
    '/forward_position_controller/commands': 'std_msgs/msg/Float64MultiArray',
    '/hsmic_controller/state': 'std_msgs/msg/Float64MultiArray',
    '/clock': 'rosgraph_msgs/msg/Clock',
}


def run_scenario(scenario: Any, out_dir: str | Path, *, timeout_s: float = 3600.0,
                 output: Any = None, plots: bool = True, attempts: int = 3) -> dict[str, Any]:
    """Run a scenario through the three node processes in lockstep, record and analyse it.

    Writes ``out_dir/run.mcap`` (bag folder with ``run_info.json``), ``metrics.json``,
    ``series.npz`` and the plots (:mod:`dobhsmic.tools.analyze`). A run whose bag misses
    messages (seen rarely on this host: the in-process recorder matched to the observer and
    controller but received nothing from them) is repeated, up to ``attempts`` times; the
    lockstep run is deterministic, so a repeat gives the same result.

    Args:
        scenario: A :class:`sim_bridge.experiment.Scenario` (overrides included).
        out_dir: Output directory.
        timeout_s: Wall-clock limit of one run.
        output: Where node logs go (default: stderr).
        plots: Write the plots.
        attempts: Runs tried before giving up on an incomplete bag.

    Returns:
        The metrics dictionary (``wall_time_s`` is the ROS run's).

    Raises:
        ConfigError: When a node crashed, the run timed out or every bag was incomplete.
    """
    import json
    import shutil
    import tempfile

    import yaml

    from dobhsmic.tools.analyze import RUN_INFO, analyze
    from dobhsmic.tools.bringup import BringUp, ensure_ros_environment

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    bag = out / 'run.mcap'
    # One ROS domain for the nodes AND the recorder process, chosen before either starts.
    ensure_ros_environment(announce=sys.stderr if output is None else output)
    params = scenario_node_parameters(scenario)
    expected = int(round(params['servo_bridge']['duration_s'] * 1000.0)) + 1
    counts: dict[str, int] = {}
    codes: dict[str, int | None] = {}
    finished = False
    wall = 0.0
    for attempt in range(max(1, attempts)):
        if bag.exists():
            shutil.rmtree(bag) if bag.is_dir() else bag.unlink()
        with tempfile.TemporaryDirectory(prefix='dobhsmic_scn_') as tmp:
            scn_file = Path(tmp) / f'{scenario.name}.yaml'
            data = scenario.to_dict()
            data.pop('source_file', None)
            scn_file.write_text(yaml.safe_dump(data, sort_keys=False))
            params['servo_bridge']['scenario'] = str(scn_file)
            # The recorder is a third /joint_states subscriber the bridge waits for; it
            # subscribes /joint_states only once its other subscriptions are matched.
            params['servo_bridge']['min_subscribers'] = 3
            up = BringUp(mode='lockstep', overrides=params,
                         output=sys.stderr if output is None else output)
            # The recorder runs as its own process (``dobhsmic record``), like the nodes.
            rec_cmd = [sys.executable, '-m', 'dobhsmic.tools.record', '-o', str(bag),
                       '--use-sim-time', '--gate', '/joint_states']
            for topic, type_name in RECORD_TOPICS.items():
                rec_cmd += ['--type', f'{topic}={type_name}']
            rec_cmd += list(RECORD_TOPICS)
            rec = subprocess.Popen(rec_cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                                   text=True, env=dict(os.environ, PYTHONUNBUFFERED='1'))
            wall0 = time.perf_counter()
            try:
                up.start()
                finished = up.wait(timeout_s=timeout_s)
                wall = time.perf_counter() - wall0
                time.sleep(2.0)  # let the recorder drain what the observer/controller sent last
            finally:
                codes = up.stop()
                rec.send_signal(signal.SIGINT)
                try:
                    rec_out, _ = rec.communicate(timeout=30.0)
                except subprocess.TimeoutExpired:
                    rec.kill()
                    rec_out, _ = rec.communicate()
        counts = {m.group(1): int(m.group(2))
                  for m in re.finditer(r'^(/\S+): (\d+) messages$', rec_out, re.MULTILINE)}
        counts = {t: counts.get(t, 0) for t in RECORD_TOPICS}
        if not finished:
            break
        short = {t: n for t, n in counts.items() if n < expected}
        if not short:
            break
        print(f'run {attempt + 1} of {scenario.name}: bag incomplete {short} (expected '
              f'{expected} each); repeating', file=sys.stderr)
    if not finished:
        raise ConfigError(f'ROS run of {scenario.name}: expected the bridge to finish, got '
                          f'exit codes {codes} (timeout {timeout_s} s or a node crashed)')
    if any(n < expected for n in counts.values()):
        raise ConfigError(f'ROS run of {scenario.name}: expected {expected} messages per '
                          f'topic in the bag, got {counts}')
    ctrl = scenario.controller
    motion_end = params['servo_bridge']['duration_s'] - float(
        getattr(scenario.motion, 'hold_after_s', 0.0))
    has_ctrl = ctrl.type != 'none'
    info = {'scenario': scenario.name, 'profile': scenario.profile, 'seed': scenario.seed,
            'controller': ctrl.type, 'force_source': ctrl.force_source if has_ctrl else None,
            'gain_set': ctrl.gain_set if has_ctrl else None,
            'desired_force_n': ctrl.desired_force_n if has_ctrl else None,
            'window_s': [scenario.timing.window_start_s, motion_end],
            'sim_time_s': params['servo_bridge']['duration_s'], 'wall_time_s': wall,
            'urdf': params['hsmic_controller']['model_file'], 'exit_codes': codes}
    (bag / RUN_INFO).write_text(json.dumps(info, indent=2) + '\n')
    metrics = analyze(bag, out, plots=plots)
    metrics['ros'] = True
    (out / 'metrics.json').write_text(json.dumps(metrics, indent=2, allow_nan=True) + '\n')
    return metrics
