"""Motor torque-ripple identification from a sensor-free run (no F/T sensor, no simulator).

A servo motor's torque ripple is periodic in the motor angle: harmonic ``order`` per motor
revolution (a datasheet figure, 6 for the 3-phase AC servos of this arm), so on joint ``j``
it is ``a_j sin(w_j q_j) + b_j cos(w_j q_j)`` with ``w_j = order * N_j`` cycles per joint
radian (``N_j`` the reduction ratio). :func:`ripple_fit` identifies ``(a, b)`` from the
residual of a momentum observer recorded during a motion; :func:`ripple_torque` evaluates it.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from dobhsmic.core.filters import moving_average, observer_lowpass

Array = NDArray[np.float64]


def ripple_cycles_per_rad(order: int, reduction_ratio: ArrayLike) -> Array | None:
    """Ripple cycles per joint radian: ripple order per motor revolution times reduction ratio.

    Args:
        order: Ripple harmonic per motor revolution (a motor datasheet figure); 0 or less
            means no ripple model.
        reduction_ratio: Reduction ratio per joint (6,), e.g. from the URDF transmissions
            (:func:`dobhsmic.core.urdf_drives.read_transmissions`).

    Returns:
        ``w`` per joint (6,), rad/rad, or None when ``order <= 0``.
    """
    if order <= 0:
        return None
    return np.asarray(float(order) * np.asarray(reduction_ratio, dtype=np.float64),
                      dtype=np.float64)


def ripple_fit(q_rad: Array, r_nm: Array, cycles_per_rad: Array, gain_per_s: float,
               n_avg: int, k_start: int = 0, min_highpass: float = 0.25, *,
               dt_s: float) -> Array:
    """Identify the position-periodic torque ripple ``a sin(w q) + b cos(w q)`` per joint.

    ``w = cycles_per_rad`` (the ripple harmonic per motor revolution times the reduction
    ratio, rad/rad). The residual ``r`` of the observer (gain ``gain_per_s``) and the two
    regressors passed through the same observer filter are high-passed by the same moving
    average (``n_avg`` samples), so the slow model error drops out; ``(a, b)`` come from a
    least-squares fit over the samples from ``k_start`` on. A joint whose ripple is too slow
    to be told apart from the slow model error (less than ``min_highpass`` of its
    regressors' variance passes the high-pass) keeps ``(0, 0)``.

    Args:
        q_rad: Joint positions of the run (M, 6), rad.
        r_nm: Observer residual of the run (M, 6), N m.
        cycles_per_rad: ``w`` per joint (6,); 0 disables a joint.
        gain_per_s: K_I of the run's observer (all joints), 1/s.
        n_avg: Moving-average length of the high-pass, samples.
        k_start: First sample used (skips the observer's start transient).
        min_highpass: Least fraction of the regressor variance the high-pass must keep.
        dt_s: Sample period of the run (the control period), s.

    Returns:
        ``coef`` (6, 2): ``a`` (sine) and ``b`` (cosine) per joint, N m.
    """
    coef = np.zeros((q_rad.shape[1], 2))
    for j, w in enumerate(np.asarray(cycles_per_rad, dtype=np.float64)):
        if w <= 0.0:
            continue
        phase = w * q_rad[:, j]
        reg = np.column_stack([np.sin(phase), np.cos(phase)])
        reg = observer_lowpass(reg, gain_per_s, dt_s)
        reg_hp = (reg - moving_average(reg, n_avg))[k_start:]
        spread = reg[k_start:] - reg[k_start:].mean(axis=0)
        total = float(np.sum(spread * spread))
        if total <= 0.0 or float(np.sum(reg_hp * reg_hp)) < min_highpass * total:
            continue
        r_j = r_nm[:, j:j + 1]
        r_hp = (r_j - moving_average(r_j, n_avg))[k_start:, 0]
        gram = reg_hp.T.dot(reg_hp)
        if np.linalg.cond(gram) > 1e8:
            continue
        coef[j] = np.linalg.solve(gram, reg_hp.T.dot(r_hp))
    return coef


def ripple_torque(q_rad: Array, coef: Array, cycles_per_rad: Array) -> Array:
    """Ripple torques ``a sin(w q) + b cos(w q)`` at joint samples (M, 6), N m.

    Args:
        q_rad: Joint positions (M, 6), rad.
        coef: ``(a, b)`` per joint (6, 2) from :func:`ripple_fit`, N m.
        cycles_per_rad: ``w`` per joint (6,), rad/rad.

    Returns:
        The ripple torque per sample and joint (M, 6), N m.
    """
    phase = np.asarray(q_rad) * np.asarray(cycles_per_rad)[None, :]
    return np.asarray(coef[:, 0] * np.sin(phase) + coef[:, 1] * np.cos(phase))
