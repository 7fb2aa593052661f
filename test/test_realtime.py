"""Real-time placement (:mod:`dobhsmic.nodes.realtime`).

Applied where permitted, else a warning and the fallback; the real refusal is checked in a
process without privileges.
"""

from __future__ import annotations

import errno
import os
from pathlib import Path
import subprocess
import sys
from typing import Any

import pytest

from dobhsmic.core.errors import ConfigError
from dobhsmic.nodes import realtime
from dobhsmic.nodes.realtime import RealtimeRequest

ROOT = Path(__file__).resolve().parents[1]
NOBODY = 65534


class _Log:
    def __init__(self) -> None:
        self.lines: list[tuple[str, str]] = []

    def info(self, text: str) -> None:
        self.lines.append(('info', text))

    def warning(self, text: str) -> None:
        self.lines.append(('warning', text))


class _FakeSystem:
    """Records the calls; refuses SCHED_FIFO from the second thread on when asked."""

    def __init__(self, refuse_fifo_at: int | None = None, mlock_errno: int = 0) -> None:
        self.policy: dict[int, int] = {}
        self.affinity: dict[int, set[int]] = {}
        self.refuse_fifo_at = refuse_fifo_at
        self.mlock_errno = mlock_errno

    def calls(self) -> Any:
        return realtime._Calls(set_scheduler=self.set_scheduler,
                               set_affinity=self.set_affinity,
                               lock_all=lambda flags: self.mlock_errno,
                               threads=lambda: [11, 12, 13])

    def set_scheduler(self, tid: int, policy: int, param: Any) -> None:
        if policy == os.SCHED_FIFO and self.refuse_fifo_at is not None and (
                len(self.policy) >= self.refuse_fifo_at):
            raise PermissionError(errno.EPERM, 'Operation not permitted')
        self.policy[tid] = policy

    def set_affinity(self, tid: int, cpus: set[int]) -> None:
        self.affinity[tid] = cpus


def test_every_thread_gets_the_priority_the_cpus_and_the_memory_lock() -> None:
    fake = _FakeSystem()
    placed = realtime.apply(RealtimeRequest(80, (0,), True), fake.calls())
    assert fake.policy == {11: os.SCHED_FIFO, 12: os.SCHED_FIFO, 13: os.SCHED_FIFO}
    assert fake.affinity == {11: {0}, 12: {0}, 13: {0}}
    assert (placed.priority, placed.cpus, placed.lock_memory, placed.refused) == (
        80, (0,), True, [])
    assert placed.summary() == 'SCHED_FIFO 80, CPUs [0], memory locked'


def test_a_refused_priority_falls_back_to_normal_scheduling_and_says_why() -> None:
    fake = _FakeSystem(refuse_fifo_at=1, mlock_errno=errno.ENOMEM)
    log = _Log()
    placed = realtime.apply_and_log(RealtimeRequest(80, (), True), log, fake.calls())
    assert placed is not None
    # The thread switched before the refusal went back: no process half real time.
    assert set(fake.policy.values()) == {os.SCHED_OTHER}
    assert placed.priority == 0 and not placed.lock_memory
    assert log.lines[0] == ('info', f'real-time placement: normal scheduling, any CPU, memory '
                                    f'not locked (pid {os.getpid()})')
    warnings = [text for kind, text in log.lines if kind == 'warning']
    assert len(warnings) == 2
    assert 'SCHED_FIFO 80 not permitted: EPERM' in warnings[0]
    assert 'CAP_SYS_NICE' in warnings[0] and warnings[0].endswith('continuing without it')
    assert 'mlockall not permitted: ENOMEM' in warnings[1] and 'ulimit -l' in warnings[1]


def test_nothing_asked_nothing_done_nothing_logged() -> None:
    fake = _FakeSystem()
    log = _Log()
    assert realtime.apply_and_log(RealtimeRequest(), log, fake.calls()) is None
    assert log.lines == [] and fake.policy == {}


def test_requests_of_one_process_merge_to_the_stronger() -> None:
    a = RealtimeRequest(80, (0, 1), False)
    b = RealtimeRequest(60, (1,), True)
    assert a.merged(b) == RealtimeRequest(80, (1,), True)
    assert RealtimeRequest().merged(b) == b
    assert a.merged(RealtimeRequest()) == a


def test_parameters_are_validated() -> None:
    cpu = min(os.sched_getaffinity(0))
    assert realtime.request_from({'realtime.priority': 5, 'realtime.cpus': str(cpu),
                                  'realtime.lock_memory': True}) == RealtimeRequest(
        5, (cpu,), True)
    assert realtime.request_from({}) == RealtimeRequest()
    with pytest.raises(ConfigError, match='expected 0..99, got 120'):
        realtime.request_from({'realtime.priority': 120})
    with pytest.raises(ConfigError, match='expected CPUs among'):
        realtime.request_from({'realtime.cpus': '4096'})


@pytest.mark.parametrize('module', ['dobhsmic.nodes.hsmic_controller_node',
                                    'sim_bridge.servo_bridge_node'])
def test_the_schema_defaults_are_the_unset_request(module: str) -> None:
    import importlib

    schema = importlib.import_module(module).SCHEMA
    values = {k: v for k, v in schema.defaults().items() if k.startswith('realtime.')}
    assert set(values) == {'realtime.priority', 'realtime.cpus', 'realtime.lock_memory'}
    assert realtime.request_from(values) == RealtimeRequest()


_CHILD = """
import os, sys
from dobhsmic.nodes import realtime  # imported first: the stdlib is root's
if len(sys.argv) > 1:
    os.setgid({nobody}); os.setuid({nobody})
placed = realtime.apply(realtime.RealtimeRequest(10, (), True))
policies = {{os.sched_getscheduler(int(t)) for t in os.listdir('/proc/self/task')}}
print(placed.priority, placed.lock_memory, sorted(policies), len(placed.refused))
for line in placed.refused:
    print(line)
"""


def _child(*args: str) -> list[str]:
    result = subprocess.run([sys.executable, '-c', _CHILD.format(nobody=NOBODY), *args],
                            cwd=ROOT, capture_output=True, text=True, timeout=120,
                            env=dict(os.environ, PYTHONPATH=str(ROOT)))
    assert result.returncode == 0, result.stderr
    return result.stdout.splitlines()


@pytest.mark.skipif(os.geteuid() != 0, reason='needs root to drop to an unprivileged user')
def test_an_unprivileged_process_is_refused_and_keeps_running_normally() -> None:
    lines = _child('drop')
    priority, locked, policies, refused = lines[0].split(' ', 3)
    assert (priority, locked) == ('0', 'False')
    assert policies == f'[{os.SCHED_OTHER}]'
    assert refused == '2'
    assert 'SCHED_FIFO 10 not permitted: EPERM' in lines[1]
    assert 'mlockall not permitted' in lines[2]


@pytest.mark.skipif(os.geteuid() != 0, reason='SCHED_FIFO needs root or CAP_SYS_NICE')
def test_a_privileged_process_runs_every_thread_fifo() -> None:
    lines = _child()
    assert lines[0] == f'10 True [{os.SCHED_FIFO}] 0'
