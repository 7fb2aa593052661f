"""``dobhsmic run``: start ``servo_bridge``, ``disturbance_observer`` and ``hsmic_controller``.

Each node runs as its own process, started like ``ros2 run dobhsmic <exe>`` would
(``$AMENT_PREFIX_PATH/lib/dobhsmic/<exe>``, else ``<exe>`` on ``PATH``, else
``python -m <module>``) with ``--ros-args --params-file config/<node>.yaml`` plus a generated
overrides file for ``-p``/scenario/mode settings. Their output is forwarded line by line with
a ``[node]`` prefix. Ctrl-C (or SIGTERM) stops all of them: SIGINT first, then SIGTERM and
SIGKILL after a grace period. A node that dies is reported by name with its exit code or
signal, the others are stopped, and the exit code is 1.

The node processes go with ``dobhsmic run`` however it ends: each is started with
``PR_SET_PDEATHSIG`` (SIGTERM when ``dobhsmic run`` dies, even by SIGKILL) and with SIGINT and
SIGTERM blocked until its stop handlers are installed (:mod:`dobhsmic.stop`: a signal during
its start-up is handled, not lost and not a traceback). The death signal follows the thread
that started the process: call :meth:`BringUp.start` from a thread that outlives the run.

Clock: the bridge stamps sim time and publishes ``/clock``; the controller runs on it
(``use_sim_time``: its input-age checks compare stamps with the node clock). The bridge (the
clock source) and the observer (it never reads a clock) keep system time: a ``/clock``
subscription in each would add two deliveries and two callbacks to every 1 ms cycle, one of
them on the critical path (the observer handles ``/clock`` before the joint state). Their
outputs do not depend on it; ``overrides`` can still set ``use_sim_time`` per node.

Composed (``composed`` / ``--composed``): the three nodes in one ``dobhsmic_container``
process on one executor (:mod:`dobhsmic.nodes.container`), each with its parameter files,
overrides and remaps (``-r NODE:FROM:=TO``); its log lines are attributed to the node that
logged them (``lines``, the ``[node]`` prefix). ``returncodes`` and :meth:`BringUp.poll` are
per process: the node names when separate, :data:`COMPOSED` when composed.

CPU affinity (``cpus`` / ``--cpus``): the lockstep ring is a serial chain (bridge -> observer
-> controller -> bridge), so confining the three processes to one core costs no parallelism;
on a shared machine it keeps the Python interpreters' caches warm and their wake-ups cheap
(see ``benchmarks/ros_loop.py``). Default: no pinning.

Managed nodes (``managed`` / ``--managed``): the observer and the controller start as
lifecycle nodes (:mod:`dobhsmic.nodes.lifecycle`) and a thread of this process configures
both, then activates the observer and the controller
(:func:`dobhsmic.tools.lifecycle_manager.bring_up`); a refused transition is reported and
ends the run like a dead node. Without it (the default) they run unmanaged.

``ROS_AUTOMATIC_DISCOVERY_RANGE`` defaults to ``LOCALHOST`` and ``ROS_DOMAIN_ID`` to a random
domain in 1..101 when the user has not set them (printed, so another shell can join).

Library use (tests, ``dobhsmic experiment --ros``)::

    with BringUp(mode='lockstep', overrides={'servo_bridge': {'duration_s': 2.0}}) as up:
        up.wait(timeout_s=60)        # the bridge exits at duration_s
    up.returncodes                   # {'servo_bridge': 0, ...}
"""

from __future__ import annotations

import argparse
from collections.abc import Callable, Mapping, Sequence
import os
from pathlib import Path
import random
import re
import shutil
import signal
import subprocess
import sys
import tempfile
import threading
import time
from typing import Any, TextIO

import yaml

from dobhsmic import stop
from dobhsmic.core.errors import ConfigError
from dobhsmic.core.paths import share_dir
from dobhsmic.nodes.realtime import parse_cpus
from dobhsmic.tools import SignalStop

PACKAGE = 'dobhsmic'
NODES: dict[str, tuple[str, str, str]] = {
    # node name: (executable, its entry point as in setup.py, parameter file under config/)
    'servo_bridge': ('servo_bridge', 'sim_bridge.entry:servo_bridge', 'servo_bridge.yaml'),
    'disturbance_observer': ('disturbance_observer',
                             'dobhsmic.nodes.entry:disturbance_observer', 'observer.yaml'),
    'hsmic_controller': ('hsmic_controller', 'dobhsmic.nodes.entry:hsmic_controller',
                         'controller.yaml'),
}
COMPONENTS: dict[str, str] = {
    # node name: its class for the composed process (dobhsmic.nodes.container)
    'servo_bridge': 'sim_bridge.component:ServoBridgeNode',
    'disturbance_observer': 'dobhsmic.nodes.disturbance_observer_node:DisturbanceObserverNode',
    'hsmic_controller': 'dobhsmic.nodes.hsmic_controller_node:HsmicControllerNode',
}
CONTAINER = ('dobhsmic_container', 'dobhsmic.nodes.entry:container')
"""Executable and entry point of the composed process."""
COMPOSED = 'composed'
"""The composed process's name (in ``processes`` and ``returncodes``)."""
FINISHING_NODE = 'servo_bridge'
"""The node whose clean exit ends a run (the bridge at ``duration_s``)."""
_LOG_NAME = re.compile(r'^\[[A-Z]+\] \[[0-9.]+\] \[([^\].]+)[^\]]*\]')
MODES = ('lockstep', 'realtime')
MANAGED_NODES = ('disturbance_observer', 'hsmic_controller')
"""Nodes that run as lifecycle nodes with ``managed`` (in activation order)."""
REALTIME_NODES = ('servo_bridge', 'hsmic_controller')
"""Nodes that ``--rt-priority``/``--rt-cpus``/``--rt-lock-memory`` place (``realtime.*``)."""
SIM_TIME_NODES = ('hsmic_controller',)
"""Nodes started with ``use_sim_time: true`` (see the module docstring)."""
_AFFINITY_TRAMPOLINE = ('import os, sys; os.sched_setaffinity(0, {cpus}); '
                        'os.execv(sys.argv[1], sys.argv[1:])')


def ensure_ros_environment(env: dict[str, str] | None = None, *,
                           announce: TextIO | None = None) -> dict[str, str]:
    """Set ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`` and a ``ROS_DOMAIN_ID`` unless set.

    Args:
        env: The environment to update (``os.environ`` when None).
        announce: Where to print the chosen domain, or None.

    Returns:
        The updated environment.
    """
    target: Any = os.environ if env is None else env
    target.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    if not target.get('ROS_DOMAIN_ID'):
        target['ROS_DOMAIN_ID'] = str(random.randint(1, 101))
        if announce is not None:
            print(f'ROS_DOMAIN_ID={target["ROS_DOMAIN_ID"]} (export it to reach these nodes '
                  'from another shell)', file=announce)
    return dict(target)


def resolve_command(executable: str, module: str) -> list[str]:
    """Return the command that starts a node like ``ros2 run dobhsmic <executable>``.

    Args:
        executable: Console-script name.
        module: Its entry point ``module:function`` (fallback: the interpreter calls it), or
            a module with a ``__main__`` block (fallback ``python -m module``).

    Returns:
        The argv prefix (before ``--ros-args``).
    """
    for prefix in os.environ.get('AMENT_PREFIX_PATH', '').split(os.pathsep):
        if prefix:
            cand = Path(prefix) / 'lib' / PACKAGE / executable
            if cand.is_file() and os.access(cand, os.X_OK):
                return [str(cand)]
    found = shutil.which(executable)
    if found:
        return [found]
    if ':' in module:
        mod, func = module.split(':', 1)
        return [sys.executable, '-c', f'import sys; from {mod} import {func}; sys.exit({func}())']
    return [sys.executable, '-m', module]


def node_targeted(node: str, ros_args: Sequence[str]) -> list[str]:
    """A node's own ROS arguments as process-wide ones that target only it.

    ``-r FROM:=TO`` becomes ``-r NODE:FROM:=TO`` (rcl's node-name prefix), as do
    ``-p NAME:=VALUE`` and ``--log-level LEVEL`` (``NODE:=LEVEL``); ``--params-file`` files
    apply by their node sections. A node of a composed process keeps its component name
    (no ``__node``/``__ns`` remap).

    Raises:
        ConfigError: For an argument without a per-node form.
    """
    out: list[str] = []
    items = list(ros_args)
    i = 0
    while i < len(items):
        flag = items[i]
        value = items[i + 1] if i + 1 < len(items) else ''
        if flag in ('-r', '--remap', '-p', '--param') and ':=' in value:
            if value.startswith(('__node:=', '__name:=', '__ns:=')):
                raise ConfigError(f'{node}: expected no node rename in a composed process, '
                                  f'got {flag} {value}')
            out += [flag, f'{node}:{value}']
        elif flag == '--log-level' and value:
            out += [flag, value if ':=' in value else f'{node}:={value}']
        elif flag == '--params-file' and value:
            out += [flag, value]
        else:
            raise ConfigError(f'{node}: expected -r/-p/--log-level/--params-file ROS arguments '
                              f'in a composed process, got {items[i:i + 2]}')
        i += 2
    return out


def _yaml_value(value: Any) -> Any:
    if isinstance(value, tuple):
        return [_yaml_value(v) for v in value]
    if isinstance(value, list):
        return [_yaml_value(v) for v in value]
    if hasattr(value, 'tolist'):
        return value.tolist()
    return value


class BringUp:
    """Starts the three node processes and stops them cleanly.

    Args:
        mode: ``lockstep`` or ``realtime`` (sets the bridge's ``mode`` and the controller's
            ``input_sync``; every node gets ``use_sim_time`` since the bridge stamps sim time).
        overrides: ``{node: {parameter: value}}`` applied after the parameter files.
        config_dir: Directory holding ``servo_bridge.yaml``, ``observer.yaml`` and
            ``controller.yaml`` (default: the package's ``config/``).
        params_files: ``{node: path}`` replacing a node's parameter file.
        nodes: Node names to start (default all three).
        output: Where forwarded logs go (None: discarded).
        log_filter: Optional predicate on ``(node, line)``; lines it rejects are not printed.
        env: Extra environment variables for the children.
        ros_args: ``{node: [extra --ros-args items]}`` (e.g. remaps ``-r a:=b``).
        cpus: CPU numbers every node process is confined to (None: no pinning).
        managed: Start the observer and the controller as lifecycle nodes and drive them
            to active (see the module docstring).
        composed: Run the nodes in one process on one executor (module docstring).
        executor: The composed process's executor, ``events`` or ``single``.
    """

    def __init__(self, *, mode: str = 'lockstep',
                 overrides: Mapping[str, Mapping[str, Any]] | None = None,
                 config_dir: str | Path | None = None,
                 params_files: Mapping[str, str | Path] | None = None,
                 nodes: Sequence[str] = tuple(NODES),
                 output: TextIO | None = sys.stdout,
                 log_filter: Callable[[str, str], bool] | None = None,
                 env: Mapping[str, str] | None = None,
                 ros_args: Mapping[str, Sequence[str]] | None = None,
                 cpus: Sequence[int] | str | None = None, managed: bool = False,
                 composed: bool = False, executor: str = 'events') -> None:
        if mode not in MODES:
            raise ConfigError(f'mode: expected one of {list(MODES)}, got {mode!r}')
        unknown = sorted(set(nodes) - set(NODES))
        if unknown:
            raise ConfigError(f'nodes: expected names among {list(NODES)}, got {unknown}')
        self.mode = mode
        self.nodes = list(nodes)
        self.config_dir = Path(config_dir) if config_dir else share_dir() / 'config'
        self.params_files = {k: Path(v) for k, v in (params_files or {}).items()}
        self.overrides = {k: dict(v) for k, v in (overrides or {}).items()}
        self.output = output
        self.log_filter = log_filter
        self.extra_env = dict(env or {})
        self.ros_args = {k: list(v) for k, v in (ros_args or {}).items()}
        self.cpus = parse_cpus(cpus)
        self.managed = managed
        self.lifecycle_error: str | None = None
        self._lifecycle_stop = threading.Event()
        self._lifecycle_thread: threading.Thread | None = None
        if managed and composed:
            raise ConfigError('managed: expected separate processes, got composed=True (a '
                              'composed process runs its nodes unmanaged)')
        self.composed = bool(composed)
        self.executor = executor
        self.processes: dict[str, subprocess.Popen[str]] = {}
        self.returncodes: dict[str, int | None] = {}
        self.lines: dict[str, list[str]] = {n: [] for n in self.nodes}
        if self.composed:
            self.lines[COMPOSED] = []  # lines of the container no node logged
        self._threads: list[threading.Thread] = []
        self._tmp: tempfile.TemporaryDirectory[str] | None = None
        self._stopping = False
        self._lock = threading.Lock()

    # ------------------------------------------------------------------ parameters

    def node_parameters(self, node: str) -> dict[str, Any]:
        """Return the override parameters given to ``node`` (mode settings included)."""
        # The bridge's stamps and /clock are sim time in both modes (real time: sim time
        # tracks the wall clock); the controller compares them with its clock, so it runs
        # on /clock. The bridge and the observer never read a clock (module docstring).
        params: dict[str, Any] = {'use_sim_time': node in SIM_TIME_NODES}
        if node == 'servo_bridge':
            params['mode'] = self.mode
        if node in ('hsmic_controller', 'disturbance_observer'):
            params['input_sync'] = 'exact' if self.mode == 'lockstep' else 'latest'
        params.update(self.overrides.get(node, {}))
        return {k: _yaml_value(v) for k, v in params.items()}

    def command(self, node: str, overrides_file: Path) -> list[str]:
        """Return the full argv that starts ``node``."""
        exe, module, default_file = NODES[node]
        params_file = self.params_files.get(node, self.config_dir / default_file)
        if not params_file.is_file():
            raise ConfigError(f'{node}: expected a parameter file, got missing {params_file}')
        flag = ['--managed'] if self.managed and node in MANAGED_NODES else []
        argv = (resolve_command(exe, module) + flag
                + ['--ros-args', '-r', f'__node:={node}', '--params-file', str(params_file),
                   '--params-file', str(overrides_file)] + self.ros_args.get(node, []))
        return self._with_affinity(argv)

    def composed_command(self, overrides_file: Path) -> list[str]:
        """Return the argv of the composed process (every node, ``overrides_file`` shared)."""
        argv = (resolve_command(*CONTAINER) + [f'--executor={self.executor}']
                + [f'{n}={COMPONENTS[n]}' for n in self.nodes])
        argv.append('--ros-args')
        for node in self.nodes:
            params_file = self.params_files.get(node, self.config_dir / NODES[node][2])
            if not params_file.is_file():
                raise ConfigError(f'{node}: expected a parameter file, got missing '
                                  f'{params_file}')
            argv += ['--params-file', str(params_file)]
        argv += ['--params-file', str(overrides_file)]
        for node in self.nodes:
            argv += node_targeted(node, self.ros_args.get(node, []))
        return self._with_affinity(argv)

    def _with_affinity(self, argv: list[str]) -> list[str]:
        if self.cpus is None:
            return argv
        # set the affinity, then exec the node (threads inherit it)
        return [sys.executable, '-S', '-c', _AFFINITY_TRAMPOLINE.format(cpus=set(self.cpus)),
                *argv]

    def process_of(self, node: str) -> str:
        """The name of the process that runs ``node``."""
        return COMPOSED if self.composed else node

    # ------------------------------------------------------------------ processes

    def start(self) -> None:
        """Start every node process (returns immediately)."""
        env = dict(os.environ)
        ensure_ros_environment(env, announce=self.output)
        os.environ.setdefault('ROS_DOMAIN_ID', env['ROS_DOMAIN_ID'])
        os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE',
                              env['ROS_AUTOMATIC_DISCOVERY_RANGE'])
        env.update(self.extra_env)
        env['PYTHONUNBUFFERED'] = '1'
        env.setdefault('RCUTILS_COLORIZED_OUTPUT', '0')
        env[stop.PARENT_PID_ENV] = str(os.getpid())
        stop.prepare_children()
        self._tmp = tempfile.TemporaryDirectory(prefix='dobhsmic_run_')
        tmp = Path(self._tmp.name)
        if self.composed:
            overrides_file = tmp / f'{COMPOSED}_overrides.yaml'
            overrides_file.write_text(yaml.safe_dump(
                {n: {'ros__parameters': self.node_parameters(n)} for n in self.nodes},
                sort_keys=True))
            self._spawn(COMPOSED, self.composed_command(overrides_file), env)
            return
        for node in self.nodes:
            overrides_file = tmp / f'{node}_overrides.yaml'
            overrides_file.write_text(yaml.safe_dump(
                {node: {'ros__parameters': self.node_parameters(node)}}, sort_keys=True))
            self._spawn(node, self.command(node, overrides_file), env)
        if self.managed:
            self._lifecycle_thread = threading.Thread(target=self._drive_lifecycle, daemon=True)
            self._lifecycle_thread.start()

    def _drive_lifecycle(self) -> None:
        from dobhsmic.tools.lifecycle_manager import LifecycleError, bring_up

        def log(line: str) -> None:
            if self.output is not None:
                print(f'[lifecycle] {line}', file=self.output, flush=True)

        try:
            bring_up([n for n in MANAGED_NODES if n in self.nodes],
                     stop=self._lifecycle_stop, log=log)
        except LifecycleError as exc:
            self.lifecycle_error = str(exc)
            log(f'error: {exc}')
        except Exception as exc:  # noqa: BLE001 - reported as a failed bring-up, or moot
            if not self._lifecycle_stop.is_set():  # (while stopping: the nodes are going)
                self.lifecycle_error = f'the transitions failed: {exc!r}'
                log(f'error: {self.lifecycle_error}')

    def _spawn(self, name: str, argv: list[str], env: dict[str, str]) -> None:
        proc = subprocess.Popen(argv, env=env, stdout=subprocess.PIPE,
                                stderr=subprocess.STDOUT, text=True, bufsize=1,
                                start_new_session=True, preexec_fn=stop.child_preexec)
        self.processes[name] = proc
        thread = threading.Thread(target=self._forward, args=(name, proc), daemon=True)
        thread.start()
        self._threads.append(thread)

    def _forward(self, node: str, proc: subprocess.Popen[str]) -> None:
        assert proc.stdout is not None  # noqa: S101 - set by Popen(stdout=PIPE)
        for line in proc.stdout:
            line = line.rstrip('\n')
            who = self.line_node(node, line)
            with self._lock:
                self.lines[who].append(line)
                if self.output is not None and (self.log_filter is None
                                                or self.log_filter(who, line)):
                    print(f'[{who}] {line}', file=self.output, flush=True)

    def line_node(self, process: str, line: str) -> str:
        """The node a line of ``process`` belongs to (composed: the logger's node)."""
        if process != COMPOSED:
            return process
        match = _LOG_NAME.match(line)
        if match is not None and match.group(1) in self.nodes:
            return match.group(1)
        return COMPOSED

    def poll(self) -> dict[str, int | None]:
        """Return each process's exit code (None while it runs)."""
        for node, proc in self.processes.items():
            self.returncodes[node] = proc.poll()
        return dict(self.returncodes)

    def crashed(self) -> list[str]:
        """Processes that exited with a non-zero code before :meth:`stop` was called."""
        return [n for n, rc in self.poll().items() if rc not in (None, 0) and not self._stopping]

    def wait(self, timeout_s: float | None = None, *, node: str | None = 'servo_bridge',
             stop_on_crash: bool = True) -> bool:
        """Wait until ``node``'s process exits (all when None), one crashes, or the timeout.

        Returns:
            True when the awaited node(s) exited, False on a timeout or a crash.
        """
        deadline = None if timeout_s is None else time.monotonic() + timeout_s
        while True:
            codes = self.poll()
            if stop_on_crash and any(rc not in (None, 0) for rc in codes.values()):
                return False
            if node is not None and codes.get(self.process_of(node)) is not None:
                return True
            if node is None and all(rc is not None for rc in codes.values()):
                return True
            if deadline is not None and time.monotonic() > deadline:
                return False
            time.sleep(0.05)

    def stop(self, grace_s: float = 5.0) -> dict[str, int | None]:
        """Stop every node: SIGINT, then SIGTERM and SIGKILL after ``grace_s`` each.

        Returns:
            The exit codes.
        """
        crashed_before = {n: rc for n, rc in self.poll().items() if rc not in (None, 0)}
        self._stopping = True
        self._lifecycle_stop.set()
        if self._lifecycle_thread is not None:
            self._lifecycle_thread.join(5.0)
        for sig in (signal.SIGINT, signal.SIGTERM, signal.SIGKILL):
            alive = [p for p in self.processes.values() if p.poll() is None]
            if not alive:
                break
            for proc in alive:
                try:
                    proc.send_signal(sig)
                except ProcessLookupError:
                    pass
            deadline = time.monotonic() + grace_s
            for proc in alive:
                try:
                    proc.wait(max(0.0, deadline - time.monotonic()))
                except subprocess.TimeoutExpired:
                    pass
        for thread in self._threads:
            thread.join(2.0)
        self.poll()
        self.returncodes.update(crashed_before)
        if self._tmp is not None:
            self._tmp.cleanup()
            self._tmp = None
        return dict(self.returncodes)

    @property
    def ok(self) -> bool:
        """True when no node exited with a non-zero code (SIGINT exits count as clean)."""
        return all(rc in (None, 0, -signal.SIGINT, 130) for rc in self.returncodes.values())

    def __enter__(self) -> BringUp:
        self.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self.stop()


def _parse_set(items: Sequence[str]) -> dict[str, dict[str, Any]]:
    out: dict[str, dict[str, Any]] = {}
    for item in items:
        key, sep, text = item.partition(':=')
        node, dot, name = key.partition('.')
        if not sep or not dot or node not in NODES or not name:
            raise ConfigError(f'-p: expected NODE.PARAM:=VALUE with NODE in {list(NODES)}, '
                              f'got {item!r}')
        out.setdefault(node, {})[name] = yaml.safe_load(text)
    return out


def main(argv: list[str] | None = None) -> int:
    """Entry point of ``dobhsmic run``."""
    parser = argparse.ArgumentParser(
        prog='dobhsmic run', description='Start servo_bridge, disturbance_observer and '
        'hsmic_controller as separate processes, or composed in one (Ctrl-C stops all).')
    parser.add_argument('--config', help='directory with servo_bridge.yaml, observer.yaml and '
                        'controller.yaml (default: the package config/)')
    parser.add_argument('--scenario', help='scenario name or file for the servo bridge')
    parser.add_argument('--mode', choices=MODES, default='lockstep')
    parser.add_argument('--duration', type=float, default=None,
                        help='servo bridge duration_s (0: run until Ctrl-C)')
    parser.add_argument('-p', dest='params', action='append', default=[],
                        metavar='NODE.PARAM:=VALUE', help='parameter override (repeatable)')
    parser.add_argument('--cpus', default=None, metavar='LIST',
                        help='confine the node processes to these CPUs, e.g. 1 or 0,1')
    parser.add_argument('--managed', action='store_true',
                        help='observer and controller as lifecycle nodes, configured and '
                        'activated by this command')
    parser.add_argument('--composed', action='store_true',
                        help='run the three nodes in one process on one executor')
    parser.add_argument('--rt-priority', type=int, default=None, metavar='N',
                        help='SCHED_FIFO priority 1-99 of the bridge and the controller '
                        '(where not permitted: a warning, normal scheduling)')
    parser.add_argument('--rt-cpus', default=None, metavar='LIST',
                        help='CPU affinity of the bridge and the controller, e.g. 1')
    parser.add_argument('--rt-lock-memory', action='store_true',
                        help='mlockall in the bridge and the controller')
    args = parser.parse_args(sys.argv[1:] if argv is None else argv)
    try:
        overrides = _parse_set(args.params)
        if args.scenario:
            overrides.setdefault('servo_bridge', {})['scenario'] = args.scenario
        if args.duration is not None:
            overrides.setdefault('servo_bridge', {})['duration_s'] = args.duration
        for node in REALTIME_NODES:
            overrides.setdefault(node, {}).update(realtime_overrides(args))
        up = BringUp(mode=args.mode, overrides=overrides, config_dir=args.config,
                     cpus=args.cpus, managed=args.managed, composed=args.composed)
    except ConfigError as exc:
        print(f'dobhsmic run: error: {exc}', file=sys.stderr)
        return 2
    with SignalStop() as stop_event:
        try:
            up.start()
            while not stop_event.is_set():
                if any(rc is not None for rc in up.poll().values()) or up.lifecycle_error:
                    break  # the bridge finished its duration, a node died or refused
                stop_event.wait(0.1)
        finally:
            ended = {n: rc for n, rc in up.poll().items() if rc is not None}
            codes = up.stop()
    failed = run_failures(ended, codes)
    if up.lifecycle_error:
        failed.append(f'lifecycle: {up.lifecycle_error}')
    for line in failed:
        print(f'dobhsmic run: {line}', file=sys.stderr, flush=True)
    return 1 if failed else 0


def realtime_overrides(args: argparse.Namespace) -> dict[str, Any]:
    """The ``realtime.*`` parameters the ``--rt-*`` options ask for (none when not given)."""
    out: dict[str, Any] = {}
    if args.rt_priority is not None:
        out['realtime.priority'] = int(args.rt_priority)
    if args.rt_cpus is not None:
        out['realtime.cpus'] = str(args.rt_cpus)
    if args.rt_lock_memory:
        out['realtime.lock_memory'] = True
    return out


def describe_exit(code: int | None) -> str:
    """``exited with code 1`` / ``was killed by SIGKILL`` / ``is still running``."""
    if code is None:
        return 'is still running'
    if code < 0:
        try:
            return f'was killed by {signal.Signals(-code).name}'
        except ValueError:
            return f'was killed by signal {-code}'
    return f'exited with code {code}'


def run_failures(ended: Mapping[str, int | None],
                 codes: Mapping[str, int | None]) -> list[str]:
    """What went wrong in a run, one line per node, named (empty: a clean run).

    Args:
        ended: Exit codes of the nodes that had ended before the stop (the cause).
        codes: Exit codes after :meth:`BringUp.stop`.

    Returns:
        ``node 'X' died: ...`` for a node (or the composed process) that ended on its own
        other than the bridge finishing cleanly, ``node 'X' ... while stopping`` for one that
        did not stop with 0.
    """
    lines = []
    for node, rc in ended.items():
        if not (node in (FINISHING_NODE, COMPOSED) and rc == 0):
            lines.append(f'node {node!r} died: it {describe_exit(rc)}')
    for node, rc in codes.items():
        if node not in ended and rc != 0:
            lines.append(f'node {node!r} {describe_exit(rc)} while stopping')
    return lines


if __name__ == '__main__':
    sys.exit(main())
