"""Plan the per-joint constant-velocity sweeps that measure the friction law.

For each joint and each speed level ``v`` (both directions) the joint travels the same
interval once forwards at ``+v`` and once backwards at ``-v`` while the other joints hold the
base configuration. At a constant speed the drive torque of the moving joint is
``G_i(q) + tau_f,i(v)`` (no inertial term; the Coriolis torque of a single moving joint on
itself is zero) plus the measurement's ripple and noise, all functions of ``q`` except the
friction. Over the shared interval, half the difference of the two directions is therefore
the friction at ``v`` with gravity and ripple cancelled; half the sum is gravity plus ripple
(:mod:`dobhsmic.core.identification.friction_fit`).

The steady part of a pass lasts ``target_distance / v`` clipped to ``[min_steady_s,
max_steady_s]``: long enough at low speed to average the noise, short enough at high speed
to stay in the joint range. The raised-cosine ramps respect the acceleration limit.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from dobhsmic.core.errors import ConfigError, as_float, require
from dobhsmic.core.identification.trajectory import (
    JointTrajectory,
    concatenate,
    constant_velocity_pass,
    hold,
    move_duration,
    quintic_move,
)

Array = NDArray[np.float64]

DEFAULT_SPEEDS_RAD_S = (0.001, 0.002, 0.003, 0.005, 0.007, 0.01, 0.014, 0.02, 0.03, 0.05,
                        0.08, 0.12, 0.2)
"""Speed levels of a full sweep: from below the Stribeck region up to a moderate speed."""


@dataclass(frozen=True)
class SweepSettings:
    """Speeds and timing of the friction sweeps.

    Attributes:
        speeds_rad_s: Positive speed levels (each run in both directions), rad/s.
        target_distance_rad: Steady-part travel aimed at per pass, rad.
        min_steady_s: Shortest steady part, s.
        max_steady_s: Longest steady part, s.
        ramp_s: Shortest velocity ramp, s (longer when the acceleration limit needs it).
        settle_s: Start of each steady part left out of the analysis (servo transient), s.
        pause_s: Rest between the passes, s.
    """

    speeds_rad_s: tuple[float, ...] = DEFAULT_SPEEDS_RAD_S
    target_distance_rad: float = 0.05
    min_steady_s: float = 1.5
    max_steady_s: float = 4.0
    ramp_s: float = 0.3
    settle_s: float = 0.3
    pause_s: float = 0.2

    def __post_init__(self) -> None:
        speeds = np.asarray(self.speeds_rad_s, dtype=np.float64)
        require(speeds.ndim == 1 and speeds.size >= 2 and bool(np.all(speeds > 0.0))
                and bool(np.all(np.isfinite(speeds))), ConfigError,
                'sweep.speeds_rad_s: expected two or more positive speeds, got '
                f'{list(self.speeds_rad_s)}')
        for name in ('target_distance_rad', 'min_steady_s', 'max_steady_s', 'ramp_s'):
            as_float(f'sweep.{name}', getattr(self, name), positive=True)
        as_float('sweep.settle_s', self.settle_s, non_negative=True)
        as_float('sweep.pause_s', self.pause_s, non_negative=True)
        require(self.min_steady_s <= self.max_steady_s, ConfigError,
                f'sweep: expected min_steady_s <= max_steady_s, got {self.min_steady_s} > '
                f'{self.max_steady_s}')
        require(self.settle_s < self.min_steady_s, ConfigError,
                f'sweep.settle_s: expected < min_steady_s ({self.min_steady_s}), got '
                f'{self.settle_s}')

    def steady_s(self, speed_rad_s: float) -> float:
        """Steady-part duration at ``speed_rad_s``, s."""
        return float(np.clip(self.target_distance_rad / speed_rad_s, self.min_steady_s,
                             self.max_steady_s))

    def ramp_for(self, speed_rad_s: float, accel_rad_s2: float) -> float:
        """Ramp duration at ``speed_rad_s`` within ``accel_rad_s2`` (raised cosine), s."""
        return max(self.ramp_s, math.pi * speed_rad_s / (2.0 * accel_rad_s2))


def _level(q_base: Array, joint: int, speed: float, level: int, settings: SweepSettings,
           accel: float, dt_s: float) -> tuple[Array, list[JointTrajectory]]:
    """The two passes of one level, starting from their common start point (returned)."""
    ramp = settings.ramp_for(speed, accel)
    steady = settings.steady_s(speed)
    travel = speed * (ramp + steady)
    start = q_base.copy()
    start[joint] -= 0.5 * travel
    forward = constant_velocity_pass(start, joint, speed, ramp, steady, dt_s, level)
    backward = constant_velocity_pass(forward.q_rad[-1], joint, -speed, ramp, steady, dt_s,
                                      level)
    pieces = [forward, hold(forward.q_rad[-1], settings.pause_s, dt_s), backward,
              hold(backward.q_rad[-1], settings.pause_s, dt_s)]
    return start, pieces


def plan_joint_sweep(q_base_rad: ArrayLike, joint: int, settings: SweepSettings,
                     speed_limit_rad_s: ArrayLike, accel_rad_s2: ArrayLike, dt_s: float,
                     label: str = '') -> JointTrajectory:
    """All speed levels of one joint, from and back to ``q_base``.

    Args:
        q_base_rad: Base configuration (n,), rad; the swept joint oscillates about it.
        joint: Swept joint (0-based).
        settings: Speeds and timing.
        speed_limit_rad_s: Speed limit of the connecting moves (n,), rad/s.
        accel_rad_s2: Acceleration limit (n,), rad/s^2.
        dt_s: Control period, s.
        label: Trajectory label (default ``friction_sweep_<joint + 1>``).

    Returns:
        The trajectory (limits are checked by the caller).
    """
    q_base = np.asarray(q_base_rad, dtype=np.float64)
    accel = np.broadcast_to(np.asarray(accel_rad_s2, dtype=np.float64), q_base.shape)
    pieces: list[JointTrajectory] = []
    current = q_base.copy()
    for level, speed in enumerate(settings.speeds_rad_s):
        start, level_pieces = _level(q_base, joint, float(speed), level, settings,
                                     float(accel[joint]), dt_s)
        duration = move_duration(current, start, speed_limit_rad_s, accel, dt_s)
        pieces.append(quintic_move(current, start, duration, dt_s))
        pieces.extend(level_pieces)
        current = level_pieces[-1].q_rad[-1]
    duration = move_duration(current, q_base, speed_limit_rad_s, accel, dt_s)
    pieces.append(quintic_move(current, q_base, duration, dt_s))
    return concatenate(pieces, label or f'friction_sweep_{joint + 1}')


def plan_friction_sweeps(q_base_rad: ArrayLike, joints: Sequence[int],
                         settings: SweepSettings, speed_limit_rad_s: ArrayLike,
                         accel_rad_s2: ArrayLike, dt_s: float) -> list[JointTrajectory]:
    """One sweep trajectory per joint in ``joints`` (each from and back to ``q_base``)."""
    return [plan_joint_sweep(q_base_rad, j, settings, speed_limit_rad_s, accel_rad_s2, dt_s)
            for j in joints]
