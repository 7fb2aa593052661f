"""Real-time placement of a node process: ``SCHED_FIFO``, CPU affinity and ``mlockall``.

The servo bridge and the controller take it from their ``realtime.*`` parameters
(``priority``, ``cpus``, ``lock_memory``); ``dobhsmic run --rt-priority N --rt-cpus LIST
--rt-lock-memory`` sets them for both. Each setting applies to every thread the process has
(the executor thread and the middleware's receive threads: a receive thread left at normal
priority would be preempted by a CPU hog while the loop waits for its message) and to the
threads it starts later (inherited). In a composed process the settings are the process's:
the strongest any node asks for wins.

Where a setting is not permitted (no ``CAP_SYS_NICE`` / ``RLIMIT_RTPRIO``, a container
without real-time quota, ``RLIMIT_MEMLOCK``, a CPU outside the cgroup) the process keeps
running with what it has: one warning line names the setting, the reason and the remedy,
and :class:`Placement` reports what took effect. Never silent, never fatal.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
import ctypes
from dataclasses import dataclass, field
import errno
import os
from typing import Any

from dobhsmic.core.errors import ConfigError

MAX_PRIORITY = 99
_MCL_CURRENT, _MCL_FUTURE = 1, 2


@dataclass(frozen=True)
class RealtimeRequest:
    """What a node asks for.

    Attributes:
        priority: ``SCHED_FIFO`` priority 1..99; 0 keeps normal scheduling.
        cpus: CPUs to confine the process to (empty: no pinning).
        lock_memory: ``mlockall(MCL_CURRENT | MCL_FUTURE)``.
    """

    priority: int = 0
    cpus: tuple[int, ...] = ()
    lock_memory: bool = False

    @property
    def wanted(self) -> bool:
        """True when anything is asked for."""
        return bool(self.priority or self.cpus or self.lock_memory)

    def merged(self, other: RealtimeRequest) -> RealtimeRequest:
        """The stronger of two requests (one process running both nodes).

        The higher priority, memory locked if either asks; the CPUs both allow (the later
        request's when they have none in common).
        """
        common = tuple(sorted(set(self.cpus) & set(other.cpus)))
        cpus = (common or other.cpus) if (self.cpus and other.cpus) else (
            self.cpus or other.cpus)
        return RealtimeRequest(max(self.priority, other.priority), cpus,
                               self.lock_memory or other.lock_memory)


@dataclass
class Placement:
    """What took effect, and what did not with why (one entry per refused setting)."""

    priority: int = 0
    cpus: tuple[int, ...] = ()
    lock_memory: bool = False
    refused: list[str] = field(default_factory=list)

    def summary(self) -> str:
        """One line for the log."""
        parts = [f'SCHED_FIFO {self.priority}' if self.priority else 'normal scheduling',
                 f'CPUs {list(self.cpus)}' if self.cpus else 'any CPU',
                 'memory locked' if self.lock_memory else 'memory not locked']
        return ', '.join(parts)


def parse_cpus(text: str | Sequence[int] | None) -> tuple[int, ...] | None:
    """Return a CPU list (``'1'``, ``'0,1'``, ``[1]``) as sorted CPU numbers, None for none.

    Raises:
        ConfigError: When an entry is not an integer or the CPU is not available to this
            process.
    """
    if text is None or text == '' or (not isinstance(text, str) and len(text) == 0):
        return None
    items: Sequence[Any] = text.split(',') if isinstance(text, str) else text
    try:
        cpus = tuple(sorted({int(c) for c in items}))
    except (TypeError, ValueError) as exc:
        raise ConfigError(f'cpus: expected integers like 1 or 0,1, got {text!r}') from exc
    available = sorted(os.sched_getaffinity(0))
    if not cpus or not set(cpus) <= set(available):
        raise ConfigError(f'cpus: expected CPUs among {available}, got {list(cpus)}')
    return cpus


def request_from(values: dict[str, Any]) -> RealtimeRequest:
    """The request in a node's coerced parameter values (``realtime.*``).

    Raises:
        ConfigError: On a priority outside 0..99 or an unavailable CPU.
    """
    unset = RealtimeRequest()  # what a missing key means (the schemas' defaults too)
    priority = int(values.get('realtime.priority', unset.priority))
    if not 0 <= priority <= MAX_PRIORITY:
        raise ConfigError(f'realtime.priority: expected 0..{MAX_PRIORITY}, got {priority}')
    cpus = parse_cpus(values.get('realtime.cpus', unset.cpus)) or ()
    return RealtimeRequest(priority, cpus,
                           bool(values.get('realtime.lock_memory', unset.lock_memory)))


@dataclass
class _Calls:
    """The system calls (replaceable in tests)."""

    set_scheduler: Callable[[int, int, Any], None] = os.sched_setscheduler
    set_affinity: Callable[[int, Any], None] = os.sched_setaffinity
    lock_all: Callable[[int], int] | None = None
    threads: Callable[[], list[int]] = field(default=lambda: _threads())


def _threads() -> list[int]:
    """Thread ids of this process (``/proc/self/task``; the calling thread alone elsewhere)."""
    try:
        return sorted(int(t) for t in os.listdir('/proc/self/task'))
    except OSError:
        return [0]


def _mlockall(flags: int) -> int:
    libc = ctypes.CDLL(None, use_errno=True)
    if libc.mlockall(flags) != 0:
        return ctypes.get_errno()
    return 0


_REMEDY = {
    'priority': 'run as root or grant CAP_SYS_NICE / an rtprio limit (limits.conf); in a '
                'container, --cap-add SYS_NICE and a real-time quota',
    'cpus': 'pick CPUs this process may use (its cgroup cpuset)',
    'lock_memory': 'raise RLIMIT_MEMLOCK (ulimit -l) or grant CAP_IPC_LOCK',
}


def _why(exc: OSError) -> str:
    return errno.errorcode.get(exc.errno or 0, str(exc.errno)) + f' ({exc.strerror})'


def apply(request: RealtimeRequest, calls: _Calls | None = None) -> Placement:
    """Apply ``request`` to every thread of this process; fall back where refused.

    Returns:
        What took effect; :attr:`Placement.refused` names each refused setting with the
        reason and the remedy.
    """
    calls = calls or _Calls()
    placed = Placement()
    if request.priority:
        try:
            for tid in calls.threads():
                calls.set_scheduler(tid, os.SCHED_FIFO, os.sched_param(request.priority))
            placed.priority = request.priority
        except OSError as exc:
            placed.refused.append(f'SCHED_FIFO {request.priority} not permitted: {_why(exc)}; '
                                  f'{_REMEDY["priority"]}')
            _restore_normal(calls)
    if request.cpus:
        try:
            for tid in calls.threads():
                calls.set_affinity(tid, set(request.cpus))
            placed.cpus = request.cpus
        except OSError as exc:
            placed.refused.append(f'CPU affinity {list(request.cpus)} not permitted: '
                                  f'{_why(exc)}; {_REMEDY["cpus"]}')
    if request.lock_memory:
        code = (calls.lock_all or _mlockall)(_MCL_CURRENT | _MCL_FUTURE)
        if code == 0:
            placed.lock_memory = True
        else:
            placed.refused.append(f'mlockall not permitted: {errno.errorcode.get(code, code)} '
                                  f'({os.strerror(code)}); {_REMEDY["lock_memory"]}')
    return placed


def _restore_normal(calls: _Calls) -> None:
    """Threads that were switched before a refusal go back to normal scheduling."""
    for tid in calls.threads():
        try:
            calls.set_scheduler(tid, os.SCHED_OTHER, os.sched_param(0))
        except OSError:
            pass


_process_request = RealtimeRequest()
"""What the nodes of this process asked for so far (merged)."""


def apply_and_log(request: RealtimeRequest, logger: Any,
                  calls: _Calls | None = None) -> Placement | None:
    """:func:`apply` the process's request merged with ``request``, then log the placement.

    One info line with what took effect, one warning per refused setting (with its reason
    and remedy). In a composed process each node's request is merged into the process's
    (:meth:`RealtimeRequest.merged`), so a later node never weakens an earlier one's.

    Returns:
        The placement, or None when nothing was asked for (nothing is logged then).
    """
    global _process_request
    if not request.wanted:
        return None
    _process_request = _process_request.merged(request)
    placed = apply(_process_request, calls)
    logger.info(f'real-time placement: {placed.summary()} (pid {os.getpid()})')
    for line in placed.refused:
        logger.warning(f'real-time placement: {line}; continuing without it')
    return placed
