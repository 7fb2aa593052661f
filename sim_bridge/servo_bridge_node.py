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
    ``min_subscribers`` matched subscriptions and the command topic a publisher, and then
    until no publisher's matched subscriptions have changed for ``startup_settle_s`` (all
    within ``startup_timeout_s``). Then it publishes the initial state (cycle 0) exactly
    once and waits for the first command (up to ``startup_timeout_s``). Nothing is ever
    re-sent, so the data topics (and a recording of them) carry exactly one message per
    cycle. What makes that safe: every topic is reliable; the bridge's data topics, the
    observer's estimates and, in lockstep, the controller's inputs are transient local, so a
    link that DDS matches only after a sample was published (the observer's estimate to the
    controller, under load) still delivers it, once; and the command publisher was matched
    before cycle 0 was published.
    ``realtime``: wall-clock paced at 1 kHz with the latest command; a cycle that starts
    more than one period late is counted as late (``late_cycles``). A dead or late
    controller is noticed: ``command_timeout_cycles`` cycles without a new command log a
    warning (once, then reminders; its end too), counted in the final summary
    (:class:`sim_bridge.command_watchdog.CommandWatchdog`). The newest command is taken,
    best effort (a lost command is a cycle without one, never a retransmission stall).
    ``/diagnostics`` (1 Hz): cycles, late cycles, commands, cycles without a new command,
    gaps, timeouts.

Timing report (the final log lines, parsed by ``benchmarks/ros_loop.py``): lockstep: the
wall time of the cycles after the start-up handshake, sim time over wall time, and the
round-trip latency of each cycle, from ``/joint_states`` published to the first command
received (observer + controller + DDS); real time: the late-cycle count.

The run ends at ``duration_s`` of sim time (0: never): the final state is published, then
the node exits (``on_finish: exit``) or stays idle rejecting commands (``on_finish: idle``).

Initial pose and world: from the scene sections (profile, seed, workpiece, start) of the
``scenario`` file (:func:`sim_bridge.scene.load_scene`); ``q_initial`` overrides the initial
joints.
"""

from __future__ import annotations

import math
from pathlib import Path
import sys
import time
from typing import Any

from geometry_msgs.msg import WrenchStamped
import numpy as np
from rclpy.duration import Duration
from rclpy.node import Node
from rclpy.publisher import Publisher
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

from dobhsmic.core.description import JOINT_NAMES
from dobhsmic.core.errors import ConfigError
from dobhsmic.nodes import realtime
from dobhsmic.nodes.common import (
    OUTPUT_HISTORY,
    THROTTLE_S,
    ns_to_stamp,
    seconds_to_ns,
    wrench_to_msg,
)
from dobhsmic.nodes.diagnostics import NodeDiagnostics
from dobhsmic.nodes.parameter_table import ParameterTable
from dobhsmic.nodes.parameters import load_schema
from dobhsmic.nodes.process import run_node
from sim_bridge.command_watchdog import CommandWatchdog, WatchdogEvent, bridge_status

NODE_NAME = 'servo_bridge'
QOS = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
LATEST_QOS = QoSProfile(depth=1, reliability=ReliabilityPolicy.BEST_EFFORT)
DATA_QOS = QoSProfile(depth=OUTPUT_HISTORY, reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL)
"""The data topics: a transient-local subscriber matched after a sample was published still
receives it (volatile and best-effort subscribers match too, without history)."""
SCHEMA = load_schema(Path(__file__).with_name(f'{NODE_NAME}_parameters.yaml'))
STARTUP_REPORT_S = 5.0
STOP_POLL_S = 0.05
"""Lockstep: longest single wait for a command, so that a stop request is seen promptly, s."""
"""Lockstep start-up: log the wait for the first command this often, s."""


def _scenario_world(values: dict[str, Any]) -> tuple[Any, Any, np.ndarray, int]:
    """Return ``(world_config, profile, q_initial, seed)`` for the bridge parameters."""
    from sim_bridge.scene import initial_world, load_scene, scene_profile

    scene = load_scene(values['scenario'])
    profile = scene_profile(values['profile'] or scene.profile, scene.workpiece, scene.arm)
    world, q0 = initial_world(scene.workpiece, scene.start, profile, scene.arm)
    if values['q_initial']:
        q0 = np.array(values['q_initial'], dtype=float)
    seed = scene.seed if values['seed'] < 0 else values['seed']
    return world, profile, q0, int(seed)


def _build(values: dict[str, Any]) -> dict[str, Any]:
    realtime.request_from(values)  # validated now (priority range, CPUs available)
    return dict(values)


class ServoBridgeNode(Node):
    """rclpy node wrapping :class:`sim_bridge.simulator.SimulatedRobot`."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(NODE_NAME, **kwargs)
        from sim_bridge.simulator import SimulatedRobot

        self.params = ParameterTable(self, SCHEMA, _build)
        cfg = self.params.config
        world, profile, q0, seed = _scenario_world(cfg)
        self.sim = SimulatedRobot(world, profile, seed=seed, q_initial=q0)
        self.dt_s = float(profile.control_dt_s)
        arm_joints = list(self.sim.joint_names)
        self.joint_names = (arm_joints if list(cfg['joint_names']) == list(JOINT_NAMES)
                            else list(cfg['joint_names']))
        if sorted(self.joint_names) != sorted(arm_joints):
            raise ConfigError(f'joint_names: expected the arm joints {arm_joints} in any order, '
                              f'got {self.joint_names}')
        # Command entries in joint_names order -> simulator (model) order.
        self._to_sim = np.array([self.joint_names.index(n) for n in arm_joints])
        self._from_sim = np.array([arm_joints.index(n) for n in self.joint_names])
        self._extra_names = list(self.sim.extra_joint_names)
        self._identity = self.joint_names == arm_joints
        self.mode = cfg['mode']
        self.signals = self.sim.signals()
        self.command = np.array(q0, dtype=float)
        self.pub_clock = self.create_publisher(Clock, '/clock', QOS)
        self.pub_js = self.create_publisher(JointState, '/joint_states', DATA_QOS)
        self.pub_ft = self.create_publisher(WrenchStamped, '/ft_sensor/wrench', DATA_QOS)
        self.pub_contact = self.create_publisher(WrenchStamped, '~/contact_wrench', DATA_QOS)
        self.sub_cmd = self.create_subscription(
            Float64MultiArray, '/forward_position_controller/commands', self._on_command,
            QOS if self.mode == 'lockstep' else LATEST_QOS)
        self.cycle = 0
        self.commands_received = 0
        self.commands_rejected = 0
        self.commands_after_end = 0  # commands that arrived after duration_s: ignored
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
        self.startup_wait_s: float | None = None  # lockstep: cycle 0 -> its command, wall s
        self._js = JointState()
        self._js.name = self.joint_names + self._extra_names
        self._description_pub: Publisher | None = None
        if cfg['publish_robot_description']:
            self._publish_description(profile)
        self._ft = WrenchStamped()
        self._ft.header.frame_id = 'ft_sensor'
        self._contact = WrenchStamped()
        self._contact.header.frame_id = 'tool0'
        self._clock_msg = Clock()  # (Node._clock is the node clock: do not shadow it)
        self.watchdog = CommandWatchdog(cfg['command_timeout_cycles'], self.dt_s, THROTTLE_S)
        self.diagnostics = NodeDiagnostics(self, 'simulated drive', lambda: bridge_status(self))
        self.get_logger().info(
            f'{self.mode} mode, scenario {cfg["scenario"]!r}, profile {profile.name!r}, '
            f'seed {seed}, dt {self.dt_s * 1e3:.3f} ms, duration '
            f'{cfg["duration_s"] or "unlimited"} s')
        realtime.apply_and_log(realtime.request_from(cfg), self.get_logger())

    def _publish_description(self, profile: Any) -> None:
        """The nominal URDF on the latched ``/robot_description`` (as robot_state_publisher)."""
        from std_msgs.msg import String

        from dobhsmic.nodes.robot_description import LATCHED_QOS, TOPIC
        from sim_bridge.urdf_nominal import nominal_description

        text = nominal_description(self.sim.world.arm, profile)
        publisher = self.create_publisher(String, TOPIC, LATCHED_QOS)
        publisher.publish(String(data=text))
        self._description_pub = publisher

    # ------------------------------------------------------------------ commands

    def _reject(self, why: str) -> None:
        self.commands_rejected += 1
        self.get_logger().error(f'rejected command: {why}; holding the last valid command '
                                f'({self.commands_rejected} rejected so far)',
                                throttle_duration_sec=THROTTLE_S)

    def _on_command(self, msg: Float64MultiArray) -> None:
        if self.finished:
            # The controller answers the final state too: expected, not an error.
            self.commands_after_end += 1
            if self.commands_after_end == 1:
                self.get_logger().info('a command arrived after the end of the run '
                                       '(duration_s reached): ignored')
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
        cmd = np.array(values, dtype=np.float64)
        self.command = cmd if self._identity else cmd[self._to_sim]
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
        if self._extra_names:
            order = self._from_sim
            js.position = sig.q_rad[order].tolist() + self.sim.extra_joint_positions().tolist()
            js.velocity = (sig.dq_rad_s[order].tolist()
                           + self.sim.extra_joint_velocities().tolist())
            js.effort = sig.tau_nm[order].tolist() + [0.0] * len(self._extra_names)
        elif self._identity:
            js.position = sig.q_rad.tolist()
            js.velocity = sig.dq_rad_s.tolist()
            js.effort = sig.tau_nm.tolist()
        else:
            order = self._from_sim
            js.position = sig.q_rad[order].tolist()
            js.velocity = sig.dq_rad_s[order].tolist()
            js.effort = sig.tau_nm[order].tolist()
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
            f'{self.timeouts} lockstep timeouts, {self.late_cycles} late cycles'
            + (f', {self.watchdog.summary()}' if self.mode == 'realtime' else ''))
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

    def _matched(self) -> tuple[int, ...]:
        """Matched subscriptions of every publisher, and the command publishers."""
        return (self.pub_clock.get_subscription_count(), self.pub_js.get_subscription_count(),
                self.pub_ft.get_subscription_count(), self.pub_contact.get_subscription_count(),
                self.sub_cmd.get_publisher_count())

    def wait_for_peers(self, ex: Any, ok: Any = lambda: True) -> None:
        """Start-up: wait for subscribers and a command publisher, then for discovery to settle.

        Settled means: no matched subscription (of any publisher) has come or gone for
        ``startup_settle_s``, so a node whose subscriptions are discovered one after the
        other (the controller's wrench topic after its joint states) is matched on all of
        them before cycle 0 is published. Returns early when ``ok()`` turns False (stop).
        """
        cfg = self.params.config
        deadline = time.monotonic() + cfg['startup_timeout_s']
        while ok() and time.monotonic() < deadline:
            if (self.pub_js.get_subscription_count() >= cfg['min_subscribers']
                    and (cfg['min_subscribers'] == 0
                         or self.sub_cmd.get_publisher_count() >= 1)):
                break
            ex.spin_once(timeout_sec=0.02)
        else:
            if not ok():
                return
            self.get_logger().warning(
                f'start-up: expected {cfg["min_subscribers"]} /joint_states subscribers and '
                f'a command publisher, got {self.pub_js.get_subscription_count()} and '
                f'{self.sub_cmd.get_publisher_count()}; starting anyway')
        matched = self._matched()
        stable_since = time.monotonic()
        while ok() and time.monotonic() - stable_since < cfg['startup_settle_s']:
            if time.monotonic() > deadline:
                self.get_logger().warning('start-up: matched subscriptions still changing '
                                          f'({matched}); starting anyway')
                break
            ex.spin_once(timeout_sec=0.01)
            now_matched = self._matched()
            if now_matched != matched:
                matched, stable_since = now_matched, time.monotonic()
        self._fresh_command = False

    def run_loop(self, ex: Any, ok: Any) -> None:
        """The process's loop (:func:`dobhsmic.nodes.process.run_nodes` calls it).

        It spins ``ex`` while it waits (for peers, for a command, for the next period), so
        in a composed process the other nodes' callbacks run inside it. Stops when ``ok()``
        is False (stop request, or a node of the process asked to exit).
        """
        self.wait_for_peers(ex, ok)
        if self.mode == 'lockstep':
            self._run_lockstep(ex, ok)
        else:
            self._run_realtime(ex, ok)
        while ok() and not self.exit_requested:  # idle after the end (or linger, then exit)
            ex.spin_once(timeout_sec=0.05)
            if self._exit_at is not None and time.monotonic() >= self._exit_at:
                self.exit_requested = True

    def _wait_for_first_command(self, ex: Any, ok: Any) -> None:
        """Lockstep start-up: cycle 0 is out (once); wait for its command, never re-send."""
        cfg = self.params.config
        start = time.monotonic()
        deadline = start + cfg['startup_timeout_s']
        report = start + STARTUP_REPORT_S
        while ok() and not self._fresh_command:
            ex.spin_once(timeout_sec=0.01)
            now = time.monotonic()
            if now > deadline:
                self.get_logger().warning(
                    f'start-up: no command for cycle 0 within {cfg["startup_timeout_s"]} s '
                    f'({self._delivery()}); holding q_initial')
                return
            if now > report:
                report = now + STARTUP_REPORT_S
                self.get_logger().info(f'start-up: waiting for the command of cycle 0 for '
                                       f'{now - start:.1f} s ({self._delivery()})')
        self.startup_wait_s = time.monotonic() - start
        self.get_logger().info(f'start-up: the command of cycle 0 arrived '
                               f'{self.startup_wait_s:.3f} s after cycle 0 was published')

    def _delivery(self) -> str:
        """Whether every matched subscriber has acknowledged the initial state (reliable)."""
        acked = self.pub_js.wait_for_all_acked(Duration(seconds=0))
        return (f'/joint_states cycle 0 {"acknowledged" if acked else "not yet acknowledged"}'
                f' by its {self.pub_js.get_subscription_count()} subscribers')

    def _run_lockstep(self, ex: Any, ok: Any) -> None:
        cfg = self.params.config
        self.publish_signals()
        self._wait_for_first_command(ex, ok)
        t_loop = time.perf_counter()
        cycle0 = self.cycle
        while ok() and not self._done():
            if not self._fresh_command:
                wait_until = time.monotonic() + cfg['lockstep_timeout_s']
                while ok() and not self._fresh_command:
                    # In slices: a stop request (SIGTERM/SIGINT) is seen within STOP_POLL_S,
                    # not after the whole timeout (spin_once returns at the first callback).
                    ex.spin_once(timeout_sec=min(cfg['lockstep_timeout_s'], STOP_POLL_S))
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
            event = self.watchdog.step(self._fresh_command)
            self._fresh_command = False
            if event is not None:
                self._log_watchdog(event)
            self.step_once()
            self.publish_signals()
        if ok():
            self._finish()


    def _log_watchdog(self, event: WatchdogEvent) -> None:
        if event.severity == 'warning':  # one call site per severity (rclpy requires it)
            self.get_logger().warning(event.text)
        else:
            self.get_logger().info(event.text)


def main(args: list[str] | None = None) -> int:
    """Run the ``servo_bridge`` executable (the Jazzy main pattern of the other nodes).

    :func:`dobhsmic.nodes.process.run_node` runs the bridge's own timed loop
    (:meth:`ServoBridgeNode.run_loop`) in place of the ``spin_once`` loop; ``ok()`` turns
    False on SIGINT/SIGTERM.
    """
    return run_node(ServoBridgeNode, args, logger_name=NODE_NAME, flush_timeout_s=5.0)


if __name__ == '__main__':
    sys.exit(main())
