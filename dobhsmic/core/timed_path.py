"""Time-stamped Cartesian paths (``nav_msgs/Path``, a stream of ``geometry_msgs/PoseStamped``).

A received path is a list of poses ``base_T_tool0`` with time stamps. :class:`TimedPath`
turns it into a :class:`dobhsmic.core.trajectory.Trajectory` (``sample(t_s)`` with ``t_s``
measured from the first stamp):

* ``interpolation='cubic'`` (a whole ``nav_msgs/Path``): positions follow a cubic Hermite
  spline through the poses at their stamps, tangents by the non-uniform three-point
  formula ``m_i = (d_{i-1} h_i + d_i h_{i-1}) / (h_{i-1} + h_i)`` (``d`` the leg velocities,
  ``h`` the leg durations) and zero at both ends: the path starts and ends at rest, velocity
  is continuous (C1), acceleration piecewise linear;
* ``interpolation='linear'`` (setpoints streamed one by one, :meth:`TimedPath.extend`): the
  reference moves at constant velocity from each setpoint to the next, reaching each at its
  stamp (acceleration zero, velocity piecewise constant).

Orientations are slerped per leg, ``R(s) = R_i exp(s log3(R_i^T R_{i+1}))`` with the leg's
time fraction ``s``, so the body angular velocity is constant on each leg. The twist and its
derivative are in the desired tool0 frame, as for every trajectory. Before the first stamp
the first pose, after the last stamp the last pose, both at rest.
"""

from __future__ import annotations

from bisect import bisect_right
from collections.abc import Sequence
import math

import numpy as np
from numpy.typing import ArrayLike, NDArray
import pinocchio as pin

from dobhsmic.core.errors import InputError, require
from dobhsmic.core.trajectory import CartesianReference

Array = NDArray[np.float64]
INTERPOLATIONS = ('cubic', 'linear')


def _poses(poses: Sequence[ArrayLike] | ArrayLike) -> Array:
    arr = np.array(poses, dtype=np.float64)
    require(arr.ndim == 3 and arr.shape[1:] == (4, 4) and arr.shape[0] >= 1, InputError,
            f'poses: expected k >= 1 homogeneous 4x4 matrices, got shape {arr.shape}')
    require(bool(np.all(np.isfinite(arr))), InputError, 'poses: expected finite numbers, '
            'got NaN or Inf')
    for i, pose in enumerate(arr):
        r = pose[:3, :3]
        require(bool(np.allclose(r.T @ r, np.eye(3), atol=1e-6)) and np.linalg.det(r) > 0.0,
                InputError, f'poses[{i}]: expected a rotation (R^T R = I, det 1), got {r}')
    return arr


class TimedPath:
    """Poses at time stamps as a trajectory (module docstring).

    Attributes:
        times_s: Stamps relative to the first (k,), strictly increasing, s.
        poses: ``base_T_tool0`` at each stamp (k, 4, 4).
        interpolation: ``'cubic'`` or ``'linear'``.
        duration_s: Last stamp, s.
    """

    def __init__(self, times_s: ArrayLike, poses: Sequence[ArrayLike] | ArrayLike, *,
                 interpolation: str = 'cubic') -> None:
        """Build from stamps (any origin; shifted to start at 0) and poses.

        Raises:
            InputError: Non-increasing or non-finite stamps, bad poses, unknown interpolation.
        """
        require(interpolation in INTERPOLATIONS, InputError,
                f'interpolation: expected one of {list(INTERPOLATIONS)}, got {interpolation!r}')
        times = np.array(times_s, dtype=np.float64).reshape(-1)
        self.poses = _poses(poses)
        require(times.shape[0] == self.poses.shape[0], InputError,
                f'times_s: expected {self.poses.shape[0]} stamps (one per pose), got '
                f'{times.shape[0]}')
        require(bool(np.all(np.isfinite(times))), InputError,
                'times_s: expected finite stamps, got NaN or Inf')
        steps = np.diff(times)
        require(bool(np.all(steps > 0.0)), InputError,
                'times_s: expected strictly increasing stamps, got a step of '
                f'{float(steps.min()) if steps.size else 0.0:.6g} s at index '
                f'{int(np.argmin(steps)) + 1 if steps.size else 0}')
        self.interpolation = interpolation
        self.t0_s = float(times[0])
        self.times_s = times - times[0]
        self._rebuild()

    @property
    def duration_s(self) -> float:
        """Time of the last pose after the first, s."""
        return float(self.times_s[-1])

    def extend(self, time_s: float, pose: ArrayLike) -> None:
        """Append one setpoint (a streamed ``PoseStamped``) with an absolute stamp.

        Args:
            time_s: Stamp in the same clock as the constructor's stamps, after the last one.
            pose: ``base_T_tool0``.

        Raises:
            InputError: A stamp not after the last one, or a bad pose.
        """
        t = float(time_s) - self.t0_s
        last_s = float(self.times_s[-1]) + self.t0_s
        require(math.isfinite(t) and t > float(self.times_s[-1]), InputError,
                f'stamp: expected a time after the last setpoint ({last_s:.6f} s), got '
                f'{float(time_s):.6f} s')
        self.poses = np.concatenate([self.poses, _poses([pose])])
        self.times_s = np.append(self.times_s, t)
        self._rebuild()

    def _rebuild(self) -> None:
        pos = self.poses[:, :3, 3]
        h = np.diff(self.times_s)
        self._h = h
        self._d = np.diff(pos, axis=0) / h[:, None] if h.size else np.zeros((0, 3))
        tangents = np.zeros_like(pos)
        if self.interpolation == 'cubic' and h.size >= 2:
            d = self._d
            tangents[1:-1] = (d[:-1] * h[1:, None] + d[1:] * h[:-1, None]) \
                / (h[:-1, None] + h[1:, None])
        self._m = tangents
        self._rot = [np.asarray(pin.log3(a[:3, :3].T @ b[:3, :3]), dtype=np.float64)
                     for a, b in zip(self.poses[:-1], self.poses[1:])]
        self._times_list: list[float] = self.times_s.tolist()

    def sample(self, t_s: float) -> CartesianReference:
        """The reference ``t_s`` after the first stamp (clamped to the ends, at rest there).

        Raises:
            InputError: On a non-finite time.
        """
        t = float(t_s)
        if not math.isfinite(t):
            raise InputError(f't_s: expected a finite time, got {t_s}')
        k = len(self._times_list)
        if k == 1 or t <= 0.0 or t >= self._times_list[-1]:
            pose = self.poses[0] if (k == 1 or t <= 0.0) else self.poses[-1]
            return CartesianReference(pose.copy(), np.zeros(6), np.zeros(6))
        i = min(bisect_right(self._times_list, t) - 1, k - 2)
        h = float(self._h[i])
        s = (t - self._times_list[i]) / h
        p0, p1 = self.poses[i][:3, 3], self.poses[i + 1][:3, 3]
        if self.interpolation == 'linear':
            p, v, a = p0 + s * (p1 - p0), self._d[i].copy(), np.zeros(3)
        else:
            m0, m1 = self._m[i], self._m[i + 1]
            s2, s3 = s * s, s * s * s
            p = ((2 * s3 - 3 * s2 + 1) * p0 + (s3 - 2 * s2 + s) * h * m0
                 + (-2 * s3 + 3 * s2) * p1 + (s3 - s2) * h * m1)
            v = ((6 * s2 - 6 * s) * p0 + (3 * s2 - 4 * s + 1) * h * m0
                 + (-6 * s2 + 6 * s) * p1 + (3 * s2 - 2 * s) * h * m1) / h
            a = ((12 * s - 6) * p0 + (6 * s - 4) * h * m0 + (-12 * s + 6) * p1
                 + (6 * s - 2) * h * m1) / (h * h)
        rot_vec = self._rot[i]
        r = self.poses[i][:3, :3] @ np.asarray(pin.exp3(s * rot_vec))
        omega = rot_vec / h
        pose = np.eye(4)
        pose[:3, :3] = r
        pose[:3, 3] = p
        v_local = r.T @ v
        twist = np.concatenate([v_local, omega])
        # d/dt (R^T v_w) = R^T a_w - omega_body x (R^T v_w); omega is constant on a leg.
        accel = np.concatenate([r.T @ a - np.cross(omega, v_local), np.zeros(3)])
        return CartesianReference(pose, twist, accel)

    def peak_speeds(self, samples_per_leg: int = 8) -> tuple[float, float]:
        """Largest translational (m/s) and angular (rad/s) speed along the path.

        Samples each leg (the cubic spline's speed peaks inside a leg).
        """
        lin, ang = 0.0, 0.0
        for i in range(len(self._times_list) - 1):
            t0, h = self._times_list[i], float(self._h[i])
            for j in range(samples_per_leg + 1):
                ref = self.sample(t0 + h * j / samples_per_leg)
                lin = max(lin, float(np.linalg.norm(ref.twist_tool0[:3])))
                ang = max(ang, float(np.linalg.norm(ref.twist_tool0[3:])))
        return lin, ang
