"""Shared helpers of the dobhsmic nodes (the servo bridge uses them too).

- :class:`JointStateFilter`: maps a ``sensor_msgs/JointState`` to the order of the
  ``joint_names`` parameter (never message order) and drops messages with wrong names or
  count, NaN/Inf, or a stamp not newer than the last accepted one, counting each reason and
  logging a throttled error.
- :func:`run_node` (from :mod:`dobhsmic.nodes.process`): the Jazzy ``main()`` pattern.

Parameters are declared from the node schemas (:mod:`dobhsmic.nodes.parameters`,
:mod:`dobhsmic.nodes.parameter_table`).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
import math
from typing import Any

import numpy as np
from numpy.typing import NDArray

try:  # re-exported (they moved to dobhsmic.nodes.process); rclpy is optional here
    from dobhsmic.nodes.process import (
        flush_publishers as flush_publishers,
        make_executor as make_executor,
        run_node as run_node,
    )
except ImportError:  # pragma: no cover - exercised only without ROS
    pass

Array = NDArray[np.float64]

THROTTLE_S = 1.0


# --------------------------------------------------------------------------- joint states


def stamp_to_ns(stamp: Any) -> int:
    """Return a ``builtin_interfaces/Time`` as integer nanoseconds."""
    return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)


def ns_to_stamp(t_ns: int, stamp: Any) -> Any:
    """Write integer nanoseconds into a ``builtin_interfaces/Time`` and return it."""
    stamp.sec, stamp.nanosec = divmod(int(t_ns), 1_000_000_000)
    return stamp


def seconds_to_ns(t_s: float) -> int:
    """Round seconds to integer nanoseconds (sim time is a whole number of ns per cycle)."""
    return int(round(t_s * 1e9))


@dataclass(frozen=True)
class JointSample:
    """One accepted joint state in ``joint_names`` order.

    Attributes:
        stamp_ns: Header stamp in nanoseconds.
        q_rad: Positions (6,).
        dq_rad_s: Velocities (6,).
        tau_nm: Efforts (6,).
    """

    stamp_ns: int
    q_rad: Array
    dq_rad_s: Array
    tau_nm: Array


REJECT_REASONS = ('wrong_names', 'missing_joint', 'wrong_count', 'non_finite', 'out_of_order',
                  'duplicate')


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
    """Validates ``sensor_msgs/JointState`` messages and picks the model's joints by name.

    Any order; joints the model does not have (a gripper's fingers, as ros2_control's
    ``joint_state_broadcaster`` publishes them) are ignored; a message without one of the
    model's joints is dropped as ``missing_joint`` with the missing names in the (throttled)
    error, and the nodes hold as for any dropped input.

    Args:
        joint_names: The expected joint names in the order the core uses.
        logger: An rclpy logger (throttled errors), or None to stay silent.
        require_velocity: Reject messages without velocities.
        require_effort: Reject messages without efforts.
    """

    def __init__(self, joint_names: Sequence[str], logger: Any = None, *,
                 require_velocity: bool = True, require_effort: bool = True) -> None:
        self.joint_names = tuple(joint_names)
        self._logger = logger
        self._require_velocity = require_velocity
        self._require_effort = require_effort
        self._index_cache: dict[tuple[str, ...], NDArray[np.intp] | None] = {}
        self.last_stamp_ns: int | None = None
        self.rejected = RejectCounter()
        self.accepted = 0

    def reset(self) -> None:
        """Forget the last stamp (accept any stamp next)."""
        self.last_stamp_ns = None

    def _index(self, names: tuple[str, ...]) -> NDArray[np.intp] | None:
        if names not in self._index_cache:
            idx: NDArray[np.intp] | None = None
            if len(set(names)) == len(names) and set(self.joint_names) <= set(names):
                idx = np.array([names.index(n) for n in self.joint_names], dtype=np.intp)
            self._index_cache[names] = idx
        return self._index_cache[names]

    def _reject(self, reason: str, detail: str) -> None:
        self.rejected.add(reason)
        if self._logger is not None:
            self._logger.error(
                f'dropped joint state ({reason}): {detail}; '
                f'{self.rejected.counts[reason]} dropped for this reason so far',
                throttle_duration_sec=THROTTLE_S)

    def classify(self, msg: Any) -> tuple[JointSample | None, str]:
        """Validate ``msg``; return ``(sample, '')`` or ``(None, reason)`` (not counted).

        A message whose stamp equals the last accepted one gives reason ``duplicate``; an
        older one ``out_of_order``.
        """
        n = len(self.joint_names)
        names = tuple(msg.name)
        position, velocity, effort = msg.position, msg.velocity, msg.effort
        m = len(names)
        n_vel, n_eff = len(velocity), len(effort)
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
        stamp = msg.header.stamp
        stamp_ns = int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)
        last = self.last_stamp_ns
        if last is not None:
            if stamp_ns == last:
                return None, 'duplicate'
            if stamp_ns < last:
                return None, 'out_of_order'
        if idx is None:
            q = np.array(position, dtype=np.float64)
            dq = np.array(velocity, dtype=np.float64) if has_vel else np.zeros(n)
            tau = np.array(effort, dtype=np.float64) if has_eff else np.zeros(n)
        else:
            q = np.asarray(position, dtype=np.float64)[idx]
            dq = np.asarray(velocity, dtype=np.float64)[idx] if has_vel else np.zeros(n)
            tau = np.asarray(effort, dtype=np.float64)[idx] if has_eff else np.zeros(n)
        return JointSample(stamp_ns, q, dq, tau), ''

    def commit(self, sample: JointSample) -> JointSample:
        """Count a sample :meth:`classify` accepted and remember its stamp; return it."""
        self.last_stamp_ns = sample.stamp_ns
        self.accepted += 1
        return sample

    def reject(self, msg: Any, reason: str) -> None:
        """Count and log (throttled) a drop that :meth:`classify` reported as ``reason``."""
        self._reject(reason, self._detail(msg, reason))

    def accept(self, msg: Any) -> JointSample | None:
        """Validate ``msg`` and return the sample, or None (the drop is counted and logged)."""
        sample, reason = self.classify(msg)
        if sample is None:
            self.reject(msg, reason)
            return None
        return self.commit(sample)

    def _detail(self, msg: Any, reason: str) -> str:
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
        return (f'expected a stamp newer than {self.last_stamp_ns} ns, got '
                f'{stamp_to_ns(msg.header.stamp)} ns')


def wrench_from_msg(msg: Any) -> Array:
    """Return a ``geometry_msgs/WrenchStamped`` as ``[fx, fy, fz, mx, my, mz]``."""
    w = msg.wrench
    f, m = w.force, w.torque
    return np.array((f.x, f.y, f.z, m.x, m.y, m.z), dtype=np.float64)


def wrench_to_msg(wrench: Array | Sequence[float], msg: Any) -> Any:
    """Write ``[fx, fy, fz, mx, my, mz]`` into a ``geometry_msgs/WrenchStamped``."""
    w = (wrench.tolist() if isinstance(wrench, np.ndarray) and wrench.dtype == np.float64
         else [float(v) for v in wrench])
    f, m = msg.wrench.force, msg.wrench.torque
    f.x, f.y, f.z, m.x, m.y, m.z = w
    return msg
