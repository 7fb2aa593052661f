"""Plausibility of the wrench estimate the force loop runs on: limit, jumps, restarts.

:class:`ForceMonitor` judges the estimated tool0 fz of every cycle (also while the pipeline
holds, so that it always compares consecutive estimates):

- ``limit``: ``|fz| > force_limit_n``: the pipeline latches its back-off;
- ``jump``: the estimate moved by more than ``max_step_n`` per nominal sample
  (``max_step_n * max(1, dt / nominal_dt)`` over ``dt``). A disturbance observer is a
  first-order filter (``dr/dt = K_I (tau_ext - r)``, ``K_I`` <= 10 1/s here), so its estimate
  cannot move 25 N in a millisecond unless the input is corrupt (an absurd effort, a
  spoofed message); the loop holds, and resumes only once the estimate has moved less than
  that for ``jump_settle_s``;
- ``settling``: the wrench source restarted (:meth:`ForceMonitor.source_restarted`: its
  stream had a gap, e.g. a restarted observer starts again from ``r = 0``) less than
  ``source_settle_s`` ago, or a jump less than ``jump_settle_s`` ago;
- ``ok`` otherwise.
"""

from __future__ import annotations

from enum import StrEnum
import math
from typing import NamedTuple

from dobhsmic.core.errors import as_float


class ForceStatus(StrEnum):
    """Verdict of :meth:`ForceMonitor.check`."""

    OK = 'ok'
    LIMIT = 'limit'
    JUMP = 'jump'
    SETTLING = 'settling'


class ForceVerdict(NamedTuple):
    """Status and figures of one check.

    Attributes:
        status: The verdict.
        cause: ``'estimate_jump'`` or ``'wrench_restart'`` while settling, else ``''``.
        detail: Figures for a log line.
    """

    status: ForceStatus
    cause: str
    detail: str


_OK = ForceVerdict(ForceStatus.OK, '', '')


class ForceMonitor:
    """Judges the estimated fz of each cycle (module docstring).

    Args:
        force_limit_n: ``|fz|`` above this is ``limit`` (> 0), N.
        max_step_n: Largest plausible change per nominal sample (> 0), N.
        nominal_dt_s: Nominal sample period (> 0), s.
        jump_settle_s: Quiet time required after a jump (>= 0), s.
        source_settle_s: Time required after a restart of the wrench source (>= 0), s.
    """

    def __init__(self, force_limit_n: float, max_step_n: float, nominal_dt_s: float,
                 jump_settle_s: float, source_settle_s: float) -> None:
        self.force_limit_n = as_float('force_limit_n', force_limit_n, positive=True)
        self.max_step_n = as_float('max_step_n', max_step_n, positive=True)
        self.nominal_dt_s = as_float('nominal_dt_s', nominal_dt_s, positive=True)
        self.jump_settle_s = as_float('jump_settle_s', jump_settle_s, non_negative=True)
        self.source_settle_s = as_float('source_settle_s', source_settle_s,
                                        non_negative=True)
        self.jumps = 0
        self.restarts = 0
        self.reset()

    def reset(self) -> None:
        """Forget the previous estimate and any settling."""
        self._last: float | None = None
        self._settle_until = -math.inf
        self._cause = ''

    def source_restarted(self, t_s: float) -> None:
        """The wrench source restarted at ``t_s``: settle for ``source_settle_s``."""
        self.restarts += 1
        self._last = None
        until = t_s + self.source_settle_s
        if until >= self._settle_until:
            self._settle_until, self._cause = until, 'wrench_restart'

    def check(self, t_s: float, fz_n: float, dt_s: float) -> ForceVerdict:
        """Judge the estimate ``fz_n`` of the sample at ``t_s`` (``dt_s`` after the last)."""
        last, self._last = self._last, fz_n
        if abs(fz_n) > self.force_limit_n:
            return ForceVerdict(ForceStatus.LIMIT, '',
                                f'|fz| {abs(fz_n):.1f} N > force_limit_n '
                                f'{self.force_limit_n:g} N')
        if last is not None:
            allowed = self.max_step_n * max(1.0, dt_s / self.nominal_dt_s)
            step = abs(fz_n - last)
            if step > allowed:
                self.jumps += 1
                until = t_s + self.jump_settle_s
                if until >= self._settle_until:
                    self._settle_until, self._cause = until, 'estimate_jump'
                return ForceVerdict(ForceStatus.JUMP, 'estimate_jump',
                                    f'fz moved {fz_n - last:+.1f} N in {dt_s * 1e3:.1f} ms '
                                    f'(expected at most {allowed:.1f} N): {last:.1f} -> '
                                    f'{fz_n:.1f} N')
        if t_s < self._settle_until:
            return ForceVerdict(ForceStatus.SETTLING, self._cause,
                                f'{self._settle_until - t_s:.2f} s to go')
        return _OK
