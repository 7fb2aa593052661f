"""What ``launch/sim.launch.py`` starts, without ``ros2 launch`` (``launch`` is not on PyPI).

The launch file starts every process through :func:`dobhsmic.stop.exec_prefix` and, with
``managed:=true``, drives the lifecycle nodes with ``python -m
dobhsmic.tools.lifecycle_manager``. The same code paths here: the prefix keeps SIGINT/SIGTERM
blocked across the exec until the entry point's handlers are installed (a signal sent during
the interpreter's start-up is then handled: exit 0, no traceback; without the prefix it
kills the process), and the lifecycle manager process drives real lifecycle nodes (rclpy
``LifecycleNode``, through lifecycle_msgs services) to active, stops cleanly on Ctrl-C while
a transition is pending, and reports a refusal. ``scripts/launch_trials.py`` runs the same
under the real ``ros2 launch``.
"""

from __future__ import annotations

from collections.abc import Iterator
import os
from pathlib import Path
import signal
import subprocess
import sys
import threading
import time
from typing import Any
import uuid

import pytest

from dobhsmic import stop

pytestmark = pytest.mark.ros
STOP_BITS = (1 << (signal.SIGINT - 1)) | (1 << (signal.SIGTERM - 1))
BIN = Path(sys.executable).parent
EXIT_TIMEOUT_S = 30.0
PREFIXES = {'env': True, 'python': False}


def _prefix(kind: str) -> list[str]:
    prefix = stop.exec_prefix(use_env=PREFIXES[kind])
    if kind == 'env' and Path(prefix[0]).name != 'env':
        pytest.skip('env here cannot block signals (coreutils < 8.31)')
    return prefix


def _mask(text: str, field: str) -> int:
    line = next(ln for ln in text.splitlines() if ln.startswith(f'{field}:'))
    return int(line.split()[1], 16) & STOP_BITS


SHOW_MASK = ("import sys; sys.path.insert(0, {root!r}); {before}"
             "print(open('/proc/self/status').read(), flush=True)")


@pytest.mark.parametrize('kind', sorted(PREFIXES))
def test_the_prefix_blocks_stop_signals_until_the_handlers_are_installed(kind: str) -> None:
    root = str(Path(__file__).resolve().parents[1])
    for before, blocked in (('', STOP_BITS),
                            ('from dobhsmic import stop; stop.install(); ', 0)):
        code = SHOW_MASK.format(root=root, before=before)
        done = subprocess.run([*_prefix(kind), sys.executable, '-c', code],
                              capture_output=True, text=True, timeout=EXIT_TIMEOUT_S)
        assert done.returncode == 0, done.stderr
        assert _mask(done.stdout, 'SigBlk') == blocked, (kind, before, done.stdout)
        if before:
            assert _mask(done.stdout, 'SigCgt') == STOP_BITS


def _blocked(pid: int) -> bool:
    try:
        return _mask(Path(f'/proc/{pid}/status').read_text(), 'SigBlk') == STOP_BITS
    except OSError:
        return False


def _signalled_at_start(argv: list[str], sig: signal.Signals, *,
                        once_blocked: bool) -> subprocess.CompletedProcess[str]:
    """Start ``argv`` and send ``sig`` to its group (as a Ctrl-C) while it starts.

    ``once_blocked``: as soon as the prefix has blocked the signals (the interpreter is
    starting; the prefix's own first millisecond is the residual window launch_trials
    measures), else at once.
    """
    proc = subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                            start_new_session=True)
    deadline = time.monotonic() + EXIT_TIMEOUT_S
    while once_blocked and not _blocked(proc.pid) and time.monotonic() < deadline:
        time.sleep(0.0005)
    os.killpg(proc.pid, sig)
    return _finish(proc, argv)


def _finish(proc: subprocess.Popen[str], argv: list[str]) -> subprocess.CompletedProcess[str]:
    """Wait for ``proc``'s exit; on a timeout kill its group (None: it did not exit)."""
    try:
        out, _ = proc.communicate(timeout=EXIT_TIMEOUT_S)
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)
        out, _ = proc.communicate()
        return subprocess.CompletedProcess(argv, None, out, '')  # type: ignore[arg-type]
    return subprocess.CompletedProcess(argv, proc.returncode, out, '')


ENTRY_POINTS = {'observer': [str(BIN / 'disturbance_observer')],
                'lifecycle_manager': [sys.executable, '-m', 'dobhsmic.tools.lifecycle_manager',
                                      'no_such_node']}


@pytest.mark.parametrize('kind', sorted(PREFIXES))
@pytest.mark.parametrize('entry', sorted(ENTRY_POINTS))
@pytest.mark.parametrize('sig', [signal.SIGINT, signal.SIGTERM], ids=['SIGINT', 'SIGTERM'])
def test_a_signal_during_the_start_up_is_handled_through_the_prefix(
        kind: str, entry: str, sig: signal.Signals) -> None:
    argv = ENTRY_POINTS[entry]
    if not Path(argv[0]).exists():
        pytest.skip(f'{argv[0]} is not installed (make setup)')
    done = _signalled_at_start([*_prefix(kind), *argv], sig, once_blocked=True)
    assert done.returncode == 0, done.stdout
    assert 'Traceback' not in done.stdout and 'FATAL' not in done.stdout, done.stdout


def test_without_the_prefix_the_same_signal_kills_the_starting_process() -> None:
    """The window the prefix closes: the interpreter starts before any handler of ours.

    SIGTERM: its default action is the same in every shell (a background job inherits
    SIGINT ignored, which would hide the window).
    """
    done = _signalled_at_start(ENTRY_POINTS['observer'], signal.SIGTERM, once_blocked=False)
    assert done.returncode == -signal.SIGTERM, done.stdout


class GateNode:
    """A real rclpy lifecycle node whose configure waits for :attr:`release` (or refuses)."""

    def __init__(self, context: Any, name: str, *, refuse: bool = False) -> None:
        from rclpy.lifecycle import LifecycleNode, TransitionCallbackReturn

        self.release = threading.Event()
        self.entered = threading.Event()
        self.calls: list[str] = []
        gate = self

        class Node(LifecycleNode):
            def on_configure(self, state: Any) -> Any:
                gate.calls.append('configure')
                gate.entered.set()
                gate.release.wait(20.0)
                return (TransitionCallbackReturn.FAILURE if refuse
                        else TransitionCallbackReturn.SUCCESS)

            def on_activate(self, state: Any) -> Any:
                gate.calls.append('activate')
                return TransitionCallbackReturn.SUCCESS

        self.node = Node(name, context=context)

    def state(self) -> str:
        """The node's current lifecycle state label."""
        return str(self.node._state_machine.current_state[1])


@pytest.fixture
def gates(context: Any) -> Iterator[list[GateNode]]:
    """Two lifecycle nodes (unique names) spun in a thread of this process."""
    from rclpy.executors import MultiThreadedExecutor

    suffix = uuid.uuid4().hex[:8]
    nodes = [GateNode(context, f'gate_a_{suffix}'), GateNode(context, f'gate_b_{suffix}')]
    ex = MultiThreadedExecutor(num_threads=4, context=context)
    for g in nodes:
        ex.add_node(g.node)
    thread = threading.Thread(target=ex.spin, daemon=True)
    thread.start()
    yield nodes
    for g in nodes:
        g.release.set()
    ex.shutdown()
    thread.join(5.0)
    for g in nodes:
        g.node.destroy_node()


def _manager(names: list[str]) -> subprocess.Popen[str]:
    return subprocess.Popen([*stop.exec_prefix(), sys.executable, '-m',
                             'dobhsmic.tools.lifecycle_manager', ','.join(names)],
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                            start_new_session=True)


def test_the_manager_process_configures_then_activates_each_node_once(
        gates: list[GateNode]) -> None:
    for g in gates:
        g.release.set()
    names = [g.node.get_name() for g in gates]
    done = _finish(_manager(names), names)
    out = done.stdout
    assert done.returncode == 0, out
    assert out.splitlines() == [f'{names[0]}: configured', f'{names[1]}: configured',
                                f'{names[0]}: active', f'{names[1]}: active'], out
    assert [g.calls for g in gates] == [['configure', 'activate']] * 2
    assert [g.state() for g in gates] == ['active', 'active']


def test_ctrl_c_while_a_transition_is_pending_exits_0(gates: list[GateNode]) -> None:
    proc = _manager([g.node.get_name() for g in gates])
    assert gates[0].entered.wait(EXIT_TIMEOUT_S), 'the manager never asked to configure'
    t0 = time.monotonic()
    os.killpg(proc.pid, signal.SIGINT)
    done = _finish(proc, [])
    out = done.stdout
    assert done.returncode == 0, out
    assert 'Traceback' not in out and 'error' not in out, out
    assert time.monotonic() - t0 < 5.0, 'expected the manager to stop within its 0.1 s spin'
    gates[0].release.set()
    assert gates[0].calls == ['configure'] and gates[1].calls == []


def test_a_refused_configure_is_exit_1_with_the_node_named(context: Any) -> None:
    from rclpy.executors import SingleThreadedExecutor

    name = f'gate_refuse_{uuid.uuid4().hex[:8]}'
    gate = GateNode(context, name, refuse=True)
    gate.release.set()
    ex = SingleThreadedExecutor(context=context)
    ex.add_node(gate.node)
    thread = threading.Thread(target=ex.spin, daemon=True)
    thread.start()
    try:
        done = _finish(_manager([name]), [name])
    finally:
        ex.shutdown()
        thread.join(5.0)
        gate.node.destroy_node()
    assert done.returncode == 1, done.stdout
    assert f'lifecycle: error: {name}: configure refused' in done.stdout, done.stdout
