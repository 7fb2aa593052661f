"""A real-time closed-loop session with a fault injector and a recorder (fault campaigns).

:class:`FaultSession` starts the three nodes in **real-time** mode (the bridge wall-clock
paced, like a hardware driver; the controller on the latest inputs), the bridge being
:class:`sim_experiments.fault_bridge.FaultInjectingBridge`, plus ``cpu_hogs`` CPU-bound processes
beside them if asked. In its own process it records, without any 1 kHz subscription of its
own except ``~/state``:

- the simulator's exact contact force along tool0 Z and the bridge's cycle counters (late
  cycles, cycles without a new command, the held command) from ``/servo_bridge/probe``;
- the controller's ``~/state`` (phase code, force error) with its receive time;
- every log line of the nodes with its receive time.

and injects the faults of :class:`Fault`: ``~/enable`` off for a while, SIGKILL + restart or
SIGSTOP/SIGCONT of a node, a spoofed wrench then ``~/reset``, a faulty joint-state sample.

Wall times are ``time.monotonic()``; :meth:`Recording.sim_time` maps them to simulation time
through the probes' receive times.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
import math
import os
from pathlib import Path
import re
import shutil
import signal
import subprocess
import sys
import threading
import time
from typing import Any, TextIO

import numpy as np

from dobhsmic.nodes.gc_tuning import FROZEN_LOG
from dobhsmic.tools.bringup import BringUp

FAULT_BRIDGE_MODULE = 'sim_experiments.fault_bridge'
CONTROLLER = 'hsmic_controller'
OBSERVER = 'disturbance_observer'
HOG_CODE = 'while True:\n    pass\n'
WRENCH_TOPIC = '/servo_bridge/inject/wrench_fz'
RECORDER_PRIORITY_BELOW = 10
"""The recorder thread's SCHED_FIFO priority is the nodes' minus this (when they have one)."""
JOINT_FAULT_TOPIC = '/servo_bridge/inject/joint_state_fault'


def fifo_available(priority: int) -> bool:
    """Whether processes can be started under ``SCHED_FIFO`` ``priority`` here (``chrt``)."""
    if priority <= 0 or shutil.which('chrt') is None:
        return False
    try:
        done = subprocess.run(['chrt', '-f', str(priority), 'true'], check=False,
                              capture_output=True, timeout=10.0)
    except (OSError, subprocess.TimeoutExpired):
        return False
    return done.returncode == 0


@dataclass(frozen=True)
class Fault:
    """One injected fault.

    Attributes:
        name: Case name (report row).
        kind: ``hold`` (``~/enable`` off for ``duration_s``), ``restart`` (SIGKILL ``target``,
            then start it again), ``stall`` (SIGSTOP ``target`` for ``duration_s``, then
            SIGCONT), ``spoof_wrench`` (``value`` N published as the observer's fz, then
            ``~/reset`` after ``duration_s``), ``joint_state`` (one faulty sample ``arg`` of
            :data:`sim_experiments.fault_bridge.JOINT_STATE_FAULTS`).
        duration_s: Length of the fault, s.
        target: Node of ``restart`` / ``stall``.
        arg: Joint-state fault name.
        value: Spoofed fz, N.
    """

    name: str
    kind: str
    duration_s: float = 0.0
    target: str = OBSERVER
    arg: str = ''
    value: float = 0.0


@dataclass
class Injection:
    """When a fault was applied, in wall time (``time.monotonic()``) and simulation time.

    Attributes:
        fault: The fault.
        wall_start: Wall time the fault began.
        wall_end: Wall time the fault was removed (the disturbance ended).
        sim_start: Simulation time at ``wall_start``, s.
        sim_end: Simulation time at ``wall_end``, s.
    """

    fault: Fault
    wall_start: float
    wall_end: float
    sim_start: float = float('nan')
    sim_end: float = float('nan')


@dataclass
class Recording:
    """What a session recorded (appended to by the ROS callbacks; see the module docstring).

    Attributes:
        contact: ``(t_s, fz_n)`` of every cycle the probes carried.
        probes: ``(wall, t_s, cycle, late_cycles, commands, stale_cycles, injected, q(6))``;
            ``wall`` is the bridge's ``time.monotonic()`` when it published the probe (the
            same clock in every process), so the mapping to simulation time does not depend
            on how late this process handled the probe.
        raw_states: ``(wall, serialized ~/state)``; :attr:`states` decodes them.
        diagnostics: ``(wall, status name, level, message, {key: value})`` of
            ``/diagnostics`` (receive time).
        logs: ``(wall, node, line)``.
    """

    contact: list[tuple[float, float]] = field(default_factory=list)
    probes: list[tuple[float, ...]] = field(default_factory=list)
    raw_states: list[tuple[float, bytes]] = field(default_factory=list)
    logs: list[tuple[float, str, str]] = field(default_factory=list)
    diagnostics: list[tuple[float, str, int, str, dict[str, str]]] = field(default_factory=list)

    @property
    def states(self) -> list[tuple[float, float, float, float, float]]:
        """``(wall, phase_code, force_error_n, reason_code, t_s)`` of ``~/state``, decoded.

        ``t_s`` is the sample time the controller reports (NaN from releases without it).
        """
        from rclpy.serialization import deserialize_message
        from std_msgs.msg import Float64MultiArray

        out = []
        for wall, raw in list(self.raw_states):
            data = deserialize_message(raw, Float64MultiArray).data
            out.append((wall, float(data[13]), float(data[0]),
                        float(data[14]) if len(data) > 14 else 0.0,
                        float(data[16]) if len(data) > 16 else float('nan')))
        return out

    def sim_time(self, wall: float) -> float:
        """Simulation time at wall time ``wall`` (interpolated over the probes), s."""
        probes = list(self.probes)  # a snapshot: the ROS thread appends meanwhile
        if not probes:
            return float('nan')
        w = np.array([p[0] for p in probes])
        t = np.array([p[1] for p in probes])
        return float(np.interp(wall, w, t))

    def arrays(self) -> dict[str, np.ndarray]:
        """The recording as arrays sorted by time (``t``/``fz``, ``probe``, ``state``)."""
        contact = np.array(sorted(set(list(self.contact))), dtype=float).reshape(-1, 2)
        probes = np.array(list(self.probes), dtype=float).reshape(-1, 13)
        states = np.array(self.states, dtype=float).reshape(-1, 5)
        state_t = states[:, 4].copy()
        unknown = np.isnan(state_t)  # older controllers: map the receive time
        if unknown.any() and len(probes):
            state_t[unknown] = np.interp(states[unknown, 0], probes[:, 0], probes[:, 1])
        return {'t': contact[:, 0], 'fz': contact[:, 1], 'probe': probes,
                'state_t': state_t, 'state_phase': states[:, 1],
                'state_force_error': states[:, 2], 'state_reason': states[:, 3]}


_LOG_STAMP = re.compile(r'^\[\w+\] \[(\d+\.\d+)\]')


def _log_wall(line: str) -> float:
    """``time.monotonic()`` at which a node logged ``line`` (its ``[sec.nsec]`` stamp)."""
    match = _LOG_STAMP.match(line)
    now = time.monotonic()
    if match is None:
        return now
    return now - (time.time() - float(match.group(1)))


class _FaultBringUp(BringUp):
    """:class:`BringUp` with the fault bridge, per-line receive times and node restarts."""

    def __init__(self, recording: Recording, rt_priority: int = 0, **kwargs: Any) -> None:
        super().__init__(**kwargs)
        self.recording = recording
        self.rt_priority = rt_priority

    def command(self, node: str, overrides_file: Path) -> list[str]:
        argv = super().command(node, overrides_file)
        if node == 'servo_bridge':
            ros = argv.index('--ros-args')
            argv = [sys.executable, '-m', FAULT_BRIDGE_MODULE, *argv[ros:]]
        if self.rt_priority:
            argv = ['chrt', '-f', str(self.rt_priority), *argv]
        return argv

    def _forward(self, node: str, proc: subprocess.Popen[str]) -> None:
        assert proc.stdout is not None  # noqa: S101 - set by Popen(stdout=PIPE)
        for line in proc.stdout:
            line = line.rstrip('\n')
            with self._lock:
                self.lines[node].append(line)
                self.recording.logs.append((_log_wall(line), node, line))
                if self.output is not None and (self.log_filter is None
                                                or self.log_filter(node, line)):
                    print(f'[{node}] {line}', file=self.output, flush=True)

    def restart(self, node: str) -> None:
        """Start ``node`` again (after it exited) with the same command and environment."""
        assert self._tmp is not None  # noqa: S101 - only between start() and stop()
        env = dict(os.environ)
        env.update(self.extra_env)
        env['PYTHONUNBUFFERED'] = '1'
        env.setdefault('RCUTILS_COLORIZED_OUTPUT', '0')
        argv = self.command(node, Path(self._tmp.name) / f'{node}_overrides.yaml')
        proc = subprocess.Popen(argv, env=env, stdout=subprocess.PIPE,
                                stderr=subprocess.STDOUT, text=True, bufsize=1,
                                start_new_session=True)
        self.processes[node] = proc
        thread = threading.Thread(target=self._forward, args=(node, proc), daemon=True)
        thread.start()
        self._threads.append(thread)


class FaultSession:
    """Real-time bring-up + recorder + fault injector (module docstring).

    Args:
        overrides: ``{node: {parameter: value}}`` for the three nodes.
        cpu_hogs: CPU-bound processes started beside the nodes.
        rt_priority: ``SCHED_FIFO`` priority of the node processes (0: normal scheduling);
            the recorder's thread gets :data:`RECORDER_PRIORITY_BELOW` less.
        output: Where node logs are forwarded (None: kept in the recording only).
    """

    def __init__(self, overrides: Mapping[str, Mapping[str, Any]], *, cpu_hogs: int = 0,
                 rt_priority: int = 0, output: TextIO | None = None) -> None:
        self.recording = Recording()
        params = {k: dict(v) for k, v in overrides.items()}
        # The bridge waits for the observer, the controller and this recorder's probe.
        params.setdefault('servo_bridge', {}).setdefault('min_subscribers', 2)
        self.up = _FaultBringUp(self.recording, rt_priority, mode='realtime',
                                overrides=params, output=output)
        self.cpu_hogs = cpu_hogs
        # With the nodes under SCHED_FIFO, the recorder's thread runs just below them: at
        # normal priority on a loaded machine it fell seconds behind the probes.
        self.recorder_priority = max(rt_priority - RECORDER_PRIORITY_BELOW, 1) if (
            rt_priority) else 0
        self.hogs: list[subprocess.Popen[bytes]] = []
        self._ctx: Any = None
        self._node: Any = None
        self._executor: Any = None
        self._thread: threading.Thread | None = None
        self._running = False
        self._clients: dict[str, Any] = {}
        self._publishers: dict[str, Any] = {}

    # ------------------------------------------------------------------ life cycle

    def start(self, timeout_s: float = 60.0) -> None:
        """Start the hogs, the recorder and the nodes; return once probes arrive.

        Raises:
            RuntimeError: When no probe arrives within ``timeout_s`` (a node failed).
        """
        try:
            for _ in range(self.cpu_hogs):
                self.hogs.append(subprocess.Popen([sys.executable, '-S', '-c', HOG_CODE]))
            self._start_ros()
            self.up.start()
            deadline = time.monotonic() + timeout_s
            while not self.recording.probes:
                if time.monotonic() > deadline or self.up.crashed():
                    raise RuntimeError(f'fault session: expected probes from the bridge within '
                                       f'{timeout_s} s, got none (exit codes {self.up.poll()})')
                time.sleep(0.05)
        except BaseException:
            self.stop()
            raise

    def _start_ros(self) -> None:
        import rclpy
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.qos import QoSProfile, ReliabilityPolicy
        from std_msgs.msg import Float64MultiArray

        self._ctx = rclpy.Context()
        rclpy.init(context=self._ctx)
        self._node = rclpy.create_node('fault_session', context=self._ctx)
        qos = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
        self._node.create_subscription(Float64MultiArray, '/servo_bridge/probe',
                                       self._on_probe, qos)
        # Serialized (raw) messages: the callback only stores them, so recording the 1 kHz
        # state costs the machine it measures as little as possible; decoded in arrays().
        self._node.create_subscription(Float64MultiArray, f'/{CONTROLLER}/state',
                                       self._on_state, qos, raw=True)
        from diagnostic_msgs.msg import DiagnosticArray

        self._node.create_subscription(DiagnosticArray, '/diagnostics', self._on_diagnostics,
                                       QoSProfile(depth=100,
                                                  reliability=ReliabilityPolicy.RELIABLE))
        self._make_injectors()
        self._executor = SingleThreadedExecutor(context=self._ctx)
        self._executor.add_node(self._node)
        self._running = True
        self._thread = threading.Thread(target=self._spin, daemon=True)
        self._thread.start()

    def _make_injectors(self) -> None:
        """The injection publishers and service clients, made before the executor spins.

        None is destroyed while the recorder spins (destroying an entity the executor's wait
        set holds stops the spin thread: no more probes).
        """
        from std_msgs.msg import Float64, String
        from std_srvs.srv import SetBool, Trigger

        self._publishers = {
            WRENCH_TOPIC: self._node.create_publisher(Float64, WRENCH_TOPIC, 10),
            JOINT_FAULT_TOPIC: self._node.create_publisher(String, JOINT_FAULT_TOPIC, 10)}
        for srv_type, name in ((SetBool, f'/{CONTROLLER}/enable'),
                               (Trigger, f'/{CONTROLLER}/reset')):
            self._clients[name] = self._node.create_client(srv_type, name)

    def _spin(self) -> None:
        if self.recorder_priority:  # this thread only (Linux: pid 0 = the calling thread)
            os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(self.recorder_priority))
        while self._running and self._ctx.ok():
            self._executor.spin_once(timeout_sec=0.05)

    def stop(self) -> dict[str, int | None]:
        """Stop the nodes, the recorder and the hogs; return the nodes' exit codes."""
        try:
            codes = self.up.stop()
        finally:
            self._running = False
            if self._thread is not None:
                self._thread.join(2.0)
            if self._node is not None:
                self._executor.shutdown()
                self._node.destroy_node()
                self._ctx.try_shutdown()
            for hog in self.hogs:
                hog.kill()
                hog.wait()
            self.hogs = []
        return codes

    def __enter__(self) -> FaultSession:
        self.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self.stop()

    # ------------------------------------------------------------------ recording

    def _on_probe(self, msg: Any) -> None:
        data = msg.data
        self.recording.probes.append((data[1], data[0], *data[2:13]))
        pairs = data[13:]
        self.recording.contact.extend(zip(pairs[0::2], pairs[1::2]))

    def _on_diagnostics(self, msg: Any) -> None:
        wall = time.monotonic()
        for status in msg.status:
            self.recording.diagnostics.append(
                (wall, status.name, int.from_bytes(status.level, 'little')
                 if isinstance(status.level, bytes) else int(status.level), status.message,
                 {kv.key: kv.value for kv in status.values}))

    def _on_state(self, raw: bytes) -> None:
        self.recording.raw_states.append((time.monotonic(), raw))

    @property
    def sim_now(self) -> float:
        """Simulation time of the latest probe, s."""
        probes = self.recording.probes
        return float(probes[-1][1]) if probes else float('nan')

    def wait_until(self, t_sim_s: float, stall_s: float = 30.0) -> None:
        """Block until the simulation time reaches ``t_sim_s``.

        Args:
            t_sim_s: Simulation time to wait for, s.
            stall_s: Give up when no new probe arrived for this long (wall time), s.

        Raises:
            RuntimeError: When the bridge stops advancing (no probe for ``stall_s``, a
                crashed bridge or a stopped recorder).
        """
        self._wait_for(lambda: self.sim_now >= t_sim_s, f'sim time {t_sim_s} s', stall_s)

    def _wait_for(self, done: Callable[[], bool], what: str, stall_s: float) -> None:
        seen, last_new = len(self.recording.probes), time.monotonic()
        while not done():
            now = time.monotonic()
            if len(self.recording.probes) != seen:
                seen, last_new = len(self.recording.probes), now
            spinning = self._thread is not None and self._thread.is_alive()
            if (now - last_new > stall_s or not spinning
                    or self.up.poll().get('servo_bridge') is not None):
                raise RuntimeError(
                    f'fault session: expected {what}, got sim time {self.sim_now} s '
                    f'(no probe for {now - last_new:.1f} s, recorder spinning: {spinning}, '
                    f'bridge {self.up.poll()})')
            time.sleep(0.01)

    # ------------------------------------------------------------------ injection

    def inject(self, fault: Fault) -> Injection:
        """Apply ``fault`` (blocking for its duration) and return when it was applied."""
        handler = getattr(self, f'_inject_{fault.kind}', None)
        if handler is None:
            raise ValueError(f'fault kind: expected hold, restart, stall, spoof_wrench or '
                             f'joint_state, got {fault.kind!r}')
        start = handler(fault)
        return Injection(fault, start, time.monotonic())

    def _inject_hold(self, fault: Fault) -> float:
        from std_srvs.srv import SetBool

        self._client(SetBool, f'/{CONTROLLER}/enable')  # discovered before the clock starts
        start = time.monotonic()
        self.call_enable(False)
        time.sleep(fault.duration_s)
        self.call_enable(True)
        return start

    def _inject_restart(self, fault: Fault) -> float:
        start = time.monotonic()
        proc = self.up.processes[fault.target]
        proc.send_signal(signal.SIGKILL)
        proc.wait(10.0)
        n_lines = len(self.up.lines[fault.target])
        self.up.restart(fault.target)
        # Up again once its nodes are built and spinning (the line run_nodes logs then), not
        # at its first line: model loading under load would count as recovery time.
        deadline = time.monotonic() + 60.0
        while (not any(FROZEN_LOG in line for line in self.up.lines[fault.target][n_lines:])
               and time.monotonic() < deadline):
            time.sleep(0.01)
        return start

    def _inject_stall(self, fault: Fault) -> float:
        start = time.monotonic()
        proc = self.up.processes[fault.target]
        proc.send_signal(signal.SIGSTOP)
        time.sleep(fault.duration_s)
        proc.send_signal(signal.SIGCONT)
        return start

    def _inject_spoof_wrench(self, fault: Fault) -> float:
        from std_msgs.msg import Float64
        from std_srvs.srv import Trigger

        self._client(Trigger, f'/{CONTROLLER}/reset')
        start = self._publish_once(WRENCH_TOPIC, Float64(data=float(fault.value)))
        time.sleep(fault.duration_s)
        self.call_reset()
        return start

    def _publish_once(self, topic: str, msg: Any) -> float:
        """Publish ``msg`` once a subscriber is matched; return the wall time it went out."""
        pub = self._publishers[topic]
        deadline = time.monotonic() + 5.0
        while pub.get_subscription_count() < 1 and time.monotonic() < deadline:
            time.sleep(0.01)
        start = time.monotonic()
        pub.publish(msg)
        return start

    def _inject_joint_state(self, fault: Fault) -> float:
        from std_msgs.msg import String

        return self._publish_once(JOINT_FAULT_TOPIC, String(data=fault.arg))

    def _client(self, srv_type: Any, name: str, timeout_s: float = 10.0) -> Any:
        client = self._clients.get(name)
        if client is None:
            client = self._node.create_client(srv_type, name)
            self._clients[name] = client
        if not client.wait_for_service(timeout_sec=timeout_s):
            raise RuntimeError(f'fault session: expected the service {name}, got none')
        return client

    def _call(self, srv_type: Any, name: str, request: Any, timeout_s: float = 5.0) -> Any:
        future = self._client(srv_type, name).call_async(request)
        deadline = time.monotonic() + timeout_s
        while not future.done():
            if time.monotonic() > deadline:
                raise RuntimeError(f'fault session: expected a response of {name} within '
                                   f'{timeout_s} s, got none')
            time.sleep(0.002)
        return future.result()

    def call_enable(self, enabled: bool) -> Any:
        """Call ``/hsmic_controller/enable`` and return the response."""
        from std_srvs.srv import SetBool

        return self._call(SetBool, f'/{CONTROLLER}/enable', SetBool.Request(data=enabled))

    def call_reset(self) -> Any:
        """Call ``/hsmic_controller/reset`` and return the response."""
        from std_srvs.srv import Trigger

        return self._call(Trigger, f'/{CONTROLLER}/reset', Trigger.Request())

    def finish(self, injection: Injection, stall_s: float = 30.0) -> Injection:
        """Fill the simulation times of ``injection`` once the probes cover its end.

        The recorder may receive the probes late (it runs beside the nodes, at normal
        priority): the wall-to-simulation time mapping is read only once a probe published
        after ``wall_end`` has arrived (otherwise it would clamp to the last probe received).

        Raises:
            RuntimeError: When no such probe arrives (see :meth:`wait_until`).
        """
        self._wait_for(lambda: self._latest_probe_wall() >= injection.wall_end,
                       f'a probe published after wall time {injection.wall_end:.3f}', stall_s)
        injection.sim_start = self.recording.sim_time(injection.wall_start)
        injection.sim_end = self.recording.sim_time(injection.wall_end)
        return injection

    def _latest_probe_wall(self) -> float:
        probes = self.recording.probes
        return float(probes[-1][0]) if probes else -math.inf
