"""Run-time path requests: checked, then started, streamed or stopped in the control cycle.

The controller node turns its topics into requests (times already in sample time, seconds
since ``motion_start_s`` in the joint-state clock) and calls :meth:`PathRequests.cycle`
once per control cycle, before the pipeline's step, with the reference time ``tau_now`` at
which this cycle will sample the reference. Every request ends in one
:class:`PathVerdict` (accepted, rejected with the failed check's "expected X, got Y", or
stopped) that the node logs and publishes.

* **path** (``nav_msgs/Path``): rejected when its first stamp was already older than
  ``max_lateness_s`` on arrival; checked (:func:`dobhsmic.core.path_validation.validate_path`:
  frame, time, start against the current reference, speed, workspace; then reachability,
  :class:`~dobhsmic.core.path_validation.ReachCheck`, all at once with ``spread = False``
  (lockstep) or ``reach_checks_per_cycle`` samples per cycle); then started at its first
  stamp (``delay = t_first - t_now``; a path whose check outlasted its first stamp starts
  at once, its stamps shifted), replacing whatever played
  (:meth:`dobhsmic.core.path_reference.PathReference.start`, blended in).
* **setpoint** (``geometry_msgs/PoseStamped``): the leg from the last setpoint (or from the
  current reference for the first) to it is checked like a two-pose path (frame, speed,
  workspace, IK at its end); its stamp must be after the current sample and the last
  setpoint.
* **stop**: handled first in its cycle: drops the path being checked and the requests
  before it, then decelerates the playing path to rest (:meth:`PathReference.stop`).

Requests are handled in arrival order; all queued setpoints are handled in one cycle, a
path (and what came after it) waits while its reachability check is spread over cycles.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass, field
from typing import Literal

import numpy as np
from numpy.typing import NDArray

from dobhsmic.core.errors import InputError
from dobhsmic.core.path_reference import PathReference
from dobhsmic.core.path_settings import PathInputSettings
from dobhsmic.core.path_validation import (
    IKLike,
    PathLimits,
    PathRejectedError,
    ReachCheck,
    validate_path,
)
from dobhsmic.core.timed_path import TimedPath

Array = NDArray[np.float64]
Severity = Literal['info', 'warning', 'error']


@dataclass(frozen=True)
class PathVerdict:
    """What became of a request.

    Attributes:
        source: ``path``, ``setpoint`` or ``stop``.
        accepted: The request took effect.
        text: One line with the figures (a rejection names the failed check).
        quiet: A setpoint that extends a running stream (counted, not worth a log line).
    """

    source: str
    accepted: bool
    text: str
    quiet: bool = False

    @property
    def severity(self) -> Severity:
        """``error`` for a rejection, else ``info``."""
        return 'info' if self.accepted else 'error'


@dataclass
class _Request:
    source: str
    frame: str = ''
    times_s: list[float] = field(default_factory=list)
    poses: list[Array] = field(default_factory=list)
    received_t_s: float = 0.0


@dataclass
class _Checking:
    request: _Request
    path: TimedPath
    reach: ReachCheck | None


class PathRequests:
    """Queue and handle path requests (module docstring).

    Args:
        settings: Limits and playing settings.
        base_frame: The resolved required frame.
        spread: Spread reachability checks over cycles (real time) instead of running them
            in the receiving cycle (lockstep).
    """

    def __init__(self, settings: PathInputSettings, base_frame: str, *,
                 spread: bool = False) -> None:
        self.spread = spread
        self.base_frame = base_frame
        self.configure(settings)
        self._queue: deque[_Request] = deque()
        self._checking: _Checking | None = None
        self.accepted = 0
        self.rejected = 0

    def configure(self, settings: PathInputSettings) -> None:
        """New limits for the requests handled from now on."""
        self.settings = settings
        self.limits: PathLimits = settings.limits(self.base_frame)

    # ------------------------------------------------------------------ requests

    def submit_path(self, frame: str, times_s: list[float], poses: list[Array],
                    received_t_s: float) -> None:
        """Queue a path (stamps in sample time, s; ``received_t_s``: sample time at arrival)."""
        self._queue.append(_Request('path', frame, list(times_s), list(poses), received_t_s))

    def submit_setpoint(self, frame: str, time_s: float, pose: Array,
                        received_t_s: float) -> None:
        """Queue a streamed setpoint (its stamp in sample time, s)."""
        self._queue.append(_Request('setpoint', frame, [time_s], [pose], received_t_s))

    def submit_stop(self) -> None:
        """Queue a stop (module docstring: it pre-empts the requests before it)."""
        self._queue.append(_Request('stop'))

    def reject(self, source: str, why: str) -> PathVerdict:
        """A request rejected before it was queued (e.g. an unreadable message)."""
        self.rejected += 1
        return PathVerdict(source, False, f'{source} rejected: {why}')

    @property
    def pending(self) -> int:
        """Requests not handled yet (a path being checked included)."""
        return len(self._queue) + (self._checking is not None)

    # ------------------------------------------------------------------ the cycle

    def cycle(self, reference: PathReference, tau_now_s: float, t_now_s: float,
              q_now: Array, ik: IKLike) -> list[PathVerdict]:
        """Handle what can be handled this cycle; the verdicts, in order."""
        verdicts: list[PathVerdict] = []
        stops = [i for i, r in enumerate(self._queue) if r.source == 'stop']
        if stops:   # a stop pre-empts what came before it (a check in progress included)
            dropped = stops[-1] + (self._checking is not None)
            for _ in range(stops[-1] + 1):
                self._queue.popleft()
            self._checking = None
            verdicts.append(self._stop(reference, tau_now_s, dropped))
        while True:
            if self._checking is not None:
                verdict = self._continue_check(reference, tau_now_s, t_now_s)
                if verdict is None:
                    return verdicts          # still checking: later requests wait
                verdicts.append(verdict)
                continue
            if not self._queue:
                return verdicts
            request = self._queue.popleft()
            if request.source == 'setpoint':
                verdicts.append(self._setpoint(request, reference, tau_now_s, t_now_s,
                                               q_now, ik))
            else:
                verdict = self._begin_check(request, reference, tau_now_s, q_now, ik)
                if verdict is not None:
                    verdicts.append(verdict)

    def _count(self, verdict: PathVerdict) -> PathVerdict:
        if verdict.accepted:
            self.accepted += 1
        else:
            self.rejected += 1
        return verdict

    def _stop(self, reference: PathReference, tau_now_s: float, dropped: int) -> PathVerdict:
        moving = reference.stop(tau_now_s)
        text = (f'stop: {reference.label} decelerating to rest over {reference.stop_s:g} s'
                if moving else f'stop: {reference.label} at rest')
        return self._count(PathVerdict('stop', True, text + (
            f' ({dropped} request(s) before it dropped)' if dropped else '')))

    def _begin_check(self, request: _Request, reference: PathReference, tau_now_s: float,
                     q_now: Array, ik: IKLike) -> PathVerdict | None:
        late = request.received_t_s - request.times_s[0] if request.times_s else 0.0
        if late > self.settings.max_lateness_s:
            return self._count(PathVerdict('path', False, (
                f'path rejected: time: expected the first stamp at most '
                f'{self.settings.max_lateness_s * 1e3:.0f} ms before its arrival, got '
                f'{late * 1e3:.1f} ms')))
        try:
            path = validate_path(request.frame, request.times_s, request.poses, self.limits,
                                 current_pose=reference.sample(tau_now_s).pose)
        except PathRejectedError as exc:
            return self._count(PathVerdict('path', False, f'path rejected: {exc}'))
        reach = (ReachCheck(path, ik, q_now, self.settings.reach_check_step_s)
                 if self.settings.check_reachable else None)
        self._checking = _Checking(request, path, reach)
        return None

    def _continue_check(self, reference: PathReference, tau_now_s: float,
                        t_now_s: float) -> PathVerdict | None:
        checking = self._checking
        if checking is None:
            return None
        budget = self.settings.reach_checks_per_cycle if self.spread else 0
        if checking.reach is not None:
            try:
                if not checking.reach.advance(budget or None):
                    return None
            except PathRejectedError as exc:
                self._checking = None
                return self._count(PathVerdict('path', False, f'path rejected: {exc}'))
        self._checking = None
        path, t_first = checking.path, checking.request.times_s[0]
        delay = t_first - t_now_s
        reference.start(path, tau_now_s, delay_s=max(delay, 0.0),
                        label=f'nav_msgs/Path ({len(path.times_s)} poses, '
                        f'{path.duration_s:.3f} s)')
        when = (f'starts in {delay:.3f} s' if delay >= 0.0 else
                f'started {-delay * 1e3:.1f} ms after its first stamp (checks)')
        lin, ang = path.peak_speeds()
        return self._count(PathVerdict('path', True, (
            f'path accepted: {len(path.times_s)} poses over {path.duration_s:.3f} s in '
            f'{checking.request.frame!r}, peak {lin * 1e3:.1f} mm/s and {ang:.3f} rad/s, '
            f'{when}')))

    def _setpoint(self, request: _Request, reference: PathReference, tau_now_s: float,
                  t_now_s: float, q_now: Array, ik: IKLike) -> PathVerdict:
        stamp, pose = request.times_s[0], request.poses[0]
        end = reference.stream_end()
        if end is not None:
            start_t, start_pose = end
        else:
            start_t, start_pose = t_now_s, reference.sample(tau_now_s).pose
        if stamp <= t_now_s or stamp <= start_t:
            after = max(t_now_s, start_t)
            return self._count(PathVerdict('setpoint', False, (
                f'setpoint rejected: time: expected a stamp after {after:.6f} s (the current '
                f'sample and the last setpoint), got {stamp:.6f} s')))
        try:
            leg = validate_path(request.frame, [start_t, stamp], [start_pose, pose],
                                self.limits, current_pose=start_pose, interpolation='linear')
            if self.settings.check_reachable:
                ReachCheck(leg, ik, q_now, max(leg.duration_s, 1e-3)).advance()
            reference.stream(stamp, pose, tau_now_s, t_now_s, current_pose=start_pose)
        except (PathRejectedError, InputError) as exc:
            return self._count(PathVerdict('setpoint', False, f'setpoint rejected: {exc}'))
        return self._count(PathVerdict('setpoint', True, (
            f'setpoint accepted: at {stamp:.3f} s, '
            f'{float(np.linalg.norm(pose[:3, 3] - start_pose[:3, 3])) * 1e3:.2f} mm from the '
            f'{"last setpoint" if end is not None else "current reference (stream started)"}'
            ), quiet=end is not None))
