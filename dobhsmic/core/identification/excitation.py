"""Multi-joint excitation trajectories for the inertial base parameters.

Each joint follows a finite Fourier series about a centre configuration::

    e_i(t) = sum_k a_ik sin(k w t) + b_ik cos(k w t),   w = 2 pi / period_s,
    q_i(t) = q_c,i + s(t) e_i(t),

with ``s(t)`` a quintic smoothstep envelope that rises from 0 to 1 over ``ramp_s``, stays at
1 for ``periods`` periods and falls back, so the motion starts and ends at rest at ``q_c``
(``s``, ``s'``, ``s''`` vanish at both ends). Coefficients are drawn at random (amplitude
falling as ``1 / k``), each joint scaled into its amplitude, speed and acceleration budget,
and the candidate whose base regressor (columns normalised) has the smallest condition
number on one period is kept; candidates leaving the workspace are dropped. The chosen
trajectory is then checked against every limit
(:func:`dobhsmic.core.identification.limits.check_trajectory`) and refused if it leaves one.
"""

from __future__ import annotations

from dataclasses import dataclass
import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from dobhsmic.core.dynamics import RobotDynamics
from dobhsmic.core.errors import ConfigError, as_float, require
from dobhsmic.core.identification.base_parameters import BaseParameters, torque_regressor
from dobhsmic.core.identification.errors import PlanningError
from dobhsmic.core.identification.limits import MotionLimits
from dobhsmic.core.identification.trajectory import JointTrajectory, Segment

Array = NDArray[np.float64]


@dataclass(frozen=True)
class ExcitationSettings:
    """Shape and budget of the excitation.

    Attributes:
        period_s: Fundamental period, s.
        harmonics: Number of harmonics per joint.
        periods: Full-amplitude periods.
        ramp_s: Envelope rise and fall time, s.
        amplitude_rad: Largest excursion from the centre per joint (scalar or per joint),
            rad (also bounded by the joint range).
        speed_rad_s: Largest joint speed (scalar or per joint), rad/s (also bounded by the
            motion limits).
        accel_fraction: Fraction of the acceleration limit used by the periodic part.
        candidates: Random coefficient sets tried.
        seed: Seed of the candidates.
        condition_samples: Samples of one period the condition number is evaluated on.
    """

    period_s: float = 10.0
    harmonics: int = 5
    periods: int = 3
    ramp_s: float = 3.0
    amplitude_rad: float | tuple[float, ...] = 0.8
    speed_rad_s: float | tuple[float, ...] = 1.0
    accel_fraction: float = 0.7
    candidates: int = 40
    seed: int = 0
    condition_samples: int = 120

    def __post_init__(self) -> None:
        for name in ('period_s', 'ramp_s'):
            as_float(f'excitation.{name}', getattr(self, name), positive=True)
        for name in ('harmonics', 'periods', 'candidates', 'condition_samples'):
            value = getattr(self, name)
            require(isinstance(value, int) and value >= 1, ConfigError,
                    f'excitation.{name}: expected an integer >= 1, got {value!r}')
        frac = as_float('excitation.accel_fraction', self.accel_fraction, positive=True)
        require(frac <= 1.0, ConfigError,
                f'excitation.accel_fraction: expected a value in (0, 1], got {frac}')
        for name in ('amplitude_rad', 'speed_rad_s'):
            arr = np.atleast_1d(np.asarray(getattr(self, name), dtype=np.float64))
            require(bool(np.all(arr > 0.0) and np.all(np.isfinite(arr))), ConfigError,
                    f'excitation.{name}: expected positive numbers, got {arr.tolist()}')

    def per_joint(self, name: str, n: int) -> Array:
        """``amplitude_rad`` or ``speed_rad_s`` as an (n,) array."""
        arr = np.atleast_1d(np.asarray(getattr(self, name), dtype=np.float64))
        if arr.size == 1:
            return np.full(n, float(arr[0]))
        require(arr.size == n, ConfigError,
                f'excitation.{name}: expected 1 or {n} values, got {arr.size}')
        return arr


@dataclass(frozen=True)
class FourierExcitation:
    """Coefficients of a finite Fourier series per joint (module docstring).

    Attributes:
        centre_rad: Centre configuration (n,), rad.
        sin_coef: ``a`` (n, H), rad.
        cos_coef: ``b`` (n, H), rad.
        period_s: Fundamental period, s.
    """

    centre_rad: Array
    sin_coef: Array
    cos_coef: Array
    period_s: float

    def periodic(self, t_s: Array) -> tuple[Array, Array, Array]:
        """``(e, e', e'')`` at times ``t_s`` (K,), each (K, n)."""
        h = self.sin_coef.shape[1]
        w = 2.0 * math.pi / self.period_s * np.arange(1, h + 1)
        ph = np.outer(t_s, w)
        s, c = np.sin(ph), np.cos(ph)
        e = s.dot(self.sin_coef.T) + c.dot(self.cos_coef.T)
        de = (c * w).dot(self.sin_coef.T) - (s * w).dot(self.cos_coef.T)
        dde = -(s * w * w).dot(self.sin_coef.T) - (c * w * w).dot(self.cos_coef.T)
        return e, de, dde


def _envelope(t_s: Array, ramp_s: float, total_s: float) -> tuple[Array, Array, Array]:
    """Quintic smoothstep up over ``ramp_s``, 1, and down over the last ``ramp_s``."""
    u = np.clip(np.minimum(t_s, total_s - t_s) / ramp_s, 0.0, 1.0)
    rising = t_s < 0.5 * total_s
    sign = np.where(rising, 1.0, -1.0)
    inside = (u > 0.0) & (u < 1.0)
    env = 10 * u**3 - 15 * u**4 + 6 * u**5
    d_env = np.where(inside, sign * (30 * u**2 - 60 * u**3 + 30 * u**4) / ramp_s, 0.0)
    dd_env = np.where(inside, (60 * u - 180 * u**2 + 120 * u**3) / ramp_s**2, 0.0)
    return env, d_env, dd_env


def sample_excitation(excitation: FourierExcitation, ramp_s: float, periods: int,
                      dt_s: float, label: str = 'excitation') -> JointTrajectory:
    """The enveloped excitation sampled every ``dt_s`` (one ``'excitation'`` segment)."""
    total = 2.0 * ramp_s + periods * excitation.period_s
    steps = int(round(total / dt_s))
    t = np.asarray(np.arange(steps + 1) * dt_s, dtype=np.float64)
    total = steps * dt_s
    env, d_env, dd_env = _envelope(t, ramp_s, total)
    e, de, dde = excitation.periodic(t - ramp_s)
    q = excitation.centre_rad + env[:, None] * e
    dq = d_env[:, None] * e + env[:, None] * de
    ddq = dd_env[:, None] * e + 2.0 * d_env[:, None] * de + env[:, None] * dde
    seg = Segment('excitation', 0.0, total, steady_start_s=ramp_s,
                  steady_end_s=total - ramp_s)
    return JointTrajectory(dt_s, q, dq, ddq, (seg,), label)


def _budget(dynamics: RobotDynamics, centre: Array, settings: ExcitationSettings,
            limits: MotionLimits) -> tuple[Array, Array, Array]:
    n = dynamics.n
    low, high = limits.position_bounds(dynamics)
    room = np.minimum(centre - low, high - centre)
    require(bool(np.all(room > 0.0)), PlanningError,
            f'excitation centre: expected inside the joint range minus the margin, got '
            f'{centre.tolist()}')
    amp = np.minimum(settings.per_joint('amplitude_rad', n), room)
    speed = np.minimum(settings.per_joint('speed_rad_s', n), limits.speed(dynamics))
    accel = settings.accel_fraction * limits.accel(n)
    return amp, speed, accel


def _scaled(rng: np.random.Generator, centre: Array, settings: ExcitationSettings,
            budget: tuple[Array, Array, Array], t_grid: Array) -> FourierExcitation:
    n = centre.size
    h = settings.harmonics
    decay = 1.0 / np.arange(1, h + 1)
    raw = FourierExcitation(centre, rng.normal(size=(n, h)) * decay,
                            rng.normal(size=(n, h)) * decay, settings.period_s)
    e, de, dde = raw.periodic(t_grid)
    amp, speed, accel = budget
    # The envelope adds s' e and s'' e terms: keep 20 % of each budget for them.
    scale = 0.8 * np.minimum.reduce([amp / np.abs(e).max(0), speed / np.abs(de).max(0),
                                     accel / np.abs(dde).max(0)])
    return FourierExcitation(centre, raw.sin_coef * scale[:, None],
                             raw.cos_coef * scale[:, None], settings.period_s)


def _condition(dynamics: RobotDynamics, base: BaseParameters, exc: FourierExcitation,
               samples: int) -> float:
    t = np.linspace(0.0, exc.period_s, samples, endpoint=False)
    e, de, dde = exc.periodic(t)
    q = exc.centre_rad + e
    rows = [base.base_regressor(torque_regressor(dynamics, q[k], de[k], dde[k]))
            for k in range(samples)]
    w = np.vstack(rows)
    norms = np.linalg.norm(w, axis=0)
    if np.any(norms <= 0.0):
        return math.inf
    return float(np.linalg.cond(w / norms))


def _inside_workspace(dynamics: RobotDynamics, exc: FourierExcitation, limits: MotionLimits,
                      samples: int) -> bool:
    box = limits.workspace
    if box is None:
        return True
    lo, hi = np.asarray(box.lower_m), np.asarray(box.upper_m)
    t = np.linspace(0.0, exc.period_s, samples, endpoint=False)
    e, _, _ = exc.periodic(t)
    for k in range(samples):
        for frame in box.frames:
            # The envelope blends linearly between the centre and the periodic motion.
            for blend in (0.5, 1.0):
                p = dynamics.frame_pose(exc.centre_rad + blend * e[k], frame)[:3, 3]
                if np.any(p < lo) or np.any(p > hi):
                    return False
    return True


def plan_excitation(dynamics: RobotDynamics, base: BaseParameters, centre_rad: ArrayLike,
                    settings: ExcitationSettings, limits: MotionLimits,
                    dt_s: float) -> tuple[JointTrajectory, float]:
    """The best-conditioned excitation among the candidates (module docstring).

    Args:
        dynamics: Nominal model.
        base: Its base-parameter structure.
        centre_rad: Centre configuration (n,), rad.
        settings: Shape and budget.
        limits: Motion limits.
        dt_s: Control period, s.

    Returns:
        ``(trajectory, condition number)``; the trajectory still has to pass
        :func:`dobhsmic.core.identification.limits.check_trajectory`.

    Raises:
        PlanningError: When no candidate stays inside the workspace.
    """
    centre = np.asarray(centre_rad, dtype=np.float64)
    budget = _budget(dynamics, centre, settings, limits)
    rng = np.random.default_rng(settings.seed)
    t_grid = np.linspace(0.0, settings.period_s, 400, endpoint=False)
    best: tuple[float, FourierExcitation] | None = None
    for _ in range(settings.candidates):
        exc = _scaled(rng, centre, settings, budget, t_grid)
        if not _inside_workspace(dynamics, exc, limits, 60):
            continue
        cond = _condition(dynamics, base, exc, settings.condition_samples)
        if best is None or cond < best[0]:
            best = (cond, exc)
    if best is None:
        box = limits.workspace
        raise PlanningError(f'excitation: expected a candidate inside the workspace box '
                            f'{box.lower_m if box else ()} .. {box.upper_m if box else ()} m, '
                            f'got none of {settings.candidates}; reduce amplitude_rad or move '
                            'the centre')
    return sample_excitation(best[1], settings.ramp_s, settings.periods, dt_s), best[0]
