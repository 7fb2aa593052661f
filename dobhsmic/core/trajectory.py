"""Cartesian reference trajectories with smooth timing.

A trajectory maps time since motion start ``t_s`` to a :class:`CartesianReference`: the
desired pose ``base_T_tool0``, its twist and the time derivative of that twist, both in the
desired tool0 frame (local): ``twist_tool0 = [R^T p_dot, omega_body]`` and
``accel_tool0 = d/dt twist_tool0``. Before the start (``t < 0``) and after the end
(``t > duration_s``) ``sample`` returns the end pose with zero twist and acceleration.

Geometry: positions move along straight lines (a :class:`LinearSegment`, or each leg of a
:class:`WaypointPath`, so a curved path is given as dense waypoints: linear in X and Y and
arbitrary in Z for experiment 4); orientations are interpolated by slerp
``R(sigma) = R0 exp(sigma log3(R0^T R1))`` with the same path fraction.

Timing (path length ``L`` along the translation, parameter ``sigma`` from 0 to 1):

- ``'trapezoid'`` (default): constant cruise speed with smooth blends. During each blend of
  ``blend_s`` the speed follows ``v_c (3 tau^2 - 2 tau^3)`` (smoothstep, so the acceleration
  is continuous and zero at both ends of the blend); a blend covers ``v_c blend_s / 2``.
  With a speed ``v_c``: ``duration = L / v_c + blend_s``. Too short for a cruise
  (``L < v_c blend_s``): the blends meet and ``v_c = L / blend_s``.
- ``'quintic'``: ``sigma = 10 tau^3 - 15 tau^4 + 6 tau^5`` over the whole duration (zero
  velocity and acceleration at both ends, peak speed ``1.875 L / duration``); given a speed,
  the duration is chosen so that the *peak* speed equals it.

Both are C2 in position (C1 in velocity). A segment needs ``speed_m_s`` or ``duration_s``; a
pure rotation or :func:`hold` needs ``duration_s``.
"""

from __future__ import annotations

from bisect import bisect_right
from collections.abc import Sequence
from dataclasses import dataclass
import math
from typing import NamedTuple, Protocol

import numpy as np
from numpy.typing import ArrayLike, NDArray
import pinocchio as pin

from dobhsmic.core.errors import ConfigError, InputError, require

Array = NDArray[np.float64]
PROFILES: tuple[str, ...] = ('trapezoid', 'quintic')
DEFAULT_PROFILE = 'trapezoid'
DEFAULT_BLEND_S = 0.5
"""Duration of the trapezoid's smooth start and stop, s."""


class CartesianReference(NamedTuple):
    """Desired tool0 state at one instant.

    Attributes:
        pose: ``base_T_tool0_desired`` (4, 4).
        twist_tool0: Desired twist (6,) in the desired tool0 frame, m/s and rad/s.
        accel_tool0: Time derivative of ``twist_tool0`` (6,), m/s^2 and rad/s^2.
    """

    pose: Array
    twist_tool0: Array
    accel_tool0: Array


class Trajectory(Protocol):
    """What the pipeline needs from a trajectory."""

    @property
    def duration_s(self) -> float:
        """Time of the end of the motion after its start, s."""
        ...

    def sample(self, t_s: float) -> CartesianReference:
        """Return the reference at ``t_s`` after motion start."""
        ...


def _pose(name: str, value: ArrayLike) -> Array:
    arr = np.array(value, dtype=float)
    require(arr.shape == (4, 4) and bool(np.all(np.isfinite(arr))), ConfigError,
            f'{name}: expected a finite 4x4 homogeneous matrix, got shape {arr.shape}')
    r = arr[:3, :3]
    require(bool(np.allclose(r.T @ r, np.eye(3), atol=1e-6)) and np.linalg.det(r) > 0.0,
            ConfigError, f'{name}: expected a rotation block (R^T R = I, det = 1), got {r}')
    require(bool(np.allclose(arr[3], [0.0, 0.0, 0.0, 1.0])), ConfigError,
            f'{name}: expected last row [0, 0, 0, 1], got {arr[3].tolist()}')
    return arr


def _rotation_vector(r0: Array, r1: Array) -> Array:
    """``log3(r0^T r1)``, snapped to exactly zero below 1e-12 rad (no rotation fast path)."""
    vec = np.asarray(pin.log3(r0.T.dot(r1)), dtype=float)
    return np.zeros(3) if float(np.linalg.norm(vec)) < 1e-12 else vec


class TimeScaling:
    """Path fraction ``sigma(t)`` in [0, 1] and its derivatives (module docstring).

    Args:
        length: Path length (any unit) used with ``speed``.
        speed: Cruise (trapezoid) or peak (quintic) speed in length units per second.
        duration_s: Total duration (used when ``speed`` is None).
        profile: ``'trapezoid'`` or ``'quintic'``.
        blend_s: Blend duration of the trapezoid profile (> 0).

    Raises:
        ConfigError: Neither speed nor duration, non-positive values, unknown profile.
    """

    def __init__(self, length: float, speed: float | None, duration_s: float | None,
                 profile: str = DEFAULT_PROFILE, blend_s: float = DEFAULT_BLEND_S) -> None:
        require(profile in PROFILES, ConfigError,
                f'profile: expected one of {list(PROFILES)}, got {profile!r}')
        require(blend_s > 0.0, ConfigError, f'blend_s: expected > 0, got {blend_s}')
        require(speed is not None or duration_s is not None, ConfigError,
                'timing: expected speed_m_s or duration_s, got neither')
        self.profile = profile
        if speed is not None and length > 0.0:
            require(speed > 0.0, ConfigError, f'speed: expected > 0, got {speed}')
            if profile == 'quintic':
                duration = 1.875 * length / speed
            else:
                duration = length / speed + blend_s if length >= speed * blend_s \
                    else 2.0 * blend_s
        else:
            require(duration_s is not None, ConfigError,
                    'timing: expected duration_s for a zero-length path, got None')
            duration = float(duration_s)  # type: ignore[arg-type]
        require(bool(np.isfinite(duration)) and duration > 0.0, ConfigError,
                f'duration_s: expected a finite number > 0, got {duration}')
        self.duration_s = float(duration)
        # Trapezoid in sigma units: blend time tb, cruise rate vc (sigma per second).
        self._tb = min(blend_s, 0.5 * self.duration_s)
        self._vc = 1.0 / (self.duration_s - self._tb)

    def __call__(self, t_s: float) -> tuple[float, float, float]:
        """Return ``(sigma, sigma_dot, sigma_ddot)`` at ``t_s`` (clamped outside [0, T])."""
        T = self.duration_s
        if t_s <= 0.0:
            return 0.0, 0.0, 0.0
        if t_s >= T:
            return 1.0, 0.0, 0.0
        if self.profile == 'quintic':
            tau = t_s / T
            s = tau ** 3 * (10.0 - 15.0 * tau + 6.0 * tau * tau)
            sd = 30.0 * tau ** 2 * (1.0 - tau) ** 2 / T
            sdd = 60.0 * tau * (1.0 - tau) * (1.0 - 2.0 * tau) / (T * T)
            return s, sd, sdd
        tb, vc = self._tb, self._vc
        if t_s < tb:
            return self._blend(t_s, tb, vc)
        if t_s > T - tb:
            s, sd, sdd = self._blend(T - t_s, tb, vc)
            return 1.0 - s, sd, -sdd
        return vc * (t_s - 0.5 * tb), vc, 0.0

    @staticmethod
    def _blend(t: float, tb: float, vc: float) -> tuple[float, float, float]:
        tau = t / tb
        s = vc * tb * (tau ** 3 - 0.5 * tau ** 4)
        sd = vc * (3.0 * tau ** 2 - 2.0 * tau ** 3)
        sdd = vc * (6.0 * tau - 6.0 * tau ** 2) / tb
        return s, sd, sdd


def _interp(p0: Array, p1: Array, r0: Array, rot_vec: Array, sigma: float, sd: float,
            sdd: float, dp: Array | None = None, dp_local: Array | None = None,
            ) -> CartesianReference:
    """Pose, local twist and its derivative for position ``p0 + sigma (p1 - p0)``.

    ``dp = p1 - p0`` and, for a leg without rotation, ``dp_local = r0^T dp`` may be passed
    precomputed (same values, fewer operations per sample).
    """
    if dp is None:
        dp = p1 - p0
    if rot_vec[0] == 0.0 and rot_vec[1] == 0.0 and rot_vec[2] == 0.0:
        # Constant orientation: R = R0, omega = 0, and the local twist is R0^T dp sigma_dot.
        if dp_local is None:
            dp_local = r0.T.dot(dp)
        pose = np.empty((4, 4))
        pose[:3, :3] = r0
        pose[:3, 3] = p0 + sigma * dp
        pose[3] = (0.0, 0.0, 0.0, 1.0)
        twist = np.zeros(6)
        twist[:3] = dp_local * sd
        accel = np.zeros(6)
        accel[:3] = dp_local * sdd
        return CartesianReference(pose, twist, accel)
    r = r0.dot(pin.exp3(sigma * rot_vec))
    pose = np.empty((4, 4))
    pose[:3, :3] = r
    pose[:3, 3] = p0 + sigma * dp
    pose[3] = (0.0, 0.0, 0.0, 1.0)
    dp_local = r.T.dot(dp)
    twist = np.empty(6)
    twist[:3] = dp_local * sd
    twist[3:] = rot_vec * sd
    accel = np.empty(6)
    accel[3:] = rot_vec * sdd
    if sd != 0.0 and twist[3:].any():
        # d/dt (R^T v_w) = R^T a_w - w_body x (R^T v_w)
        wx, wy, wz = twist[3:]
        vx, vy, vz = twist[:3]
        accel[:3] = dp_local * sdd - np.array([wy * vz - wz * vy, wz * vx - wx * vz,
                                               wx * vy - wy * vx])
    else:
        accel[:3] = dp_local * sdd
    return CartesianReference(pose, twist, accel)


class LinearSegment:
    """Straight-line motion from ``start_pose`` to ``end_pose`` with smooth timing.

    Args:
        start_pose: ``base_T_tool0`` at the start.
        end_pose: ``base_T_tool0`` at the end.
        speed_m_s: Cruise (trapezoid) or peak (quintic) translational speed.
        duration_s: Total duration (used when ``speed_m_s`` is None or the path has no
            translation).
        profile: ``'trapezoid'`` or ``'quintic'``.
        blend_s: Blend duration of the trapezoid profile.
    """

    def __init__(self, start_pose: ArrayLike, end_pose: ArrayLike, *,
                 speed_m_s: float | None = None, duration_s: float | None = None,
                 profile: str = DEFAULT_PROFILE, blend_s: float = DEFAULT_BLEND_S) -> None:
        self.start_pose = _pose('start_pose', start_pose)
        self.end_pose = _pose('end_pose', end_pose)
        self._p0 = self.start_pose[:3, 3].copy()
        self._p1 = self.end_pose[:3, 3].copy()
        self._r0 = self.start_pose[:3, :3].copy()
        self._rot = _rotation_vector(self._r0, self.end_pose[:3, :3])
        self.length_m = float(np.linalg.norm(self._p1 - self._p0))
        self.timing = TimeScaling(self.length_m, speed_m_s, duration_s, profile, blend_s)
        self.duration_s = self.timing.duration_s
        self._dp = self._p1 - self._p0
        self._dp_local = self._r0.T.dot(self._dp)
        # Constant orientation: pose template (R0, last row) and the twist / acceleration of
        # the last (sigma_dot, sigma_ddot), which stay the same during the cruise.
        self._const_rot = not self._rot.any()
        self._template = np.eye(4)
        self._template[:3, :3] = self._r0
        self._rates = (math.nan, math.nan)
        self._twist = np.zeros(6)
        self._accel = np.zeros(6)

    def sample(self, t_s: float) -> CartesianReference:
        """Return the reference at ``t_s`` after motion start.

        Args:
            t_s: Time since motion start (any value; clamped to the end points).

        Returns:
            The desired pose, twist and acceleration in tool0.
        """
        t = _finite_time(t_s)
        s, sd, sdd = self.timing(t)
        if not self._const_rot:
            return _interp(self._p0, self._p1, self._r0, self._rot, s, sd, sdd, self._dp,
                           self._dp_local)
        # The constant-orientation branch of _interp with the rate-dependent parts cached.
        if (sd, sdd) != self._rates:
            self._twist[:3] = self._dp_local * sd
            self._accel[:3] = self._dp_local * sdd
            self._rates = (sd, sdd)
        pose = self._template.copy()
        pose[:3, 3] = self._p0 + s * self._dp
        return CartesianReference(pose, self._twist.copy(), self._accel.copy())


def _finite_time(t_s: float) -> float:
    """``float(t_s)``, raising :class:`InputError` unless it is finite."""
    t = float(t_s)
    if not math.isfinite(t):
        raise InputError(f't_s: expected a finite time, got {t_s}')
    return t


def hold(pose: ArrayLike, duration_s: float) -> LinearSegment:
    """A trajectory that stays at ``pose`` for ``duration_s`` (zero twist throughout).

    Args:
        pose: ``base_T_tool0`` to hold.
        duration_s: Duration (> 0).

    Returns:
        A zero-length :class:`LinearSegment`.
    """
    return LinearSegment(pose, pose, duration_s=duration_s)


class WaypointPath:
    """Polyline through poses at constant speed with smooth start and stop.

    The path fraction follows :class:`TimeScaling` over the total translational length, so
    the speed is constant along the polyline between the blends (the direction changes at
    each waypoint; give dense waypoints for a curve). Positions are linear on each leg,
    orientations slerped per leg with the leg's fraction.

    Args:
        poses: At least two ``base_T_tool0`` waypoints.
        speed_m_s: Cruise (trapezoid) or peak (quintic) speed.
        duration_s: Total duration (used when ``speed_m_s`` is None).
        profile: ``'trapezoid'`` or ``'quintic'``.
        blend_s: Blend duration of the trapezoid profile.
    """

    def __init__(self, poses: Sequence[ArrayLike], *, speed_m_s: float | None = None,
                 duration_s: float | None = None, profile: str = DEFAULT_PROFILE,
                 blend_s: float = DEFAULT_BLEND_S) -> None:
        require(len(poses) >= 2, ConfigError,
                f'poses: expected at least 2 waypoints, got {len(poses)}')
        self.poses = [_pose(f'poses[{i}]', p) for i, p in enumerate(poses)]
        pos = np.array([p[:3, 3] for p in self.poses])
        legs = np.linalg.norm(np.diff(pos, axis=0), axis=1)
        require(bool(np.all(legs > 0.0)), ConfigError,
                'poses: expected consecutive waypoints at distinct positions, got a '
                f'zero-length leg at index {int(np.argmin(legs))}')
        self._pos = pos
        self._legs = legs
        self._cum = np.concatenate([[0.0], np.cumsum(legs)])
        self.length_m = float(self._cum[-1])
        self._rots = [_rotation_vector(a[:3, :3], b[:3, :3])
                      for a, b in zip(self.poses[:-1], self.poses[1:])]
        self._cum_list: list[float] = self._cum.tolist()
        self._legs_list: list[float] = legs.tolist()
        self._dps = [pos[i + 1] - pos[i] for i in range(len(legs))]
        self.timing = TimeScaling(self.length_m, speed_m_s, duration_s, profile, blend_s)
        self.duration_s = self.timing.duration_s

    def sample(self, t_s: float) -> CartesianReference:
        """Return the reference at ``t_s`` after motion start.

        Args:
            t_s: Time since motion start (any value; clamped to the end points).

        Returns:
            The desired pose, twist and acceleration in tool0.
        """
        s, sd, sdd = self.timing(_finite_time(t_s))
        arc = s * self.length_m
        # Leg index as np.searchsorted(cum, arc, 'right') - 1, clipped to the legs.
        i = min(max(bisect_right(self._cum_list, arc) - 1, 0), len(self._legs_list) - 1)
        leg = self._legs_list[i]
        frac = (arc - self._cum_list[i]) / leg
        scale = self.length_m / leg
        return _interp(self._pos[i], self._pos[i + 1], self.poses[i][:3, :3], self._rots[i],
                       frac, sd * scale, sdd * scale, self._dps[i])


@dataclass(frozen=True)
class TrajectorySettings:
    """The planned straight line from the start pose, orientation kept.

    Attributes:
        direction: Motion direction in ``base_link`` (normalised; not all zero when moving).
        length_m: Motion length (>= 0), m; 0 holds the start pose for ``duration_s``.
        speed_m_s: Cruise speed (> 0), m/s.
        duration_s: Duration when ``length_m`` is 0 (> 0), s.
        profile: Time scaling: ``'trapezoid'`` or ``'quintic'``.
        blend_s: Trapezoid blend duration (> 0), s.
    """

    direction: tuple[float, float, float] = (1.0, 0.0, 0.0)
    length_m: float = 0.15
    speed_m_s: float = 0.01
    duration_s: float = 30.0
    profile: str = DEFAULT_PROFILE
    blend_s: float = DEFAULT_BLEND_S

    def __post_init__(self) -> None:
        require(self.length_m >= 0.0, ConfigError,
                f'trajectory.length_m: expected >= 0, got {self.length_m}')
        require(self.length_m == 0.0 or float(np.linalg.norm(self.direction)) > 1e-12,
                ConfigError, 'trajectory.direction: expected a non-zero vector, got zero')
        require(self.speed_m_s > 0.0 and self.duration_s > 0.0 and self.blend_s > 0.0,
                ConfigError, 'trajectory: expected speed_m_s, duration_s and blend_s > 0, '
                f'got {self.speed_m_s}, {self.duration_s}, {self.blend_s}')
        require(self.profile in PROFILES, ConfigError,
                f'trajectory.profile: expected one of {list(PROFILES)}, got {self.profile!r}')

    @property
    def unit_direction(self) -> np.ndarray:
        """The normalised direction of motion."""
        d = np.asarray(self.direction, dtype=float)
        return d / float(np.linalg.norm(d))
