"""Validation and timing of ``sensor_msgs/JointState`` input (observer and controller).

:class:`JointStateFilter` picks the model's joints by name (any order; joints the model does
not have, such as a gripper's fingers published by ros2_control's joint_state_broadcaster,
are ignored) and judges the message:

- ``wrong_count`` / ``wrong_names`` / ``missing_joint``: the names, positions, velocities or
  efforts do not fit, names repeat, or one of the model's joints is missing (its names in
  the error);
- ``non_finite``: NaN or Inf anywhere;
- ``duplicate`` / ``out_of_order`` / ``future_stamp``: from the stamps
  (:class:`dobhsmic.core.sample_timing.SampleTimeline`: a stamp not newer than the last
  accepted one; one further ahead than the elapsed wall time justifies is held back as
  ``suspect`` (not counted) until the next sample shows whether the stream moved on or the
  stamp was in the future); a stream that keeps arriving older is re-synchronised
  (``JointSample.timing.resync``);
- ``effort_limit``: an effort beyond the model's effort limit (URDF) times a small factor
  (:func:`dobhsmic.core.sample_timing.check_effort`).

Each drop is counted per reason and logged (throttled per reason) with "expected X, got Y"
(an error; a re-sent sample, :data:`RESEND_REASONS`, at debug level only);
an accepted sample carries its timing (``dt_s`` from the stamps, missed samples, gap).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
import math
import time
from typing import Any

import numpy as np
from numpy.typing import NDArray

from dobhsmic.core.sample_timing import (
    SampleCheckConfig,
    SampleTimeline,
    SampleVerdict,
    check_effort,
)

Array = NDArray[np.float64]
THROTTLE_S = 1.0
REJECT_REASONS = ('wrong_names', 'missing_joint', 'wrong_count', 'non_finite', 'out_of_order',
                  'duplicate', 'future_stamp', 'effort_limit')
RESEND_REASONS = ('duplicate',)
"""Drops that are re-sends, not faults (the same stamp as the last accepted sample, e.g. a
driver's or a DDS start-up re-send): counted, logged at debug level only."""


def stamp_to_ns(stamp: Any) -> int:
    """Return a ``builtin_interfaces/Time`` as integer nanoseconds."""
    return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)


@dataclass(frozen=True)
class JointSample:
    """One accepted joint state in ``joint_names`` order.

    Attributes:
        stamp_ns: Header stamp in nanoseconds.
        q_rad: Positions (n,).
        dq_rad_s: Velocities (n,).
        tau_nm: Efforts (n,).
        timing: How the stamp relates to the previous accepted sample (None: not judged).
    """

    stamp_ns: int
    q_rad: Array
    dq_rad_s: Array
    tau_nm: Array
    timing: SampleVerdict | None = None


@dataclass
class RejectCounter:
    """Counts of dropped messages by reason."""

    counts: dict[str, int] = field(default_factory=lambda: {r: 0 for r in REJECT_REASONS})

    def add(self, reason: str) -> None:
        """Count one drop for ``reason``."""
        self.counts[reason] = self.counts.get(reason, 0) + 1

    @property
    def total(self) -> int:
        """Number of dropped messages."""
        return sum(self.counts.values())


class JointStateFilter:
    """Validates ``sensor_msgs/JointState`` messages (module docstring).

    Args:
        joint_names: The expected joint names in the order the core uses.
        logger: An rclpy logger (throttled errors), or None to stay silent.
        require_velocity: Reject messages without velocities.
        require_effort: Reject messages without efforts.
        checks: Stamp and effort thresholds (defaults if None).
        effort_limit_nm: The model's effort limits (None: efforts are not checked).
        clock: Wall-clock source of the arrival times, s.
    """

    def __init__(self, joint_names: Sequence[str], logger: Any = None, *,
                 require_velocity: bool = True, require_effort: bool = True,
                 checks: SampleCheckConfig | None = None,
                 effort_limit_nm: Array | None = None,
                 clock: Callable[[], float] = time.monotonic) -> None:
        self.joint_names = tuple(joint_names)
        self._logger = logger
        self._require_velocity = require_velocity
        self._require_effort = require_effort
        self.checks = checks or SampleCheckConfig()
        self.timeline = SampleTimeline(self.checks)
        self._effort_limit = (None if effort_limit_nm is None
                              else np.asarray(effort_limit_nm, dtype=float))
        self._clock = clock
        self._index_cache: dict[tuple[str, ...], NDArray[np.intp] | None] = {}
        self.rejected = RejectCounter()
        self.accepted = 0
        self._detail = ''
        self._logged: dict[str, float] = {}  # reason -> wall time of its last log line

    @property
    def last_stamp_ns(self) -> int | None:
        """Stamp of the last accepted sample."""
        return self.timeline.last_stamp_ns

    def reset(self) -> None:
        """Forget the last stamp (accept any stamp next)."""
        self.timeline.reset()

    def _index(self, names: tuple[str, ...]) -> NDArray[np.intp] | None:
        if names not in self._index_cache:
            idx: NDArray[np.intp] | None = None
            if len(set(names)) == len(names) and set(self.joint_names) <= set(names):
                idx = np.array([names.index(n) for n in self.joint_names], dtype=np.intp)
            self._index_cache[names] = idx
        return self._index_cache[names]

    def classify(self, msg: Any) -> tuple[JointSample | None, str]:
        """Validate ``msg``; return ``(sample, '')`` or ``(None, reason)`` (not counted)."""
        n = len(self.joint_names)
        names = tuple(msg.name)
        position, velocity, effort = msg.position, msg.velocity, msg.effort
        m = len(names)
        n_vel, n_eff = len(velocity), len(effort)
        self._detail = ''
        if len(position) != m or (self._require_velocity and n_vel != m) or (
                self._require_effort and n_eff != m):
            return None, 'wrong_count'
        if names == self.joint_names:
            idx = None  # already in joint_names order: no reindexing
        else:
            idx = self._index(names)
            if idx is None:
                return None, ('wrong_names' if len(set(names)) != m else 'missing_joint')
            if m != n:   # extra joints: pick the model's, check only those
                position = [position[i] for i in idx]
                velocity = [velocity[i] for i in idx] if n_vel == m else velocity
                effort = [effort[i] for i in idx] if n_eff == m else effort
                n_vel, n_eff = len(velocity), len(effort)
                idx = None
        # One sum per vector: finite iff every element is finite (NaN and +-Inf propagate);
        # only a sum that overflows or is non-finite needs the element-wise check.
        has_vel, has_eff = n_vel == n, n_eff == n
        total = sum(position) + (sum(velocity) if has_vel else 0.0) + (
            sum(effort) if has_eff else 0.0)
        if not math.isfinite(total) and not (
                all(map(math.isfinite, position))
                and (not has_vel or all(map(math.isfinite, velocity)))
                and (not has_eff or all(map(math.isfinite, effort)))):
            return None, 'non_finite'
        verdict = self.timeline.classify(stamp_to_ns(msg.header.stamp), self._clock())
        if verdict.future:  # the previous (suspect) sample was stamped in the future
            self._count('future_stamp', verdict.future_detail)
        if not verdict.accepted:
            self._detail = verdict.detail
            return None, verdict.reason
        if idx is None:
            q = np.array(position, dtype=np.float64)
            dq = np.array(velocity, dtype=np.float64) if has_vel else np.zeros(n)
            tau = np.array(effort, dtype=np.float64) if has_eff else np.zeros(n)
        else:
            q = np.asarray(position, dtype=np.float64)[idx]
            dq = np.asarray(velocity, dtype=np.float64)[idx] if has_vel else np.zeros(n)
            tau = np.asarray(effort, dtype=np.float64)[idx] if has_eff else np.zeros(n)
        if has_eff and self._effort_limit is not None:
            why = check_effort(tau, self._effort_limit, self.checks.effort_limit_factor)
            if why:
                self._detail = why
                return None, 'effort_limit'
        return JointSample(verdict.stamp_ns, q, dq, tau, verdict), ''

    def commit(self, sample: JointSample) -> JointSample:
        """Count a sample :meth:`classify` accepted and remember its stamp; return it."""
        if sample.timing is not None:
            self.timeline.commit(sample.timing)
        self.accepted += 1
        return sample

    def reject(self, msg: Any, reason: str) -> None:
        """Count and log (throttled) a drop that :meth:`classify` reported as ``reason``.

        A ``suspect`` sample is neither counted nor logged: the next sample decides.
        """
        if reason != 'suspect':
            self._count(reason, self._describe(msg, reason))

    def _count(self, reason: str, detail: str) -> None:
        """Count a drop; log it, at most once per ``THROTTLE_S`` for each reason."""
        self.rejected.add(reason)
        if self._logger is None:
            return
        now = self._clock()
        if now - self._logged.get(reason, -math.inf) < THROTTLE_S:
            return
        self._logged[reason] = now
        text = (f'dropped joint state ({reason}): {detail}; '
                f'{self.rejected.counts[reason]} dropped for this reason so far')
        if reason in RESEND_REASONS:
            self._logger.debug(text)
        else:
            self._logger.error(text)

    def accept(self, msg: Any) -> JointSample | None:
        """Validate ``msg`` and return the sample, or None (the drop is counted and logged)."""
        sample, reason = self.classify(msg)
        if sample is None:
            self.reject(msg, reason)
            return None
        return self.commit(sample)

    def _describe(self, msg: Any, reason: str) -> str:
        if reason == 'wrong_count':
            return (f'expected {len(self.joint_names)} names/positions/velocities/efforts, '
                    f'got {len(msg.name)}/{len(msg.position)}/{len(msg.velocity)}/'
                    f'{len(msg.effort)}')
        if reason == 'wrong_names':
            return f'expected distinct joint names, got {list(msg.name)}'
        if reason == 'missing_joint':
            missing = [j for j in self.joint_names if j not in set(msg.name)]
            return (f'expected joints {list(self.joint_names)} (any order, extras ignored), '
                    f'got {list(msg.name)}: missing {missing}')
        if reason == 'non_finite':
            return 'expected finite position/velocity/effort, got NaN or Inf'
        return self._detail or (f'expected a stamp newer than {self.last_stamp_ns} ns, got '
                                f'{stamp_to_ns(msg.header.stamp)} ns')
