"""Garbage collection for the 1 kHz node processes: freeze the start-up heap, watch the pauses.

A node process holds about 150 000 gc-tracked objects once it is built (the robot model,
the simulator, numba/MuJoCo/Pinocchio, rclpy, the message types), nearly all of them alive
until the process ends. Steady-state running adds none (the bridge: +0 objects over 12 000
real-time cycles), but CPython's full (generation-2) collection still traverses all of them:
40-50 ms on this machine, 17-66 ms under load, far beyond a 1 ms cycle. The real-time Python
remedy, applied once by :func:`settle_gc` after start-up:

- ``gc.collect()`` then ``gc.freeze()``: the start-up objects move to the permanent
  generation, which no later collection traverses (a full collection then costs ~0 ms);
- a raised generation-0 threshold (:data:`GC_THRESHOLDS`): fewer young collections; the
  per-cycle objects (messages, arrays) are freed by reference counting, not by the collector.

:class:`GcPauses` (installed in ``gc.callbacks`` by :func:`settle_gc`) counts the collections
per generation with their longest pause and reports a pause above :data:`GC_PAUSE_WARN_S`
(the caller throttles), so a collector pause is never a silent stall.
"""

from __future__ import annotations

from collections.abc import Callable
import gc
import time
from typing import Any

FROZEN_LOG = 'start-up objects frozen'
"""Part of the one line logged once the process's nodes are built and about to spin."""

GC_THRESHOLDS = (10_000, 10, 10)
"""``gc.set_threshold`` after start-up: generation 0 at 10 000 (CPython: 700), then 10, 10."""
GC_PAUSE_WARN_S = 0.005
"""A collection pausing the process longer than this (s) is reported (5 cycles at 1 kHz)."""


class GcPauses:
    """``gc.callbacks`` entry: collections and the longest pause per generation.

    Args:
        warn: Called with one line when a collection pauses longer than ``warn_s``.
        warn_s: Pause reported through ``warn``, s.
        clock: Seconds (``time.perf_counter``).
    """

    def __init__(self, warn: Callable[[str], None] | None = None,
                 warn_s: float = GC_PAUSE_WARN_S,
                 clock: Callable[[], float] = time.perf_counter) -> None:
        self.warn, self.warn_s, self.clock = warn, warn_s, clock
        self.collections = [0, 0, 0]
        self.max_pause_s = [0.0, 0.0, 0.0]
        self.slow = 0
        self._t_start_s = 0.0
        self.previous_thresholds: tuple[int, int, int] = gc.get_threshold()

    def __call__(self, phase: str, info: dict[str, Any]) -> None:
        """The ``gc.callbacks`` protocol: ``phase`` ``start`` or ``stop``."""
        if phase == 'start':
            self._t_start_s = self.clock()
            return
        pause_s = self.clock() - self._t_start_s
        gen = int(info['generation'])
        self.collections[gen] += 1
        self.max_pause_s[gen] = max(self.max_pause_s[gen], pause_s)
        if pause_s > self.warn_s:
            self.slow += 1
            if self.warn is not None:
                self.warn(f'gc: a generation-{gen} collection paused the process '
                          f'{pause_s * 1e3:.1f} ms (> {self.warn_s * 1e3:.0f} ms; '
                          f'{self.slow} such pauses so far)')

    def release(self) -> None:
        """Undo :func:`settle_gc` (at shutdown): callback removed, heap unfrozen, thresholds."""
        if self in gc.callbacks:
            gc.callbacks.remove(self)
        gc.unfreeze()
        gc.set_threshold(*self.previous_thresholds)

    def summary(self) -> str:
        """One line: collections and the longest pause of each generation."""
        return 'gc collections: ' + ', '.join(
            f'gen{g} {n} (max {m * 1e3:.1f} ms)'
            for g, (n, m) in enumerate(zip(self.collections, self.max_pause_s)))


def settle_gc(log: Callable[[str], None], warn: Callable[[str], None] | None = None,
              thresholds: tuple[int, int, int] = GC_THRESHOLDS,
              clock: Callable[[], float] = time.perf_counter) -> GcPauses:
    """After start-up: collect, freeze the survivors, raise the thresholds, watch the pauses.

    Args:
        log: Receives the one summary line (objects frozen, the full collection it cost).
        warn: Receives a line for each collection pause above :data:`GC_PAUSE_WARN_S`.
        thresholds: ``gc.set_threshold`` values.
        clock: Seconds (``time.perf_counter``).

    Returns:
        The installed :class:`GcPauses` (in ``gc.callbacks``; ``release()`` undoes it all).
    """
    t0_s = clock()
    gc.collect()
    full_s = clock() - t0_s
    pauses = GcPauses(warn, clock=clock)
    gc.freeze()
    gc.set_threshold(*thresholds)
    gc.callbacks.append(pauses)
    log(f'gc: {gc.get_freeze_count()} {FROZEN_LOG} (the full collection before '
        f'took {full_s * 1e3:.1f} ms; later ones skip them), thresholds {thresholds}')
    return pauses
