"""Stop requests of a dobhsmic process: SIGINT and SIGTERM set a flag, they never raise.

Every entry point (the three node executables and the ``dobhsmic`` command) calls
``install(immediate=True)`` as its first statement, before the heavy imports (numpy,
Pinocchio, MuJoCo, rclpy, numba kernels compiled at import: seconds on a loaded machine):
there a signal ends the process at once with exit code 0 (``os._exit``: nothing to clean
up yet; a watchdog thread makes it prompt even inside a long compile). Once the process
has something to shut down, ``install()`` makes a signal only set :data:`REQUEST`; the
process checks it where it is safe to stop (the nodes between two callbacks,
:mod:`dobhsmic.nodes.process`), then shuts down in order: executor, publishers flushed,
nodes destroyed, context shut down. At the very end :func:`ignore_further` ignores
later signals (the interpreter's finalisation would otherwise restore the default actions:
a second Ctrl-C there killed the process, exit -2). Why not the defaults:

- rclpy's handlers shut the context down inside the signal handler, while callbacks still
  run: ``RCLError: ... publisher's context is invalid``, ``Failed to publish``, and the
  EventsExecutor's ``[FATAL] Exception in '...' callback``;
- Python's SIGINT handler raises ``KeyboardInterrupt`` at any bytecode (an import, a
  callback): a traceback; the default SIGTERM action kills the process (exit -15).

Only the stdlib is imported here (it runs before anything else).

Processes started by ``dobhsmic run`` get :func:`child_preexec`: SIGINT and SIGTERM blocked
from the fork until :func:`install` unblocks them (a signal during the interpreter's start-up
stays pending and is handled then), and ``PR_SET_PDEATHSIG`` (SIGTERM when the parent dies).
A process that finds :data:`PARENT_PID_ENV` in its environment (set by ``dobhsmic run`` and
the launch file) asks for the same SIGTERM when that parent dies (:func:`exit_with_parent`).
Where the spawner takes no ``preexec_fn`` (``ros2 launch``), :func:`exec_prefix` is a command
prefix that execs the command with the same mask.
"""

from __future__ import annotations

import ctypes
import functools
import os
import signal
import sys
import threading
from types import FrameType
from typing import Any

STOP_SIGNALS: tuple[signal.Signals, ...] = (signal.SIGINT, signal.SIGTERM)
PARENT_PID_ENV = 'DOBHSMIC_PARENT_PID'
"""Environment variable with the pid of the process whose death stops this one."""
_PR_SET_PDEATHSIG = 1
BLOCK_AND_EXEC_CODE = ('import os, sys, _signal as s; '
                       's.pthread_sigmask(s.SIG_BLOCK, {s.SIGINT, s.SIGTERM}); '
                       'os.execvp(sys.argv[1], sys.argv[1:])')
""":func:`exec_prefix` where ``env`` cannot block signals: ``python -S -c`` this (``_signal``
is built in; importing ``signal`` builds enums, tens of ms under load)."""


class StopRequest:
    """The process's stop request: set by the first SIGINT/SIGTERM (or :meth:`set`).

    Attributes:
        signum: The signal that asked to stop (None: not requested, or by :meth:`set`).
        reason: Why the process stops, for the log.
    """

    def __init__(self) -> None:
        self._event = threading.Event()
        self.signum: int | None = None
        self.reason = ''
        self.immediate = False
        """True during the start-up imports: a signal exits at once (see :func:`install`)."""

    def is_set(self) -> bool:
        """True once a stop was requested."""
        return self._event.is_set()

    def set(self, reason: str = 'stop requested') -> None:
        """Request the stop (idempotent: the first reason is kept)."""
        if not self._event.is_set():
            self.reason = reason
        self._event.set()

    def wait(self, timeout_s: float | None = None) -> bool:
        """Wait up to ``timeout_s`` for the request; True when it is set."""
        return self._event.wait(timeout_s)

    def handle(self, signum: int, frame: FrameType | None = None) -> None:
        """The signal handler: remember the first signal, set the request.

        While :attr:`immediate` (the start-up imports) the process exits with code 0.
        """
        if self.signum is None and not self._event.is_set():
            self.signum = signum
        self.set(f'{signal.Signals(signum).name} received')
        if self.immediate:
            _exit_now()


REQUEST = StopRequest()
"""The stop request of this process (one per process)."""
_installed = False


def install(*, immediate: bool = False) -> StopRequest:
    """Install the SIGINT/SIGTERM handlers (idempotent) and unblock them.

    Call it first in every entry point, from the main thread. Signals that arrived while
    they were blocked (:func:`child_preexec`) are handled now.

    Args:
        immediate: A signal ends the process at once with exit code 0: for the imports,
            before anything needs shutting down. A Python handler runs only when the main
            thread is back in the interpreter loop, which a compile (numba kernels are
            compiled at import) can delay by seconds; so a watchdog thread, woken through
            :func:`signal.set_wakeup_fd` by the C-level handler, exits too. False: a signal
            only sets the request (the watchdog is disarmed).

    Returns:
        :data:`REQUEST`.
    """
    global _installed
    set_immediate(immediate)
    if not _installed:
        for sig in STOP_SIGNALS:
            signal.signal(sig, REQUEST.handle)
        _installed = True
    signal.pthread_sigmask(signal.SIG_UNBLOCK, STOP_SIGNALS)
    exit_with_parent()
    return REQUEST


def set_immediate(immediate: bool) -> None:
    """Switch between "exit at once" (start-up) and "set the request" (see :func:`install`).

    Call it from the main thread.
    """
    REQUEST.immediate = immediate
    if immediate:
        signal.set_wakeup_fd(_watchdog_fd(), warn_on_full_buffer=False)
    elif _watchdog_pipe:
        signal.set_wakeup_fd(-1)


_watchdog_pipe: list[int] = []


def _watchdog_fd() -> int:
    """The write end of the watchdog's pipe (the watchdog thread started on first use)."""
    if not _watchdog_pipe:
        read_fd, write_fd = os.pipe()
        os.set_blocking(write_fd, False)
        _watchdog_pipe.extend((read_fd, write_fd))
        threading.Thread(target=_watch, args=(read_fd,), name='dobhsmic-stop-watchdog',
                         daemon=True).start()
    return _watchdog_pipe[1]


def _watch(read_fd: int) -> None:
    """Exit when a stop signal arrives while :attr:`StopRequest.immediate`."""
    wanted = {int(s) for s in STOP_SIGNALS}
    while True:
        data = os.read(read_fd, 64)
        if not data:
            return
        if REQUEST.immediate and wanted & set(data):
            REQUEST.set(f'{signal.Signals(next(iter(wanted & set(data)))).name} received')
            _exit_now()


def _exit_now() -> None:
    """Leave with exit code 0 without the interpreter's finalisation (start-up only)."""
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except (OSError, ValueError, AttributeError):
            pass
    os._exit(0)


def ignore_further() -> None:
    """Ignore SIGINT/SIGTERM from now on: the process has shut down and is exiting."""
    for sig in STOP_SIGNALS:
        signal.signal(sig, signal.SIG_IGN)


def installed() -> bool:
    """True when :func:`install` has run in this process."""
    return _installed


def restore_defaults() -> None:
    """Give SIGINT/SIGTERM back their Python defaults; re-deliver a signal already received.

    For commands that stop by ``KeyboardInterrupt`` (the in-process experiment runner): an
    early Ctrl-C, caught by the flag handler during start-up, then acts as it would have.
    """
    global _installed
    signal.signal(signal.SIGINT, signal.default_int_handler)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    _installed = False
    if REQUEST.signum is not None:
        signal.raise_signal(REQUEST.signum)


def set_parent_death_signal(sig: int = signal.SIGTERM) -> bool:
    """``prctl(PR_SET_PDEATHSIG, sig)``: ``sig`` is sent when the parent thread exits.

    Returns:
        True when the kernel accepted it (Linux), False elsewhere.
    """
    prctl = _prctl()
    return prctl is not None and int(prctl(_PR_SET_PDEATHSIG, int(sig), 0, 0, 0)) == 0


@functools.lru_cache(maxsize=1)
def _prctl() -> Any:
    """Libc's ``prctl`` (None off Linux); resolved once, before any fork uses it."""
    if not sys.platform.startswith('linux'):
        return None
    try:
        return ctypes.CDLL(None, use_errno=True).prctl
    except (OSError, AttributeError):
        return None


def exit_with_parent(env: dict[str, str] | Any = None) -> bool:
    """Stop when the process named by :data:`PARENT_PID_ENV` dies (SIGTERM from the kernel).

    The variable names the parent's pid so that a parent that died before this process got
    here is noticed (the parent pid then differs) and stops it at once: during the start-up
    (:func:`install` with ``immediate``) the process exits with code 0 right here, before
    its imports (``ros2 launch`` killed by SIGTERM while its nodes start).

    Args:
        env: The environment to read (``os.environ`` when None).

    Returns:
        True when the variable was set and the death signal is armed (or the stop requested).
    """
    text = (os.environ if env is None else env).get(PARENT_PID_ENV, '')
    if not text.strip().isdigit():
        return False
    if not set_parent_death_signal(signal.SIGTERM):
        return False
    if os.getppid() != int(text):
        REQUEST.set(f'parent process {text} is gone')
        if REQUEST.immediate:  # still starting (an entry point): nothing to stop yet
            _exit_now()
    return True


def prepare_children() -> None:
    """Resolve what :func:`child_preexec` calls, in the parent (before any fork)."""
    _prctl()


def exec_prefix(*, use_env: bool = True) -> list[str]:
    """A command prefix that execs the command with SIGINT/SIGTERM blocked.

    ``prefix + argv`` starts ``argv`` as :func:`child_preexec` does (without the death
    signal: :func:`exit_with_parent` arms it from :data:`PARENT_PID_ENV`), for spawners that
    take a command only (the launch file's ``prefix``): a signal during the interpreter's
    start-up stays pending until the entry point's :func:`install` unblocks it. GNU ``env
    --block-signal`` (coreutils >= 8.31: a C program, the mask is set within ~1 ms of the
    exec), else ``python -S -c`` :data:`BLOCK_AND_EXEC_CODE` (~20 ms, a signal in that window
    still gets the default action).

    Args:
        use_env: Prefer ``env`` when it can block signals (False: the Python prefix).

    Returns:
        The prefix (argv items).
    """
    env = _env_blocking_signals() if use_env else None
    if env is not None:
        return [env, '--block-signal=INT,TERM']
    return [sys.executable, '-S', '-c', BLOCK_AND_EXEC_CODE]


@functools.lru_cache(maxsize=1)
def _env_blocking_signals() -> str | None:
    """The path of an ``env`` that supports ``--block-signal`` (None: none here)."""
    import shutil
    import subprocess

    env = shutil.which('env')
    if env is None:
        return None
    try:
        done = subprocess.run([env, '--block-signal=INT,TERM', 'true'], capture_output=True,
                              timeout=10.0, check=False)
    except (OSError, subprocess.TimeoutExpired):
        return None
    return env if done.returncode == 0 else None


def child_preexec() -> None:
    """``preexec_fn`` of node processes: block SIGINT/SIGTERM, die with the parent.

    Runs in the child between fork and exec; the mask and the death signal survive the exec
    (and the ROS wheels' re-exec), so a signal during the interpreter's start-up stays
    pending until :func:`install` unblocks it.
    """
    signal.pthread_sigmask(signal.SIG_BLOCK, STOP_SIGNALS)
    set_parent_death_signal(signal.SIGTERM)
