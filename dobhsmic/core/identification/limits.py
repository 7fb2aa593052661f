"""Limits every identification motion is planned within, and the check that refuses it.

:class:`MotionLimits` holds the joint-position margin, the fraction of the URDF speed and
effort limits the procedure may use, an acceleration limit and an optional
:class:`WorkspaceBox` for frames of the arm (the tool must stay above the table, inside the
cell). :func:`check_trajectory` evaluates a planned :class:`JointTrajectory` against them on
the nominal model (positions, speeds and accelerations at every sample; frame positions and
the predicted joint torque ``M ddq + C dq + G + tau_f`` every ``check_period_s``) and raises
:class:`PlanningError` naming the first violation: joint, value, limit, time, trajectory.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from dobhsmic.core.dynamics import RobotDynamics
from dobhsmic.core.errors import ConfigError, as_float, as_vector, require
from dobhsmic.core.identification.errors import PlanningError
from dobhsmic.core.identification.trajectory import JointTrajectory

Array = NDArray[np.float64]
FrictionTorque = Callable[[Array], Array]


@dataclass(frozen=True)
class WorkspaceBox:
    """Axis-aligned box in the base frame that named frames must stay inside.

    Attributes:
        lower_m: Lower corner (x, y, z), m, base frame.
        upper_m: Upper corner (x, y, z), m, base frame.
        frames: Model frames whose origins are checked (the tool frame by default).
    """

    lower_m: tuple[float, float, float]
    upper_m: tuple[float, float, float]
    frames: tuple[str, ...] = ('tool0',)

    def __post_init__(self) -> None:
        lo = as_vector('workspace.lower_m', self.lower_m, 3)
        hi = as_vector('workspace.upper_m', self.upper_m, 3)
        require(bool(np.all(lo < hi)), ConfigError,
                f'workspace: expected lower_m < upper_m, got {lo.tolist()} and {hi.tolist()}')
        require(len(self.frames) > 0, ConfigError,
                'workspace.frames: expected at least one frame name, got none')
        object.__setattr__(self, 'lower_m', tuple(float(x) for x in lo))
        object.__setattr__(self, 'upper_m', tuple(float(x) for x in hi))
        object.__setattr__(self, 'frames', tuple(str(f) for f in self.frames))


@dataclass(frozen=True)
class MotionLimits:
    """What an identification motion may use.

    Attributes:
        position_margin_rad: Distance kept from each joint limit, rad.
        speed_fraction: Fraction of the model's joint speed limits, (0, 1].
        accel_rad_s2: Joint acceleration limit (scalar or per joint), rad/s^2.
        effort_fraction: Fraction of the model's effort limits the predicted torque may
            reach, (0, 1].
        workspace: Box the listed frames must stay inside, or None.
        check_period_s: Spacing of the frame and torque checks, s.
    """

    position_margin_rad: float = 0.05
    speed_fraction: float = 0.5
    accel_rad_s2: float | tuple[float, ...] = 3.0
    effort_fraction: float = 0.8
    workspace: WorkspaceBox | None = None
    check_period_s: float = 0.01
    _accel: Array = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        as_float('limits.position_margin_rad', self.position_margin_rad, non_negative=True)
        for name in ('speed_fraction', 'effort_fraction'):
            value = as_float(f'limits.{name}', getattr(self, name), positive=True)
            require(value <= 1.0, ConfigError, f'limits.{name}: expected a value in (0, 1], '
                    f'got {value}')
        accel = np.atleast_1d(np.asarray(self.accel_rad_s2, dtype=np.float64))
        require(bool(np.all(np.isfinite(accel)) and np.all(accel > 0.0)), ConfigError,
                f'limits.accel_rad_s2: expected positive numbers, got {accel.tolist()}')
        as_float('limits.check_period_s', self.check_period_s, positive=True)
        object.__setattr__(self, '_accel', accel)

    def accel(self, n: int) -> Array:
        """Acceleration limit per joint (n,), rad/s^2."""
        if self._accel.size == 1:
            return np.full(n, float(self._accel[0]))
        return as_vector('limits.accel_rad_s2', self._accel, n)

    def position_bounds(self, dynamics: RobotDynamics) -> tuple[Array, Array]:
        """Usable joint range ``(lower + margin, upper - margin)``, rad."""
        return (dynamics.lower_rad + self.position_margin_rad,
                dynamics.upper_rad - self.position_margin_rad)

    def speed(self, dynamics: RobotDynamics) -> Array:
        """Usable joint speed per joint, rad/s."""
        return self.speed_fraction * dynamics.velocity_limit_rad_s


def _first_violation(values: Array, low: Array, high: Array) -> tuple[int, int] | None:
    bad = (values < low) | (values > high)
    if not bool(np.any(bad)):
        return None
    k, j = np.argwhere(bad)[0]
    return int(k), int(j)


def _refuse(what: str, name: str, expected: str, got: float, unit: str, t_s: float,
            label: str) -> PlanningError:
    return PlanningError(f'{label or "trajectory"}: {name} {what}: expected {expected}, got '
                         f'{got:.4g} {unit} at t = {t_s:.3f} s; the motion is refused')


def check_trajectory(dynamics: RobotDynamics, trajectory: JointTrajectory,
                     limits: MotionLimits, friction: FrictionTorque | None = None) -> None:
    """Refuse a trajectory that would leave the limits (nominal model).

    Args:
        dynamics: Nominal model (limits, kinematics, inverse dynamics).
        trajectory: The planned commands.
        limits: What the motion may use.
        friction: Nominal joint friction ``tau_f(dq)`` added to the predicted torque.

    Raises:
        PlanningError: Naming the first violated limit, the joint and the time.
    """
    require(trajectory.n == dynamics.n, PlanningError,
            f'trajectory: expected {dynamics.n} joints, got {trajectory.n}')
    names = dynamics.joint_names
    label = trajectory.label
    dt = trajectory.dt_s
    low, high = limits.position_bounds(dynamics)
    hit = _first_violation(trajectory.q_rad, low, high)
    if hit is not None:
        k, j = hit
        raise _refuse('position', names[j], f'[{low[j]:.4g}, {high[j]:.4g}] rad (joint range '
                      f'minus {limits.position_margin_rad:g} rad)', trajectory.q_rad[k, j],
                      'rad', k * dt, label)
    speed = limits.speed(dynamics)
    hit = _first_violation(np.abs(trajectory.dq_rad_s), -np.inf * speed, speed)
    if hit is not None:
        k, j = hit
        raise _refuse('speed', names[j], f'<= {speed[j]:.4g} rad/s', trajectory.dq_rad_s[k, j],
                      'rad/s', k * dt, label)
    accel = limits.accel(dynamics.n)
    hit = _first_violation(np.abs(trajectory.ddq_rad_s2), -np.inf * accel, accel)
    if hit is not None:
        k, j = hit
        raise _refuse('acceleration', names[j], f'<= {accel[j]:.4g} rad/s^2',
                      trajectory.ddq_rad_s2[k, j], 'rad/s^2', k * dt, label)
    step = max(int(round(limits.check_period_s / dt)), 1)
    idx = np.unique(np.append(np.arange(0, trajectory.samples, step), trajectory.samples - 1))
    if limits.workspace is not None:
        _check_workspace(dynamics, trajectory, idx, limits.workspace)
    _check_torque(dynamics, trajectory, idx, limits.effort_fraction, friction)


def _check_workspace(dynamics: RobotDynamics, trajectory: JointTrajectory,
                     idx: NDArray[np.intp], box: WorkspaceBox) -> None:
    lo = np.asarray(box.lower_m)
    hi = np.asarray(box.upper_m)
    axes = 'xyz'
    for frame in box.frames:
        for k in idx:
            p = dynamics.frame_pose(trajectory.q_rad[k], frame)[:3, 3]
            bad = np.flatnonzero((p < lo) | (p > hi))
            if bad.size:
                a = int(bad[0])
                raise _refuse('position', f'frame {frame!r} {axes[a]}',
                              f'[{lo[a]:.4g}, {hi[a]:.4g}] m (workspace box)', float(p[a]),
                              'm', k * trajectory.dt_s, trajectory.label)


def _check_torque(dynamics: RobotDynamics, trajectory: JointTrajectory, idx: NDArray[np.intp],
                  effort_fraction: float, friction: FrictionTorque | None) -> None:
    limit = effort_fraction * dynamics.effort_limit_nm
    for k in idx:
        q = trajectory.q_rad[k]
        dq = trajectory.dq_rad_s[k]
        tau = dynamics.inverse_dynamics(q, dq, trajectory.ddq_rad_s2[k])
        if friction is not None:
            tau = tau + friction(dq)
        bad = np.flatnonzero(np.abs(tau) > limit)
        if bad.size:
            j = int(bad[0])
            raise _refuse('predicted torque', dynamics.joint_names[j],
                          f'|tau| <= {limit[j]:.4g} N m ({effort_fraction:g} of the effort '
                          'limit)', float(tau[j]), 'N m', k * trajectory.dt_s,
                          trajectory.label)


def clip_to_bounds(q_rad: ArrayLike, dynamics: RobotDynamics,
                   limits: MotionLimits) -> Array:
    """``q`` clipped into the usable joint range (for stop sequences, never for plans)."""
    low, high = limits.position_bounds(dynamics)
    return np.clip(np.asarray(q_rad, dtype=np.float64), low, high)
