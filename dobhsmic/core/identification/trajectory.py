"""Sampled joint trajectories of the identification motions and their building blocks.

A :class:`JointTrajectory` holds ``q``, ``dq``, ``ddq`` at every control cycle (the commands
the robot receives, one per cycle) and a list of :class:`Segment` labels saying what each
part is for (a constant-velocity pass of joint 2 at +0.01 rad/s, the inertial excitation, a
move, a pause). Building blocks:

* :func:`quintic_move`: rest-to-rest move with zero velocity and acceleration at both ends
  (peak speed ``15/8 d/T``, peak acceleration ``10/sqrt(3) d/T^2``), :func:`move_duration`
  its shortest duration within speed and acceleration limits;
* :func:`constant_velocity_pass`: one joint from rest through a raised-cosine velocity ramp
  to a constant speed, held for the steady part, and ramped back to rest;
* :func:`hold`: stand still;
* :func:`concatenate`: join pieces whose ends meet (checked).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field, replace
import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from dobhsmic.core.errors import InputError, as_vector, require

Array = NDArray[np.float64]

QUINTIC_PEAK_SPEED = 15.0 / 8.0
"""Peak speed of the quintic rest-to-rest profile, in units of distance / duration."""
QUINTIC_PEAK_ACCEL = 10.0 / math.sqrt(3.0)
"""Peak acceleration of the quintic profile, in units of distance / duration^2."""


@dataclass(frozen=True)
class Segment:
    """A labelled time interval of a trajectory.

    Attributes:
        kind: ``'move'``, ``'hold'``, ``'sweep'`` (constant-velocity pass) or
            ``'excitation'``.
        t_start_s: Start time in the trajectory, s.
        t_end_s: End time, s.
        joint: The swept joint (0-based) of a ``'sweep'``, else -1.
        velocity_rad_s: The constant speed of a ``'sweep'`` (signed), else 0.
        steady_start_s: Start of the constant-velocity part of a ``'sweep'``, s.
        steady_end_s: End of the constant-velocity part, s.
        level: Index of the speed level of a ``'sweep'`` (both directions share it).
    """

    kind: str
    t_start_s: float
    t_end_s: float
    joint: int = -1
    velocity_rad_s: float = 0.0
    steady_start_s: float = 0.0
    steady_end_s: float = 0.0
    level: int = -1

    def shifted(self, dt_s: float) -> Segment:
        """The same segment ``dt_s`` later."""
        return replace(self, t_start_s=self.t_start_s + dt_s, t_end_s=self.t_end_s + dt_s,
                       steady_start_s=self.steady_start_s + dt_s,
                       steady_end_s=self.steady_end_s + dt_s)


@dataclass(frozen=True)
class JointTrajectory:
    """Joint commands sampled every ``dt_s``, sample ``k`` at ``t = k dt_s``.

    Attributes:
        dt_s: Sample period (the control period), s.
        q_rad: Positions (K, n), rad.
        dq_rad_s: Velocities (K, n), rad/s.
        ddq_rad_s2: Accelerations (K, n), rad/s^2.
        segments: What each part is for.
        label: Name of the trajectory (recordings carry it).
    """

    dt_s: float
    q_rad: Array
    dq_rad_s: Array
    ddq_rad_s2: Array
    segments: tuple[Segment, ...] = field(default_factory=tuple)
    label: str = ''

    def __post_init__(self) -> None:
        require(self.dt_s > 0.0, InputError, f'dt_s: expected > 0, got {self.dt_s}')
        shape = self.q_rad.shape
        require(len(shape) == 2 and shape[0] >= 1, InputError,
                f'q_rad: expected shape (K, n), got {shape}')
        require(self.dq_rad_s.shape == shape and self.ddq_rad_s2.shape == shape, InputError,
                f'dq/ddq: expected shape {shape}, got {self.dq_rad_s.shape}, '
                f'{self.ddq_rad_s2.shape}')

    @property
    def n(self) -> int:
        """Number of joints."""
        return int(self.q_rad.shape[1])

    @property
    def samples(self) -> int:
        """Number of samples K."""
        return int(self.q_rad.shape[0])

    @property
    def duration_s(self) -> float:
        """Time of the last sample, s."""
        return (self.samples - 1) * self.dt_s

    @property
    def t_s(self) -> Array:
        """Sample times (K,), s."""
        return np.arange(self.samples, dtype=np.float64) * self.dt_s

    def with_label(self, label: str) -> JointTrajectory:
        """The same trajectory under another label."""
        return replace(self, label=label)


def _pieces(q: Array, dq: Array, ddq: Array, dt_s: float,
            segments: Sequence[Segment] = ()) -> JointTrajectory:
    return JointTrajectory(dt_s, q, dq, ddq, tuple(segments))


def hold(q_rad: ArrayLike, duration_s: float, dt_s: float) -> JointTrajectory:
    """Stand still at ``q_rad`` for ``duration_s`` (at least one sample)."""
    q = as_vector('q_rad', q_rad, np.size(q_rad), error=InputError)
    k = max(int(round(duration_s / dt_s)), 0) + 1
    zeros = np.zeros((k, q.size))
    seg = Segment('hold', 0.0, (k - 1) * dt_s)
    return _pieces(np.tile(q, (k, 1)), zeros, zeros.copy(), dt_s, [seg])


def move_duration(q_from_rad: ArrayLike, q_to_rad: ArrayLike, speed_rad_s: ArrayLike,
                  accel_rad_s2: ArrayLike, dt_s: float) -> float:
    """Shortest quintic move duration within per-joint speed and acceleration limits.

    Args:
        q_from_rad: Start (n,), rad.
        q_to_rad: End (n,), rad.
        speed_rad_s: Speed limits (n,) or scalar, rad/s (> 0).
        accel_rad_s2: Acceleration limits (n,) or scalar, rad/s^2 (> 0).
        dt_s: Sample period; the result is a whole number of periods (at least one).

    Returns:
        Duration, s.
    """
    a = np.asarray(q_from_rad, dtype=np.float64)
    b = np.asarray(q_to_rad, dtype=np.float64)
    dist = np.abs(b - a)
    speed = np.broadcast_to(np.asarray(speed_rad_s, dtype=np.float64), dist.shape)
    accel = np.broadcast_to(np.asarray(accel_rad_s2, dtype=np.float64), dist.shape)
    require(bool(np.all(speed > 0.0) and np.all(accel > 0.0)), InputError,
            f'speed/accel limits: expected > 0, got {speed.tolist()}, {accel.tolist()}')
    t = max(float(np.max(QUINTIC_PEAK_SPEED * dist / speed)),
            float(np.max(np.sqrt(QUINTIC_PEAK_ACCEL * dist / accel))), dt_s)
    return float(math.ceil(t / dt_s - 1e-9) * dt_s)


def quintic_move(q_from_rad: ArrayLike, q_to_rad: ArrayLike, duration_s: float,
                 dt_s: float) -> JointTrajectory:
    """Rest-to-rest move ``q(s) = a + (b - a)(10 s^3 - 15 s^4 + 6 s^5)``, ``s = t / T``.

    Args:
        q_from_rad: Start (n,), rad.
        q_to_rad: End (n,), rad.
        duration_s: T (> 0), s; rounded to whole periods.
        dt_s: Sample period, s.

    Returns:
        The move, first sample ``q_from``, last sample ``q_to``.
    """
    a = np.asarray(q_from_rad, dtype=np.float64)
    b = np.asarray(q_to_rad, dtype=np.float64)
    steps = max(int(round(duration_s / dt_s)), 1)
    big_t = steps * dt_s
    s = (np.arange(steps + 1) / steps)[:, None]
    d = (b - a)[None, :]
    pos = 10 * s**3 - 15 * s**4 + 6 * s**5
    vel = (30 * s**2 - 60 * s**3 + 30 * s**4) / big_t
    acc = (60 * s - 180 * s**2 + 120 * s**3) / big_t**2
    seg = Segment('move', 0.0, big_t)
    return _pieces(a + d * pos, d * vel, d * acc, dt_s, [seg])


def velocity_ramp(speed_rad_s: float, ramp_s: float, dt_s: float,
                  rising: bool) -> tuple[Array, Array, Array]:
    """Raised-cosine velocity ramp between rest and ``speed_rad_s`` over ``ramp_s``.

    ``v(t) = v (1 - cos(pi t / T)) / 2`` (rising); peak acceleration ``pi v / (2 T)``;
    distance ``v T / 2``.

    Returns:
        ``(position offset from the ramp start, velocity, acceleration)`` samples, the
        first at the ramp start and the last at its end.
    """
    steps = max(int(round(ramp_s / dt_s)), 1)
    big_t = steps * dt_s
    t = np.arange(steps + 1) * dt_s
    w = math.pi / big_t
    if rising:
        vel = 0.5 * speed_rad_s * (1.0 - np.cos(w * t))
        pos = 0.5 * speed_rad_s * (t - np.sin(w * t) / w)
        acc = 0.5 * speed_rad_s * w * np.sin(w * t)
    else:
        vel = 0.5 * speed_rad_s * (1.0 + np.cos(w * t))
        pos = 0.5 * speed_rad_s * (t + np.sin(w * t) / w)
        acc = -0.5 * speed_rad_s * w * np.sin(w * t)
    return pos, vel, acc


def constant_velocity_pass(q_start_rad: ArrayLike, joint: int, speed_rad_s: float,
                           ramp_s: float, steady_s: float, dt_s: float,
                           level: int = -1) -> JointTrajectory:
    """Joint ``joint`` from rest at ``q_start``: ramp, constant ``speed_rad_s``, ramp to rest.

    The other joints hold ``q_start``. The pass covers ``v (T_ramp + T_steady)``.

    Args:
        q_start_rad: Start configuration (n,), rad.
        joint: The moving joint (0-based).
        speed_rad_s: Signed constant speed (non-zero), rad/s.
        ramp_s: Duration of each raised-cosine ramp, s.
        steady_s: Duration of the constant-speed part, s.
        dt_s: Sample period, s.
        level: Speed-level index recorded in the segment.

    Returns:
        The pass with one ``'sweep'`` segment whose steady window is the constant part.
    """
    q0 = np.asarray(q_start_rad, dtype=np.float64)
    require(0 <= joint < q0.size, InputError,
            f'joint: expected an index in [0, {q0.size}), got {joint}')
    require(speed_rad_s != 0.0 and math.isfinite(speed_rad_s), InputError,
            f'speed_rad_s: expected a non-zero finite speed, got {speed_rad_s}')
    p_up, v_up, a_up = velocity_ramp(speed_rad_s, ramp_s, dt_s, rising=True)
    steps = max(int(round(steady_s / dt_s)), 1)
    t_c = np.arange(1, steps + 1) * dt_s
    p_c = p_up[-1] + speed_rad_s * t_c
    p_dn, v_dn, a_dn = velocity_ramp(speed_rad_s, ramp_s, dt_s, rising=False)
    pos = np.concatenate([p_up, p_c, p_c[-1] + p_dn[1:]])
    vel = np.concatenate([v_up, np.full(steps, speed_rad_s), v_dn[1:]])
    acc = np.concatenate([a_up, np.zeros(steps), a_dn[1:]])
    k = pos.size
    q = np.tile(q0, (k, 1))
    dq = np.zeros((k, q0.size))
    ddq = np.zeros((k, q0.size))
    q[:, joint] += pos
    dq[:, joint] = vel
    ddq[:, joint] = acc
    t_ramp = (p_up.size - 1) * dt_s
    seg = Segment('sweep', 0.0, (k - 1) * dt_s, joint=joint, velocity_rad_s=speed_rad_s,
                  steady_start_s=t_ramp, steady_end_s=t_ramp + steps * dt_s, level=level)
    return _pieces(q, dq, ddq, dt_s, [seg])


def concatenate(pieces: Sequence[JointTrajectory], label: str = '',
                tolerance_rad: float = 1e-9) -> JointTrajectory:
    """Join trajectories end to start (the shared sample appears once).

    Args:
        pieces: Trajectories with the same period and joint count.
        label: Label of the result.
        tolerance_rad: Largest allowed jump between an end and the next start.

    Returns:
        The joined trajectory with all segments shifted to their new times.

    Raises:
        InputError: On an empty list, mismatched periods or joints, or a jump.
    """
    require(len(pieces) > 0, InputError, 'pieces: expected at least one trajectory, got none')
    dt = pieces[0].dt_s
    n = pieces[0].n
    qs, dqs, ddqs = [pieces[0].q_rad], [pieces[0].dq_rad_s], [pieces[0].ddq_rad_s2]
    segs: list[Segment] = []
    segs.extend(pieces[0].segments)
    t_end = pieces[0].duration_s
    for prev, piece in zip(pieces[:-1], pieces[1:]):
        require(abs(piece.dt_s - dt) < 1e-12 and piece.n == n, InputError,
                f'pieces: expected dt {dt} s and {n} joints, got {piece.dt_s} s and {piece.n}')
        jump = float(np.max(np.abs(piece.q_rad[0] - prev.q_rad[-1])))
        require(jump <= tolerance_rad, InputError,
                f'pieces: expected each piece to start where the previous ends, got a jump '
                f'of {jump:.3g} rad')
        qs.append(piece.q_rad[1:])
        dqs.append(piece.dq_rad_s[1:])
        ddqs.append(piece.ddq_rad_s2[1:])
        segs.extend(s.shifted(t_end) for s in piece.segments)
        t_end += piece.duration_s
    return JointTrajectory(dt, np.concatenate(qs), np.concatenate(dqs), np.concatenate(ddqs),
                           tuple(segs), label)
