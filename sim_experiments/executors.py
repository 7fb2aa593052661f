"""Where batch runs go: a ``concurrent.futures`` executor, local processes or a Dask cluster.

``dobhsmic report`` and ``dobhsmic sweep`` submit independent jobs (a module-level function
and picklable arguments; the job returns JSON-like results) to:

* a local ``ProcessPoolExecutor`` (``spawn`` context, ``workers`` processes) by default;
* a Dask distributed cluster given its scheduler address (``--scheduler tcp://host:8786``):
  ``distributed.Client(address).get_executor()``, the same interface. Every worker needs
  this package installed (the same version) and a writable work directory at the same
  path (the jobs write their run directories there); only results travel back;
* ``workers=0``: no executor, the jobs run one after the other in this process (the serial
  reference the parallel runs must reproduce).

:func:`run_jobs` collects the results keyed by the job's key (completion order does not
matter: the caller orders them), counts failures, and shows progress (jobs done, elapsed,
an estimate of the time left from the jobs' costs).
"""

from __future__ import annotations

from collections.abc import Callable, Hashable, Iterator, Sequence
import concurrent.futures as cf
import contextlib
from dataclasses import dataclass
import functools
import multiprocessing
import sys
import time
from typing import Any, TextIO

from dobhsmic.core.errors import ConfigError


@dataclass(frozen=True)
class Job:
    """One unit of work.

    Attributes:
        key: Identifies the job and its result (hashable, picklable).
        fn: A module-level function (picklable by reference).
        args: Its positional arguments (picklable).
        cost: Relative cost for the progress estimate (runs).
    """

    key: Hashable
    fn: Callable[..., Any]
    args: tuple[Any, ...]
    cost: float = 1.0


@contextlib.contextmanager
def executor(workers: int, scheduler: str | None = None,
             connect_timeout_s: float = 30.0) -> Iterator[cf.Executor | None]:
    """The executor of a batch (None: run in this process, serially).

    Args:
        workers: Local worker processes (0: serial, no executor); ignored with a scheduler.
        scheduler: Address of a Dask distributed scheduler, or None for local processes.
        connect_timeout_s: How long to try to reach the scheduler.

    Yields:
        The executor, shut down on exit.

    Raises:
        ConfigError: When a scheduler is given but ``distributed`` is not installed or the
            scheduler cannot be reached.
    """
    if scheduler:
        try:
            from distributed import Client
        except ImportError as exc:
            raise ConfigError('--scheduler: expected the dask distributed package '
                              f'(pip install "dask[distributed]"), got {exc}') from exc
        try:
            client = Client(scheduler, timeout=connect_timeout_s)
        except OSError as exc:
            raise ConfigError(f'--scheduler: expected a reachable Dask scheduler, got '
                              f'{scheduler!r}: {exc}') from exc
        try:
            yield client.get_executor()
        finally:
            client.close()
        return
    if workers <= 0:
        yield None
        return
    ctx = multiprocessing.get_context('spawn')
    with cf.ProcessPoolExecutor(max_workers=workers, mp_context=ctx) as pool:
        yield pool


class Progress:
    """``label: done/total jobs, elapsed, ~left, last KEY`` on one line (or one per job)."""

    def __init__(self, label: str, jobs: Sequence[Job], enabled: bool,
                 stream: TextIO | None = None) -> None:
        """Start the clock for ``jobs``."""
        self.label = label
        self.total = len(jobs)
        self.total_cost = sum(j.cost for j in jobs) or 1.0
        self.done = 0
        self.done_cost = 0.0
        self.stream = stream if stream is not None else sys.stderr
        self.enabled = enabled
        self.tty = enabled and self.stream.isatty()
        self.t0 = time.perf_counter()

    def update(self, job: Job) -> None:
        """Record one finished job and redraw."""
        self.done += 1
        self.done_cost += job.cost
        if not self.enabled:
            return
        el = time.perf_counter() - self.t0
        left = el * (self.total_cost - self.done_cost) / max(self.done_cost, 1e-9)
        key = '/'.join(map(str, job.key)) if isinstance(job.key, tuple) else str(job.key)
        text = (f'{self.label}: {self.done}/{self.total} jobs, {el:5.0f} s elapsed, '
                f'~{left:5.0f} s left, last {key}')
        self.stream.write(f'\r{text:100s}' if self.tty else text + '\n')
        self.stream.flush()

    def close(self) -> None:
        """End the progress line."""
        if self.tty:
            self.stream.write('\n')
            self.stream.flush()


def run_jobs(jobs: Sequence[Job], pool: cf.Executor | None, progress: Progress | None = None,
             ) -> tuple[dict[Hashable, Any], dict[Hashable, str]]:
    """Run every job (on ``pool``, or here when None); results and errors by key.

    Args:
        jobs: The jobs (distinct keys).
        pool: The executor of :func:`executor`, or None for serial execution here.
        progress: Progress display, updated per finished job.

    Returns:
        ``(results, errors)``: the return value of each job that succeeded, and
        ``'ExceptionType: message'`` of each that raised.
    """
    results: dict[Hashable, Any] = {}
    errors: dict[Hashable, str] = {}

    def finish(job: Job, call: Callable[[], Any]) -> None:
        try:
            results[job.key] = call()
        except Exception as exc:  # noqa: BLE001 - reported per job by the caller
            errors[job.key] = f'{type(exc).__name__}: {exc}'
        if progress is not None:
            progress.update(job)

    if pool is None:
        for job in jobs:
            finish(job, functools.partial(job.fn, *job.args))
    else:
        futures = {pool.submit(job.fn, *job.args): job for job in jobs}
        for fut in cf.as_completed(futures):
            finish(futures[fut], fut.result)
    if progress is not None:
        progress.close()
    return results, errors
