"""Timing helpers of the benchmarks: per-call timing, statistics, spread, CPU hogs.

Figures on a shared machine drift by up to 2x between runs, so every benchmark measures
its baseline in the same run (interleaved where it can) and reports the ratio, repeats the
measurement and prints the spread (:func:`spread`).
"""

from __future__ import annotations

from collections.abc import Callable, Iterator, Sequence
import contextlib
from dataclasses import dataclass, field
import gc
import math
import os
import signal
import subprocess
import sys
import time

import numpy as np
from numpy.typing import NDArray

Array = NDArray[np.float64]


def timed(fn: Callable[[int], object], samples: int, warmup: int = 200) -> Array:
    """Per-call wall times (us) of ``fn(i)``, i = 0..samples-1, after ``warmup`` calls.

    The garbage collector is off while timing.

    Args:
        fn: The call to time; gets the sample index.
        samples: Number of timed calls.
        warmup: Number of untimed calls first (``fn(0) .. fn(warmup - 1)``).

    Returns:
        The wall times (samples,), microseconds.
    """
    for i in range(min(warmup, samples)):
        fn(i)
    out = np.empty(samples)
    clock = time.perf_counter_ns
    gc.disable()
    try:
        for i in range(samples):
            t0 = clock()
            fn(i)
            out[i] = (clock() - t0) * 1e-3
    finally:
        gc.enable()
    return out


def median(values: Sequence[float] | Array) -> float:
    """Median of a sequence (nan when empty)."""
    arr = np.asarray(values, dtype=np.float64)
    return float(np.median(arr)) if arr.size else math.nan


def percentile(values: Sequence[float] | Array, q: float) -> float:
    """``q``-th percentile (nan when empty)."""
    arr = np.asarray(values, dtype=np.float64)
    return float(np.percentile(arr, q)) if arr.size else math.nan


def spread(values: Sequence[float], digits: int = 3) -> str:
    """``median [min - max] (n)`` of repeated figures; one value as is; ``n/a`` if none."""
    vals = [v for v in values if v is not None and math.isfinite(v)]
    if not vals:
        return 'n/a'
    fmt = f'{{:.{digits}g}}'
    if len(vals) == 1:
        return fmt.format(vals[0])
    return (f'{fmt.format(median(vals))} [{fmt.format(min(vals))}-{fmt.format(max(vals))}]'
            f' ({len(vals)})')


@dataclass
class Figure:
    """One row of the benchmark table: repeated values and their baseline.

    Attributes:
        name: What is measured.
        unit: Unit of ``values``.
        target: The issue's target, as text (``<= 3x``).
        values: One value per repeat.
        baselines: The baseline measured in the same repeat (same length, or empty).
        baseline_name: What the baseline is.
        ratios: ``value / baseline`` per repeat (computed when both exist).
        meets: Predicate on the median value or ratio that says the target is met.
        judged_on: ``'ratio'`` or ``'value'``: what ``meets`` is applied to.
        note: Extra text printed under the row.
    """

    name: str
    unit: str
    target: str
    values: list[float] = field(default_factory=list)
    baselines: list[float] = field(default_factory=list)
    baseline_name: str = ''
    meets: Callable[[float], bool] | None = None
    judged_on: str = 'ratio'
    note: str = ''

    @property
    def ratios(self) -> list[float]:
        """``value / baseline`` of each repeat."""
        return [v / b for v, b in zip(self.values, self.baselines) if b and math.isfinite(b)]

    def verdict(self) -> str:
        """``met`` / ``NOT met`` / ``-`` (no predicate or no data)."""
        data = self.ratios if self.judged_on == 'ratio' else self.values
        data = [v for v in data if math.isfinite(v)]
        if self.meets is None or not data:
            return '-'
        return 'met' if self.meets(median(data)) else 'NOT met'


class Hogs:
    """``n`` CPU-bound processes (``while True: pass``), killed on exit (context manager)."""

    def __init__(self, n: int) -> None:
        """Prepare ``n`` hogs (started by ``__enter__``)."""
        self.n = int(n)
        self.procs: list[subprocess.Popen[bytes]] = []

    def __enter__(self) -> Hogs:
        for _ in range(self.n):
            self.procs.append(subprocess.Popen(
                [sys.executable, '-c', 'while True: pass'], stdin=subprocess.DEVNULL,
                stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                start_new_session=True))
        if self.procs:
            time.sleep(0.5)      # let them start (and re-exec once through the .pth hook)
        return self

    def __exit__(self, *exc: object) -> None:
        self.stop()

    def stop(self) -> None:
        """Kill every hog (by process group) and reap it."""
        for proc in self.procs:
            with contextlib.suppress(ProcessLookupError, PermissionError):
                os.killpg(proc.pid, signal.SIGKILL)
        for proc in self.procs:
            with contextlib.suppress(subprocess.TimeoutExpired):
                proc.wait(timeout=5.0)
        self.procs.clear()


@contextlib.contextmanager
def load(n_hogs: int) -> Iterator[Hogs]:
    """Run the body with ``n_hogs`` CPU hogs beside it (none when 0)."""
    hogs = Hogs(n_hogs)
    with hogs:
        yield hogs


def load_average() -> float:
    """The 1-minute load average (nan where unavailable)."""
    try:
        return float(os.getloadavg()[0])
    except OSError:
        return math.nan
