"""Sensor-free free-space calibration of the momentum observer (no F/T sensor, no simulator).

The robot runs its planned motion lifted ``lift_m`` above the workpiece (no contact) with a
fast observer; the observer residual ``r`` there is the model error along the motion
(gravity and inertia mismatch, the friction mismatch including the Stribeck rise the nominal
eq. 2 model lacks, motor ripple). :func:`calibration_table` turns that recording into a
:class:`dobhsmic.core.observer.TorqueCompensation` table on the joint configurations of the
contact run at the same points of the path, so the contact run's residual converges to the
external torque alone. Any robot can do this: the inputs are its recorded joint positions,
the observer residual, the tool poses and an inverse-kinematics function.

Motor torque ripple is a function of the motor angle, so the ripple the lifted run records
(at the lifted configuration) has another phase than the ripple of the contact run at the
same point of the path. While the joints move fast the moving average removes it, but as
they decelerate to the end point its period outgrows the window and it would enter the table
as a wrong, quasi-static offset. With ``ripple_cycles_per_rad`` the ripple is identified from
the lifted run (:func:`dobhsmic.core.ripple.ripple_fit`), removed from ``r`` before the
smoothing, and added back evaluated at the contact configurations, so the table also cancels
the contact run's own ripple.
"""

from __future__ import annotations

from collections.abc import Callable
import math

import numpy as np
from numpy.typing import NDArray

from dobhsmic.core.filters import moving_average, observer_lowpass
from dobhsmic.core.ripple import ripple_fit, ripple_torque

Array = NDArray[np.float64]
IkSolve = Callable[[Array, Array], Array]
"""``solve(base_T_tool0_target (4, 4), q_seed (6,)) -> q (6,)`` on the robot's kinematics."""

SETTLE_TIME_CONSTANTS = 5.0
"""The first ``SETTLE_TIME_CONSTANTS / K_I`` seconds of the residual are the observer's start
transient; they take the first converged value."""


def smoothed_residual(q_rad: Array, r_nm: Array, *, smoothing_s: float, gain_per_s: float,
                      dt_s: float, ripple_cycles_per_rad: Array | None = None,
                      ) -> tuple[Array, Array | None]:
    """The calibration residual without its start transient, ripple and noise.

    Args:
        q_rad: Joint positions of the lifted run (M, n), rad.
        r_nm: Observer residual of the lifted run (M, n), N m.
        smoothing_s: Length of the centred moving average, s.
        gain_per_s: K_I of the lifted run's observer (all joints), 1/s.
        dt_s: Control period, s.
        ripple_cycles_per_rad: Ripple harmonic per joint radian ``w`` (6,), or None (no
            ripple model).

    Returns:
        ``(r_smoothed (M, n), ripple coef (n, 2) or None)``.
    """
    r = np.asarray(r_nm, dtype=np.float64).copy()
    k_settle = min(int(math.ceil(SETTLE_TIME_CONSTANTS / gain_per_s / dt_s)), len(r) - 1)
    n_avg = max(int(round(smoothing_s / dt_s)), 1)
    coef = None
    if ripple_cycles_per_rad is not None:
        w = np.asarray(ripple_cycles_per_rad, dtype=np.float64)
        coef = ripple_fit(q_rad, r, w, gain_per_s, max(n_avg, 2), k_settle, dt_s=dt_s)
        r = r - observer_lowpass(ripple_torque(q_rad, coef, w), gain_per_s, dt_s)
    r[:k_settle] = r[k_settle]
    return moving_average(r, n_avg), coef


def table_sample_indices(n_samples: int, sample_s: float, dt_s: float) -> NDArray[np.int64]:
    """Indices of the table samples: every ``sample_s``, and always the last sample."""
    step = max(int(round(sample_s / dt_s)), 1)
    idx = np.arange(0, n_samples, step)
    if idx[-1] != n_samples - 1:
        idx = np.append(idx, n_samples - 1)
    return idx


def contact_configurations(tool_position_m: Array, tool_rotation: Array,
                           idx: NDArray[np.int64], lift_m: float, solve_ik: IkSolve,
                           q_seed: Array) -> Array:
    """Joint configurations of the contact path below the lifted tool poses ``idx``.

    Args:
        tool_position_m: tool0 positions of the lifted run in ``base_link`` (M, 3).
        tool_rotation: ``base_R_tool0`` of the lifted run (M, 3, 3).
        idx: Samples to map.
        lift_m: Height of the lifted run above the contact path, m.
        solve_ik: Inverse kinematics, seeded with the previous solution.
        q_seed: Contact configuration at the start of the path (first seed).

    Returns:
        ``q (len(idx), n)``, rad.
    """
    seed = np.asarray(q_seed, dtype=np.float64)
    q_c = np.zeros((len(idx), seed.size))
    for j, k in enumerate(idx):
        target = np.eye(4)
        target[:3, :3] = tool_rotation[k]
        target[:3, 3] = tool_position_m[k] - np.array([0.0, 0.0, lift_m])
        seed = np.asarray(solve_ik(target, seed))
        q_c[j] = seed
    return q_c


def calibration_table(q_rad: Array, r_nm: Array, tool_position_m: Array, tool_rotation: Array,
                      *, lift_m: float, smoothing_s: float, gain_per_s: float, dt_s: float,
                      solve_ik: IkSolve, q_seed: Array, sample_s: float = 0.01,
                      ripple_cycles_per_rad: Array | None = None) -> tuple[Array, Array]:
    """Compensation table of a free-space calibration run, mapped onto the contact path.

    The residual is smoothed (:func:`smoothed_residual`); every ``sample_s`` the recorded
    tool pose is lowered by ``lift_m`` and solved by ``solve_ik`` (seeded with the previous
    solution) for the joint configuration of the contact run at the same point of the path
    (:func:`contact_configurations`); the table holds those configurations with the
    smoothed residual, plus the identified ripple evaluated there (module docstring).

    Args:
        q_rad: Joint positions of the lifted run (M, n), rad.
        r_nm: Observer residual of the lifted run (M, n), N m.
        tool_position_m: tool0 positions of the lifted run (M, 3), m.
        tool_rotation: ``base_R_tool0`` of the lifted run (M, 3, 3).
        lift_m: Its height above the contact path, m.
        smoothing_s: Moving-average length, s.
        gain_per_s: K_I of its observer, 1/s.
        dt_s: Control period (sample period of the recording), s.
        solve_ik: Inverse kinematics of the robot.
        q_seed: Contact configuration at the start of the path.
        sample_s: Table spacing in time, s.
        ripple_cycles_per_rad: Ripple harmonic per joint radian ``w`` (6,) (harmonic per
            motor revolution times reduction ratio), or None (no ripple model).

    Returns:
        ``(q_samples_rad (K, n), tau_nm (K, n))``.
    """
    q_lift = np.asarray(q_rad, dtype=np.float64)
    r, coef = smoothed_residual(q_lift, r_nm, smoothing_s=smoothing_s, gain_per_s=gain_per_s,
                                dt_s=dt_s, ripple_cycles_per_rad=ripple_cycles_per_rad)
    idx = table_sample_indices(len(r), sample_s, dt_s)
    q_c = contact_configurations(tool_position_m, tool_rotation, idx, lift_m, solve_ik,
                                 q_seed)
    tau = r[idx]
    if coef is not None and ripple_cycles_per_rad is not None:
        tau = tau + ripple_torque(q_c, coef, np.asarray(ripple_cycles_per_rad))
    return q_c, tau
