"""Friction from the constant-velocity sweeps: one point per speed level, then the law.

Per level (:func:`level_points`): the steady parts of the forward and backward pass (the
first ``settle_s`` dropped) are restricted to their shared joint interval and split into
``bins`` equal intervals of ``q``. In each bin, half the difference of the mean efforts of
the two directions is the friction at that speed (gravity and ripple, functions of ``q``,
cancel); the level's friction is the mean over the bins and its standard error the bins'
spread over ``sqrt(bins)``. The speed is the measured one (encoder travel over time).

Law (:func:`fit_friction_law`): weighted least squares (``f_c, f_v >= 0``) of the odd
friction points on

* eq. 2: ``f_c tanh(v/s) + f_v v`` (linear), and
* eq. 2 + Stribeck: ``(f_c + (f_s - f_c) exp(-(v/v_s)^2)) tanh(v/s) + f_v v``, linear in
  ``(f_c, f_s - f_c, f_v)`` for a given ``v_s``; ``v_s`` minimises the weighted residual
  (variable projection: a log-spaced scan refined by a bounded scalar search) within the
  measured speed range.

The Stribeck law is kept when an F-test prefers it (p < ``p_value``) and its peak
``f_s - f_c`` exceeds three standard errors; else the joint keeps eq. 2. Standard errors
come from the Gauss-Newton covariance scaled by the reduced chi-square (when above one).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, replace
import math

import numpy as np
from numpy.typing import NDArray
from scipy import optimize, stats

from dobhsmic.core.identification.errors import IdentificationError
from dobhsmic.core.identification.friction_law import NO_STRIBECK_VELOCITY_RAD_S
from dobhsmic.core.identification.robot_interface import Recording
from dobhsmic.core.identification.trajectory import JointTrajectory, Segment

Array = NDArray[np.float64]

MIN_POINT_STD_NM = 2e-3
"""Floor of a level's standard error (keeps one very quiet level from dominating the fit)."""
MIN_VELOCITY_SPREAD_RAD_S = 1e-4
"""Floor of the velocity-signal noise estimate of :func:`level_points`, rad/s."""
STRIBECK_SCAN_RAD_S = (1e-4, 0.5)
"""Range of the Stribeck-velocity search, rad/s."""


@dataclass(frozen=True)
class FrictionPoint:
    """Friction of one joint at one speed level.

    Attributes:
        joint: Joint (0-based).
        speed_rad_s: Measured speed (positive), rad/s.
        friction_nm: Friction at ``+speed`` (odd part), N m.
        std_nm: Standard error, N m.
        gravity_nm: Half the sum of the two directions (gravity + ripple, mean), N m.
        samples: Samples used (both directions).
        velocity_std_rad_s: Larger standard deviation of the velocity signal of the two
            passes, rad/s.
        steady: The joint moved steadily in both passes (no stick-slip; see
            :func:`level_points`); only steady points enter the fit.
    """

    joint: int
    speed_rad_s: float
    friction_nm: float
    std_nm: float
    gravity_nm: float
    samples: int
    velocity_std_rad_s: float = 0.0
    steady: bool = True


def _rows(recording: Recording, segment: Segment, dt_s: float,
          settle_s: float) -> NDArray[np.intp]:
    """Recording rows in the steady window of ``segment`` (by planned sample index)."""
    k0 = int(math.ceil((segment.steady_start_s + settle_s) / dt_s - 1e-9))
    k1 = int(math.floor(segment.steady_end_s / dt_s + 1e-9))
    idx = recording.plan_index[:recording.size]
    return np.flatnonzero((idx >= k0) & (idx <= k1))


def _level_point(recording: Recording, forward: Segment, backward: Segment, dt_s: float,
                 settle_s: float, bins: int) -> FrictionPoint | None:
    j = forward.joint
    data = recording.arrays()
    rows_f = _rows(recording, forward, dt_s, settle_s)
    rows_b = _rows(recording, backward, dt_s, settle_s)
    if rows_f.size < 2 * bins or rows_b.size < 2 * bins:
        return None
    q_f, q_b = data['q_rad'][rows_f, j], data['q_rad'][rows_b, j]
    lo = max(q_f.min(), q_b.min())
    hi = min(q_f.max(), q_b.max())
    if not hi > lo:
        return None
    edges = np.linspace(lo, hi, bins + 1)
    tau_f, tau_b = data['tau_nm'][rows_f, j], data['tau_nm'][rows_b, j]
    diff, total = [], []
    for a, b in zip(edges[:-1], edges[1:]):
        in_f = (q_f >= a) & (q_f < b)
        in_b = (q_b >= a) & (q_b < b)
        if np.any(in_f) and np.any(in_b):
            mf, mb = float(tau_f[in_f].mean()), float(tau_b[in_b].mean())
            diff.append(0.5 * (mf - mb))
            total.append(0.5 * (mf + mb))
    if len(diff) < max(bins // 2, 3):
        return None
    d = np.asarray(diff)
    sign = 1.0 if forward.velocity_rad_s > 0.0 else -1.0
    t = data['t_s']
    speed = 0.5 * (abs(q_f[-1] - q_f[0]) / max(t[rows_f[-1]] - t[rows_f[0]], dt_s)
                   + abs(q_b[-1] - q_b[0]) / max(t[rows_b[-1]] - t[rows_b[0]], dt_s))
    std = max(float(d.std(ddof=1)) / math.sqrt(d.size), MIN_POINT_STD_NM)
    vel = data['dq_rad_s']
    vel_std = max(float(vel[rows_f, j].std()), float(vel[rows_b, j].std()))
    return FrictionPoint(j, float(speed), sign * float(d.mean()), std, float(np.mean(total)),
                         int(rows_f.size + rows_b.size), vel_std)


def steady_windows(recording: Recording, trajectory: JointTrajectory, joint: int,
                   settle_s: float) -> list[tuple[Array, Array]]:
    """``(q_rad, tau_nm)`` of ``joint`` in every steady window of its sweep passes."""
    data = recording.arrays()
    out = []
    for seg in trajectory.segments:
        if seg.kind == 'sweep' and seg.joint == joint:
            rows = _rows(recording, seg, trajectory.dt_s, settle_s)
            if rows.size > 10:
                out.append((data['q_rad'][rows, joint].copy(),
                            data['tau_nm'][rows, joint].copy()))
    return out


def level_points(recording: Recording, trajectory: JointTrajectory, settle_s: float,
                 bins: int = 20, unsteady_ratio: float = 1.5) -> list[FrictionPoint]:
    """Friction points of every speed level of a sweep recording.

    A level where the joint did not move steadily (stick-slip, a limit cycle of the drive)
    does not measure the friction at its speed: its velocity signal spreads more than the
    signal's noise. The noise is the smallest spread over the levels of the joint; a level
    whose spread exceeds ``unsteady_ratio`` times it is marked ``steady=False``.

    Args:
        recording: The run of ``trajectory``.
        trajectory: The planned sweep (its ``'sweep'`` segments pair up per level).
        settle_s: Start of each steady part left out, s.
        bins: Number of ``q`` bins per level.
        unsteady_ratio: Velocity spread, relative to the noise, that marks a level unsteady.

    Returns:
        One point per level that has data in both directions, ordered by speed.
    """
    sweeps = [s for s in trajectory.segments if s.kind == 'sweep']
    by_level: dict[tuple[int, int], list[Segment]] = {}
    for seg in sweeps:
        by_level.setdefault((seg.joint, seg.level), []).append(seg)
    points = []
    for pair in by_level.values():
        pos = [s for s in pair if s.velocity_rad_s > 0.0]
        neg = [s for s in pair if s.velocity_rad_s < 0.0]
        if pos and neg:
            point = _level_point(recording, pos[0], neg[0], trajectory.dt_s, settle_s, bins)
            if point is not None:
                points.append(point)
    floor: dict[int, float] = {}
    for p in points:
        floor[p.joint] = min(floor.get(p.joint, math.inf),
                             max(p.velocity_std_rad_s, MIN_VELOCITY_SPREAD_RAD_S))
    points = [replace(p, steady=p.velocity_std_rad_s <= unsteady_ratio * floor[p.joint])
              for p in points]
    return sorted(points, key=lambda p: (p.joint, p.speed_rad_s))


@dataclass(frozen=True)
class JointFrictionFit:
    """The friction law of one joint and how well the data support it.

    Attributes:
        joint: Joint (0-based).
        law: ``'stribeck'`` or ``'eq2'`` (the selected one).
        coulomb_nm, static_nm, stribeck_velocity_rad_s, viscous_nm_s_rad: Parameters of the
            selected law (``static = coulomb`` for eq. 2).
        std: Standard errors of the selected law's parameters by name.
        rms_residual_nm: RMS of the points about the selected law, N m.
        eq2_coulomb_nm, eq2_viscous_nm_s_rad: The eq. 2 fit (always computed; the baseline).
        eq2_rms_residual_nm: RMS of the points about the eq. 2 fit, N m.
        p_value: F-test p-value of the Stribeck extension against eq. 2.
        points: Every level point (the unsteady ones were not fitted).
    """

    joint: int
    law: str
    coulomb_nm: float
    static_nm: float
    stribeck_velocity_rad_s: float
    viscous_nm_s_rad: float
    std: dict[str, float]
    rms_residual_nm: float
    eq2_coulomb_nm: float
    eq2_viscous_nm_s_rad: float
    eq2_rms_residual_nm: float
    p_value: float
    points: tuple[FrictionPoint, ...]


def _columns(v: Array, sign_scale: float, vs: float | None) -> Array:
    cols = [np.tanh(v / sign_scale), v]
    if vs is not None:
        cols.insert(1, np.exp(-np.square(v / vs)) * np.tanh(v / sign_scale))
    return np.column_stack(cols)


def _linear(v: Array, f: Array, w: Array, sign_scale: float,
            vs: float | None) -> tuple[Array, float]:
    a = _columns(v, sign_scale, vs) * w[:, None]
    # f_c >= 0 and f_v >= 0; the Stribeck peak f_s - f_c is free.
    lower = [0.0, -np.inf, 0.0] if vs is not None else [0.0, 0.0]
    coef = optimize.lsq_linear(a, f * w, bounds=(lower, np.inf), method='bvls').x
    res = a.dot(coef) - f * w
    return np.asarray(coef, dtype=np.float64), float(res.dot(res))


def _stribeck_velocity(v: Array, f: Array, w: Array, sign_scale: float) -> float:
    # A Stribeck velocity outside the measured speeds is not identified by them.
    lo = math.log(max(STRIBECK_SCAN_RAD_S[0], float(v.min())))
    hi = math.log(min(STRIBECK_SCAN_RAD_S[1], float(v.max())))
    grid = np.linspace(lo, hi, 60)
    costs = [_linear(v, f, w, sign_scale, math.exp(g))[1] for g in grid]
    k = int(np.argmin(costs))
    a, b = grid[max(k - 1, 0)], grid[min(k + 1, grid.size - 1)]
    best = optimize.minimize_scalar(lambda g: _linear(v, f, w, sign_scale, math.exp(g))[1],
                                    bounds=(a, b), method='bounded',
                                    options={'xatol': 1e-4})
    return float(math.exp(best.x))


def _model(p: Array, v: Array, sign_scale: float) -> Array:
    fc, fs, vs, fv = p
    return np.asarray((fc + (fs - fc) * np.exp(-np.square(v / vs))) * np.tanh(v / sign_scale)
                      + fv * v)


def _covariance(p: Array, v: Array, f: Array, w: Array, sign_scale: float) -> Array:
    """Gauss-Newton covariance of ``(f_c, f_s, v_s, f_v)``, scaled by max(chi2_red, 1)."""
    jac = np.empty((v.size, p.size))
    for i in range(p.size):
        h = 1e-6 * max(abs(p[i]), 1e-4)
        dp = np.zeros(p.size)
        dp[i] = h
        jac[:, i] = (_model(p + dp, v, sign_scale) - _model(p - dp, v, sign_scale)) / (2 * h)
    jw = jac * w[:, None]
    res = (_model(p, v, sign_scale) - f) * w
    dof = max(v.size - p.size, 1)
    scale = max(float(res.dot(res)) / dof, 1.0)
    return np.asarray(np.linalg.pinv(jw.T.dot(jw)) * scale)


def _fit_eq2(v: Array, f: Array, w: Array, sign_scale: float
             ) -> tuple[Array, dict[str, float], float, float]:
    """Eq. 2 fit: ``(parameters (f_c, f_s = f_c, v_s unused, f_v), std, rms, chi2)``."""
    (fc, fv), chi2 = _linear(v, f, w, sign_scale, None)
    a = _columns(v, sign_scale, None) * w[:, None]
    res = a.dot([fc, fv]) - f * w
    scale = max(float(res.dot(res)) / max(v.size - 2, 1), 1.0)
    cov = np.linalg.pinv(a.T.dot(a)) * scale
    std = {'coulomb_nm': float(math.sqrt(cov[0, 0])), 'static_nm': 0.0,
           'stribeck_velocity_rad_s': 0.0, 'viscous_nm_s_rad': float(math.sqrt(cov[1, 1]))}
    params = np.array([fc, fc, NO_STRIBECK_VELOCITY_RAD_S, fv])
    rms = float(np.sqrt(np.mean(np.square(_model(params, v, sign_scale) - f))))
    return params, std, rms, chi2


def _fit_stribeck(v: Array, f: Array, w: Array, sign_scale: float, chi2_eq2: float,
                  ) -> tuple[Array, dict[str, float], float, float, bool]:
    """Stribeck fit: ``(parameters, std, rms, F-test p-value, peak significant)``."""
    vs = _stribeck_velocity(v, f, w, sign_scale)
    (fc, dfs, fv), chi2 = _linear(v, f, w, sign_scale, vs)
    params = np.array([fc, fc + dfs, vs, fv])
    cov = _covariance(params, v, f, w, sign_scale)
    names = ('coulomb_nm', 'static_nm', 'stribeck_velocity_rad_s', 'viscous_nm_s_rad')
    std = dict(zip(names, np.sqrt(np.maximum(np.diag(cov), 0.0)).tolist()))
    dof = v.size - 4
    f_stat = ((chi2_eq2 - chi2) / 2.0) / max(chi2 / max(dof, 1), 1e-300)
    p_f = float(stats.f.sf(f_stat, 2, dof)) if dof > 0 else 1.0
    peak_std = math.sqrt(max(cov[0, 0] + cov[1, 1] - 2.0 * cov[0, 1], 0.0))
    rms = float(np.sqrt(np.mean(np.square(_model(params, v, sign_scale) - f))))
    return params, std, rms, p_f, bool(dfs > 3.0 * peak_std)


def fit_friction_law(points: Sequence[FrictionPoint], sign_velocity_rad_s: float,
                     p_value: float = 0.01) -> JointFrictionFit:
    """Fit eq. 2 and eq. 2 + Stribeck to one joint's points and select (module docstring).

    With fewer than five steady levels only eq. 2 is fitted (four parameters need a
    residual to test against).

    Args:
        points: Points of one joint (unsteady ones are left out).
        sign_velocity_rad_s: Smooth-sign scale of the law (the observer's), rad/s.
        p_value: Significance level of the F-test.

    Returns:
        The fit.

    Raises:
        IdentificationError: With fewer than two steady points or points of several joints.
    """
    joints = {p.joint for p in points}
    used = [p for p in points if p.steady]
    if len(used) < 2 or len(joints) != 1:
        raise IdentificationError(f'friction fit: expected two or more steady speed levels '
                                  f'of one joint, got {len(used)} of joints {sorted(joints)}')
    v = np.array([p.speed_rad_s for p in used])
    f = np.array([p.friction_nm for p in used])
    w = 1.0 / np.array([p.std_nm for p in used])
    p_eq2, std, rms_eq2, chi2_eq2 = _fit_eq2(v, f, w, sign_velocity_rad_s)
    params, rms, p_f, law = p_eq2, rms_eq2, 1.0, 'eq2'
    if len(used) >= 5:
        p_st, std_st, rms_st, p_f, peak = _fit_stribeck(v, f, w, sign_velocity_rad_s, chi2_eq2)
        if p_f < p_value and peak:
            params, std, rms, law = p_st, std_st, rms_st, 'stribeck'
    return JointFrictionFit(used[0].joint, law, float(params[0]), float(params[1]),
                            float(params[2]), float(params[3]), std, rms, float(p_eq2[0]),
                            float(p_eq2[3]), rms_eq2, p_f, tuple(points))
