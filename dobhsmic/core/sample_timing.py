"""Timing and plausibility of a stream of stamped samples, judged from their stamps.

A driver publishes joint states stamped with its clock; the observer and the controller never
assume that samples are exactly ``dt`` apart. :class:`SampleTimeline` classifies each sample
(:meth:`SampleTimeline.commit` records an accepted one):

- ``dt_s`` is the stamp difference to the previous accepted sample; ``missed`` the number of
  nominal periods missing in between (``round(dt / nominal_dt) - 1``), counted;
- ``gap`` is true when ``dt_s > gap_s``: the caller documents what a gap does (the observer
  restarts warm, the controller holds and re-engages);
- a stamp equal to the last accepted one is a ``duplicate``, an older one ``out_of_order``;
- a stamp further ahead of the last accepted one than the wall time elapsed since then, by
  more than ``max_future_s``, is *suspect* (``reason 'suspect'``, not used, not yet
  reported). The next sample decides: if it goes on from the suspect's stamp, the stream
  really moved on (a driver that stalled, or a backlog a stalled node works off: its
  samples are processed later than they arrived) and the suspect counts as a missed sample;
  if it goes on from before, the suspect was a stamp in the future, reported then
  (``SampleVerdict.future`` of that next sample). This needs no clock shared with the driver
  (sim time, system time or a robot's own clock all work) and holds for stamps that run
  faster or slower than the wall clock (lockstep);
- a stream that keeps arriving older than the last accepted stamp (``resync_samples``
  consecutive ``out_of_order`` samples, increasing among themselves: a driver restarted its
  clock, or an accepted first sample was itself in the future) is re-synchronised: the
  sample is accepted with ``resync`` set, and the caller restarts what depends on continuity.

:func:`check_effort` rejects efforts beyond the model's effort limits (URDF) times
``effort_limit_factor`` (a small margin for the noise of a current-based torque signal).
"""

from __future__ import annotations

from dataclasses import dataclass
import math
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from dobhsmic.core.errors import ConfigError, as_float, require

Array = NDArray[np.float64]

DEFAULT_GAP_S = 0.05
"""A stamp interval longer than this is a gap by default, s."""
DEFAULT_MAX_FUTURE_S = 0.1
"""Tolerance of a stamp ahead of the elapsed wall time by default, s."""
DEFAULT_EFFORT_LIMIT_FACTOR = 1.05
"""Efforts beyond this times the URDF effort limit are dropped by default (5 % covers the
noise of a current-based torque signal)."""


@dataclass(frozen=True)
class SampleCheckConfig:
    """Thresholds of :class:`SampleTimeline` and :func:`check_effort`.

    Attributes:
        nominal_dt_s: Nominal sample period (> 0), s.
        gap_s: A stamp difference above this is a gap (> ``nominal_dt_s``), s.
        max_future_s: Tolerance of a stamp ahead of the elapsed wall time (> 0), s.
        resync_samples: Consecutive increasing out-of-order samples that re-synchronise the
            stream (>= 2).
        effort_limit_factor: Efforts above this times the URDF effort limit are rejected
            (>= 1).
    """

    nominal_dt_s: float = 0.001
    gap_s: float = DEFAULT_GAP_S
    max_future_s: float = DEFAULT_MAX_FUTURE_S
    resync_samples: int = 50
    effort_limit_factor: float = DEFAULT_EFFORT_LIMIT_FACTOR

    def __post_init__(self) -> None:
        dt = as_float('nominal_dt_s', self.nominal_dt_s, positive=True)
        gap = as_float('gap_s', self.gap_s, positive=True)
        require(gap > dt, ConfigError, f'gap_s: expected more than nominal_dt_s = {dt}, '
                f'got {gap}')
        as_float('max_future_s', self.max_future_s, positive=True)
        require(isinstance(self.resync_samples, int) and self.resync_samples >= 2,
                ConfigError, f'resync_samples: expected an integer >= 2, got '
                f'{self.resync_samples!r}')
        factor = as_float('effort_limit_factor', self.effort_limit_factor, positive=True)
        require(factor >= 1.0, ConfigError,
                f'effort_limit_factor: expected a number >= 1, got {factor}')


@dataclass(frozen=True)
class InputChecks:
    """The user-facing joint-state checks of a node (its ``inputs.*`` parameters).

    Attributes:
        max_future_s: Tolerance of a stamp ahead of the elapsed wall time (> 0), s.
        effort_limit_factor: Efforts beyond this times the URDF effort limit are dropped
            (>= 1; 5 % above the limit covers the noise of a current-based torque signal).
        gap_s: A stamp interval longer than this is a gap (> 0; at least two sample
            periods are used), s: the observer restarts warm.
    """

    max_future_s: float = DEFAULT_MAX_FUTURE_S
    effort_limit_factor: float = DEFAULT_EFFORT_LIMIT_FACTOR
    gap_s: float = DEFAULT_GAP_S

    def __post_init__(self) -> None:
        as_float('inputs.max_future_s', self.max_future_s, positive=True)
        as_float('inputs.gap_s', self.gap_s, positive=True)
        factor = as_float('inputs.effort_limit_factor', self.effort_limit_factor,
                          positive=True)
        require(factor >= 1.0, ConfigError,
                f'inputs.effort_limit_factor: expected a number >= 1, got {factor}')

    def check_config(self, nominal_dt_s: float, gap_s: float | None = None) -> SampleCheckConfig:
        """The :class:`SampleCheckConfig` for a stream of period ``nominal_dt_s``.

        Args:
            nominal_dt_s: Nominal sample period, s.
            gap_s: The gap threshold of this stream (None: ``self.gap_s``), s.
        """
        gap = self.gap_s if gap_s is None else gap_s
        return SampleCheckConfig(nominal_dt_s=nominal_dt_s,
                                 gap_s=max(gap, 2.0 * nominal_dt_s),
                                 max_future_s=self.max_future_s,
                                 effort_limit_factor=self.effort_limit_factor)


class SampleVerdict(NamedTuple):
    """How :meth:`SampleTimeline.classify` judged one sample.

    Attributes:
        accepted: The sample may be used.
        reason: ``''`` (accepted), ``'duplicate'``, ``'out_of_order'`` or ``'suspect'``.
        stamp_ns: The sample's stamp, ns.
        arrival_s: Its arrival (wall) time, s.
        dt_s: Stamp difference to the previous accepted sample (``nominal_dt_s`` for the first
            or a re-synchronised one), s.
        missed: Nominal periods missing before this sample.
        gap: ``dt_s > gap_s``.
        resync: The stream was re-synchronised at this sample.
        detail: Figures for a log line ("expected ..., got ...").
        future: The previous (suspect) sample proved to be stamped in the future; its figures
            are in ``future_detail``.
        future_detail: "expected ..., got ..." of that sample.
    """

    accepted: bool
    reason: str
    stamp_ns: int
    arrival_s: float
    dt_s: float
    missed: int
    gap: bool
    resync: bool
    detail: str
    future: bool = False
    future_detail: str = ''


class SampleTimeline:
    """Classifies stamped samples of one stream (module docstring).

    Args:
        config: Thresholds.

    Attributes:
        accepted: Samples committed.
        missed: Nominal periods missing between committed samples.
        gaps: Committed samples that followed a gap.
        resyncs: Re-synchronisations.
        future_stamps: Samples that proved to be stamped in the future.
        last_dt_s: ``dt_s`` of the last committed sample.
    """

    def __init__(self, config: SampleCheckConfig | None = None) -> None:
        self.config = config or SampleCheckConfig()
        self._nominal_ns = self.config.nominal_dt_s * 1e9
        self.last_stamp_ns: int | None = None
        self.last_arrival_s = 0.0
        self._suspect: tuple[int, str] | None = None
        self._behind_run = 0
        self._behind_last_ns: int | None = None
        self.future_stamps = 0
        self.accepted = 0
        self.missed = 0
        self.gaps = 0
        self.resyncs = 0
        self.last_dt_s = self.config.nominal_dt_s

    def reset(self) -> None:
        """Forget the stream (the next sample is accepted as a first one)."""
        self.last_stamp_ns = None
        self._suspect = None
        self._behind_run = 0
        self._behind_last_ns = None

    def classify(self, stamp_ns: int, arrival_s: float) -> SampleVerdict:
        """Judge a sample (the accepted state changes only in :meth:`commit`).

        What is updated here: the pending suspect (module docstring) and the count of
        consecutive out-of-order samples that leads to a re-synchronisation.

        Args:
            stamp_ns: Header stamp, ns.
            arrival_s: Wall time of its arrival or processing (any monotonic clock), s.

        Returns:
            The verdict.
        """
        cfg = self.config
        last = self.last_stamp_ns
        if last is None:
            return SampleVerdict(True, '', stamp_ns, arrival_s, cfg.nominal_dt_s, 0, False,
                                 False, '')
        suspect, self._suspect = self._suspect, None
        future = suspect is not None and stamp_ns < suspect[0]
        future_detail = suspect[1] if future and suspect is not None else ''
        if future:
            self.future_stamps += 1
        delta_ns = stamp_ns - last
        if delta_ns <= 0:
            verdict = self._behind(stamp_ns, arrival_s, delta_ns)
            return verdict._replace(future=future, future_detail=future_detail)
        self._behind_run = 0
        self._behind_last_ns = None
        dt_s = delta_ns * 1e-9
        elapsed_s = max(arrival_s - self.last_arrival_s, 0.0)
        if suspect is None and dt_s > elapsed_s + cfg.max_future_s:
            self._suspect = (stamp_ns, f'expected a stamp at most {elapsed_s:.3f} s + '
                             f'{cfg.max_future_s} s after the last one, got {dt_s:.3f} s')
            return SampleVerdict(False, 'suspect', stamp_ns, arrival_s, dt_s, 0, False,
                                 False, self._suspect[1], future, future_detail)
        missed = max(int(round(delta_ns / self._nominal_ns)) - 1, 0)
        return SampleVerdict(True, '', stamp_ns, arrival_s, dt_s, missed, dt_s > cfg.gap_s,
                             False, f'{dt_s * 1e3:.1f} ms since the last sample' if missed
                             else '', future, future_detail)

    def _behind(self, stamp_ns: int, arrival_s: float, delta_ns: int) -> SampleVerdict:
        cfg = self.config
        reason = 'duplicate' if delta_ns == 0 else 'out_of_order'
        if reason == 'out_of_order':
            if self._behind_last_ns is None or stamp_ns > self._behind_last_ns:
                self._behind_run += 1
            else:
                self._behind_run = 1
            self._behind_last_ns = stamp_ns
            if self._behind_run >= cfg.resync_samples:
                return SampleVerdict(True, '', stamp_ns, arrival_s, cfg.nominal_dt_s, 0, False,
                                     True, f'{self._behind_run} consecutive samples older '
                                     f'than the last accepted stamp by {-delta_ns * 1e-9:.3f} s:'
                                     ' the stream restarted its clock')
        return SampleVerdict(False, reason, stamp_ns, arrival_s, 0.0, 0, False, False,
                             f'expected a stamp newer than {self.last_stamp_ns} ns, got '
                             f'{stamp_ns} ns')

    def commit(self, verdict: SampleVerdict) -> None:
        """Record an accepted sample (counts missed samples, gaps and re-synchronisations)."""
        if not verdict.accepted:
            return
        self.last_stamp_ns = verdict.stamp_ns
        self.last_arrival_s = verdict.arrival_s
        self._behind_run = 0
        self._behind_last_ns = None
        self.accepted += 1
        self.missed += verdict.missed
        self.gaps += int(verdict.gap)
        self.resyncs += int(verdict.resync)
        self.last_dt_s = verdict.dt_s


def check_effort(tau_nm: Array, effort_limit_nm: Array, factor: float) -> str:
    """Return ``''`` when every ``|tau_i| <= factor * limit_i``, else an "expected X, got Y".

    Args:
        tau_nm: Joint efforts (n,), N m.
        effort_limit_nm: The model's effort limits (n,), N m (0 or Inf: no limit).
        factor: Margin factor (>= 1).

    Returns:
        The reason for rejecting the sample, or ``''``.
    """
    for i, (tau, limit) in enumerate(zip(tau_nm.tolist(), effort_limit_nm.tolist())):
        if limit > 0.0 and math.isfinite(limit) and abs(tau) > factor * limit:
            return (f'expected |effort[{i}]| <= {factor:g} x {limit:g} N m (URDF effort limit),'
                    f' got {tau:.6g} N m')
    return ''
