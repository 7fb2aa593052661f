"""A reference that paths from topics start, replace and stop at run time.

:class:`PathReference` is the controller's trajectory (it satisfies
:class:`dobhsmic.core.trajectory.Trajectory`): ``sample(tau)`` at the pipeline's reference
time ``tau`` (which does not advance while the controller holds, issue 10). It plays one
path at a time, anchored in reference time:

* **start / replace** (:meth:`PathReference.start`): a validated path (a ``nav_msgs/Path``
  as :class:`dobhsmic.core.timed_path.TimedPath`, or the parameter-defined line) takes over
  at reference time ``tau0 = tau_now + delay_s`` (``delay_s`` > 0: a path stamped to start
  later holds its first pose until then); before its start and after its end it rests at
  its first / last pose; the take-over is bumpless: over ``blend_s`` from ``tau_now`` the
  reference blends from the one it replaces, pose and velocity continuous
  (:class:`dobhsmic.core.path_blend.ReferenceBlend`);
* **stream** (:meth:`PathReference.stream`): ``geometry_msgs/PoseStamped`` setpoints; the
  first starts a linear path from the current reference pose that reaches each setpoint at
  its stamp (node clock, mapped to reference time at the stream's start; blended in like a
  start), later ones extend it; when the stream runs dry the reference rests at the last
  setpoint;
* **stop** (:meth:`PathReference.stop`): the running path decelerates along itself to rest
  over ``stop_s`` (the path time advances at a rate falling linearly from 1 to 0:
  ``sigma(u) = u - u^2 / (2 stop_s)``; pose and velocity continuous), then rests there.

Since a hold freezes ``tau``, a path resumes where it was after a hold (a stream falls
behind its stamps by the hold's length); a path started during a hold blends from the
reference the hold froze, so the pipeline's resume (continue or re-engage) sees no step.
Validation (frame, time, start offset, speed, workspace, reachability) is
:mod:`dobhsmic.core.path_validation`'s; this module only plays what was accepted.
"""

from __future__ import annotations

from dataclasses import dataclass
import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from dobhsmic.core.errors import InputError, as_float, require
from dobhsmic.core.path_blend import BLEND_S, ReferenceBlend
from dobhsmic.core.reference_clock import scale_reference
from dobhsmic.core.timed_path import TimedPath
from dobhsmic.core.trajectory import CartesianReference, Trajectory

Array = NDArray[np.float64]
STOP_S = 0.5
"""Default deceleration time of a stop, s."""


@dataclass
class _Playing:
    """The path being played: its trajectory, reference-time origin, stop (if any)."""

    path: Trajectory
    tau0_s: float
    label: str
    stop_at_s: float | None = None      # path time at which the stop began
    stream_t0_s: float | None = None    # node time of a stream's origin (path time 0)


class PathReference:
    """One path at a time in reference time (module docstring)."""

    def __init__(self, initial: Trajectory, *, stop_s: float = STOP_S,
                 blend_s: float = BLEND_S, label: str = 'parameter line') -> None:
        """Play ``initial`` from reference time 0.

        Args:
            initial: The first path (e.g. the parameter line, or a rest at the start pose).
            stop_s: Deceleration time of :meth:`stop`, s.
            blend_s: Length of the blend into a path that takes over, s.
            label: What ``initial`` is (for :meth:`describe`).
        """
        self.stop_s = as_float('stop_s', stop_s, positive=True)
        self.blend_s = as_float('blend_s', blend_s, positive=True)
        self._playing = _Playing(initial, 0.0, label)
        self._blend: ReferenceBlend | None = None
        self.generation = 0

    # ------------------------------------------------------------------ Trajectory

    @property
    def duration_s(self) -> float:
        """Reference time at which the current path is at rest at its end, s."""
        p = self._playing
        if p.stop_at_s is not None:
            return p.tau0_s + p.stop_at_s + self.stop_s
        return p.tau0_s + float(p.path.duration_s)

    def sample(self, t_s: float) -> CartesianReference:
        """The reference at reference time ``t_s`` (module docstring)."""
        ref = self._path_sample(float(t_s))
        blend = self._blend
        return ref if blend is None else blend.apply(ref, float(t_s))

    def _path_sample(self, t_s: float) -> CartesianReference:
        p = self._playing
        u = float(t_s) - p.tau0_s
        if p.stop_at_s is None or u <= p.stop_at_s:
            return p.path.sample(u)
        du = min(u - p.stop_at_s, self.stop_s)
        rate = 1.0 - du / self.stop_s
        sigma = p.stop_at_s + du - du * du / (2.0 * self.stop_s)
        rate_dot = -1.0 / self.stop_s if du < self.stop_s else 0.0
        return scale_reference(p.path.sample(sigma), rate, rate_dot)

    # ------------------------------------------------------------------ commands

    def start(self, path: Trajectory, tau_now_s: float, *, delay_s: float = 0.0,
              label: str = 'path') -> None:
        """Play ``path`` from ``tau_now_s + delay_s`` on (replaces what was playing)."""
        require(delay_s >= 0.0 and math.isfinite(delay_s), InputError,
                f'delay_s: expected a finite value >= 0, got {delay_s}')
        self._take_over(_Playing(path, float(tau_now_s) + float(delay_s), label), tau_now_s)

    def _take_over(self, playing: _Playing, tau_now_s: float) -> None:
        """Play ``playing`` from now on, blended in from the current reference."""
        old = self.sample(tau_now_s)
        self._playing = playing
        self._blend = None
        self._blend = ReferenceBlend.between(old, self._path_sample(float(tau_now_s)),
                                             float(tau_now_s), self.blend_s)
        self.generation += 1

    def stop(self, tau_now_s: float) -> bool:
        """Decelerate the running path to rest; False when it is at rest already."""
        p = self._playing
        u = float(tau_now_s) - p.tau0_s
        if p.stop_at_s is not None or u >= float(p.path.duration_s) or u <= 0.0:
            p.stop_at_s = p.stop_at_s if p.stop_at_s is not None else max(u, 0.0)
            return False
        p.stop_at_s = u
        self.generation += 1
        return True

    def stream(self, stamp_s: float, pose: ArrayLike, tau_now_s: float, t_now_s: float,
               current_pose: ArrayLike | None = None) -> TimedPath:
        """Add a streamed setpoint (node-clock stamp); the first one starts the stream.

        Args:
            stamp_s: When the reference is to reach ``pose`` (node clock), s.
            pose: ``base_T_tool0`` (4, 4).
            tau_now_s: The reference time now, s.
            t_now_s: The node time now, s.
            current_pose: The current reference pose (default: sampled at ``tau_now_s``).

        Returns:
            The stream's path (for the caller's checks).

        Raises:
            InputError: A stamp not after the last setpoint (or not after now for the first).
        """
        p = self._playing
        path = p.path
        if p.stream_t0_s is not None and isinstance(path, TimedPath) and p.stop_at_s is None:
            path.extend(float(stamp_s) - p.stream_t0_s + path.t0_s, pose)
            return path
        here = (np.asarray(current_pose, dtype=np.float64) if current_pose is not None
                else self.sample(tau_now_s).pose)
        require(math.isfinite(stamp_s) and stamp_s > t_now_s, InputError,
                f'stamp: expected a time after now ({t_now_s:.6f} s), got {stamp_s:.6f} s')
        path = TimedPath([0.0, float(stamp_s) - float(t_now_s)], [here, pose],
                         interpolation='linear')
        self._take_over(_Playing(path, float(tau_now_s), 'setpoint stream',
                                 stream_t0_s=float(t_now_s)), tau_now_s)
        return path

    # ------------------------------------------------------------------ state

    def stream_end(self) -> tuple[float, Array] | None:
        """``(stamp_s, pose)`` of the last setpoint while a stream plays (else None)."""
        p = self._playing
        if p.stream_t0_s is None or p.stop_at_s is not None or not isinstance(p.path, TimedPath):
            return None
        path = p.path
        return p.stream_t0_s + float(path.times_s[-1]), path.poses[-1].copy()

    @property
    def label(self) -> str:
        """What is playing."""
        return self._playing.label

    def describe(self, tau_now_s: float) -> str:
        """One line: what plays, where in it, and whether it moves."""
        p = self._playing
        u = float(tau_now_s) - p.tau0_s
        total = float(p.path.duration_s)
        if p.stop_at_s is not None:
            return (f'{p.label}: stopped at {p.stop_at_s:.3f} s of {total:.3f} s'
                    f'{" (decelerating)" if u < p.stop_at_s + self.stop_s else ""}')
        if u < 0.0:
            return f'{p.label}: starts in {-u:.3f} s ({total:.3f} s long)'
        if u >= total:
            return f'{p.label}: at its end ({total:.3f} s)'
        return f'{p.label}: {u:.3f} s of {total:.3f} s'

    def moving(self, tau_now_s: float) -> bool:
        """True while the reference moves (inside the path, not past a stop's end)."""
        p = self._playing
        u = float(tau_now_s) - p.tau0_s
        end = p.stop_at_s + self.stop_s if p.stop_at_s is not None else float(p.path.duration_s)
        return 0.0 <= u < end
