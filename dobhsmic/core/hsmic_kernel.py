"""One HSMIC cycle as a compiled kernel: the arithmetic of :meth:`HsmicController.update`.

Steps 1-8 of :mod:`dobhsmic.core.hsmic` in one call (no numpy temporaries):

1-4. ``x = [R_d^T (p - p_d), log3(R_rel), R_rel v, R_rel w, xdot_d, xddot_d, F_hat, z, 1]``,
     ``y = G x`` with the (30, 37) linear-stage matrix: ``z_dot, s, v_eq_rel, a_eq_rel, e_f``;
5-6. ``[m0 | K] = M_x^-1 [U^-1 (D s + eps sw(s)), C_x U^-1]`` with rows scaled by ``U``,
     ``f0 = a_eq_rel + K (v_eq_rel - w) - m0``, Heun: ``w+ = w + dT (f0 - dT/2 K f0)``;
7.   ``w+`` clamped to ``+-ramp * limit``, ``X_A = w+ dT / u``;
8.   ``z+ = z + dT z_dot``.

The result agrees with the numpy form to rounding (``test/test_hsmic_kernel.py``, 1e-12);
the reference numpy implementation is ``test/hsmic_reference.py``.

Layouts (:class:`HsmicKernelData`): ``params = [D | phi | 1/u | u | limit | dT/u]`` (36)
then ``eps, dT``; ``state = [z | w]`` (12, updated in place); ``out = [X_A | e_f | s |
z]`` (24; ``z`` as it was before the update).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from dobhsmic.core.jit import njit
from dobhsmic.core.small_math import log3_into, spd_solve_into

Array = NDArray[np.float64]

OUT_SIZE = 24
STATUS_OK, STATUS_NOT_SPD = 0, -1
# Scratch layout: x (37), y (30), log3 (3), R_rel (9), rhs (6 x 7), solution (6 x 7),
# Cholesky factor (6 x 6), f0 (6).
WORK_SIZE = 37 + 30 + 3 + 9 + 42 + 42 + 36 + 6


@dataclass
class HsmicKernelData:
    """The constant and persistent arrays of one controller's kernel.

    Attributes:
        stage: The (30, 37) linear-stage matrix (:func:`dobhsmic.core.hsmic.linear_stage_matrix`).
        params: Gains and limits (module docstring).
        state: ``[z | w]`` (12), written by the kernel.
        work: Scratch of the kernel (:data:`WORK_SIZE`).
    """

    stage: Array
    params: Array
    state: Array
    work: Array


def make_kernel_data(stage: Array, d: Array, phi: Array, u: Array, limit: Array,
                     eps: float, dt_s: float) -> HsmicKernelData:
    """Pack the controller's constants for :func:`hsmic_step`.

    Args:
        stage: Linear-stage matrix (30, 37).
        d: Sliding gain D (6,).
        phi: Boundary layer per axis (6,), 0 = sign.
        u: Unit scale ``[u, u, u, 1, 1, 1]``.
        limit: Adjustment speed limit in controller units (6,).
        eps: Switching gain epsilon.
        dt_s: Control period, s.

    Returns:
        The kernel data (state zero).
    """
    params = np.concatenate([d, phi, 1.0 / u, u, limit, dt_s / u, [eps, dt_s]])
    return HsmicKernelData(np.ascontiguousarray(stage, dtype=np.float64), params,
                           np.zeros(12), np.zeros(WORK_SIZE))


@njit('int64(float64[:, ::1], float64[::1], float64[::1], float64[::1], float64[:, :], '
      'float64[:, :], float64[:], float64[:], float64[:], float64[:], float64[:, :], '
      'float64[:, :], float64, boolean, float64[::1])')
def hsmic_step(stage: Array, params: Array, state: Array, work: Array, pose_d: Array,
               pose: Array, twist: Array, ref_twist: Array, ref_accel: Array, f_hat: Array,
               m_x: Array, c_x: Array, ramp: float, waiting: bool, out: Array) -> int:
    """One controller cycle (module docstring); writes ``out`` and ``state``.

    Args:
        stage: Linear-stage matrix (30, 37).
        params: Packed gains (module docstring).
        state: ``[z | w]`` (12), updated unless ``waiting``.
        work: Scratch.
        pose_d: Desired ``base_T_tool0`` (4, 4).
        pose: Measured ``base_T_tool0`` (4, 4).
        twist: Measured twist ``J dq`` (6,), actual tool0 axes.
        ref_twist: Reference twist (6,).
        ref_accel: Reference acceleration (6,).
        f_hat: Wrench estimate on the robot (6,).
        m_x: Cartesian inertia (6, 6), SI.
        c_x: Cartesian Coriolis matrix (6, 6), SI.
        ramp: Start-up ramp factor in [0, 1].
        waiting: Start-up phase ``waiting`` (no adjustment; ``z`` and ``w`` are reset first).
        out: Written: ``[X_A | e_f | s | z]`` (24).

    Returns:
        :data:`STATUS_OK`, or :data:`STATUS_NOT_SPD` when ``M_x`` is not positive definite
        (``out`` and ``state`` unchanged then).
    """
    if work.shape[0] < WORK_SIZE or stage.shape[0] != 30 or stage.shape[1] != 37:
        raise ValueError('hsmic_step: expected WORK_SIZE scratch and a (30, 37) stage matrix')
    if waiting:
        for i in range(12):
            state[i] = 0.0
    x = work[0:37]
    y = work[37:67]
    rot = work[67:70]
    # Step 1 input, with R_rel = R_d^T R (the measured twist into the desired axes).
    r_rel = work[70:79].reshape((3, 3))
    for i in range(3):
        dp = 0.0
        for k in range(3):
            dp += pose_d[k, i] * (pose[k, 3] - pose_d[k, 3])
        x[i] = dp
        for j in range(3):
            v = 0.0
            for k in range(3):
                v += pose_d[k, i] * pose[k, j]
            r_rel[i, j] = v
    log3_into(r_rel, rot)
    for i in range(3):
        x[3 + i] = rot[i]
        lin = 0.0
        ang = 0.0
        for k in range(3):
            lin += r_rel[i, k] * twist[k]
            ang += r_rel[i, k] * twist[3 + k]
        x[6 + i] = lin
        x[9 + i] = ang
    for i in range(6):
        x[12 + i] = ref_twist[i]
        x[18 + i] = ref_accel[i]
        x[24 + i] = f_hat[i]
        x[30 + i] = state[i]
    x[36] = 1.0
    for r in range(30):
        v = 0.0
        for c in range(37):
            v += stage[r, c] * x[c]
        y[r] = v
    for i in range(6):
        out[6 + i] = y[24 + i]          # e_f
        out[12 + i] = y[6 + i]          # s
        out[18 + i] = state[i]          # z before the update
    if waiting:
        for i in range(6):
            out[i] = 0.0
        return STATUS_OK
    eps, dt = params[36], params[37]
    rhs = work[79:121].reshape((6, 7))
    sol = work[121:163].reshape((6, 7))
    chol = work[163:199].reshape((6, 6))
    for i in range(6):
        s = y[6 + i]
        phi = params[6 + i]
        if phi > 0.0:
            sw = min(max(s / phi, -1.0), 1.0)
        else:
            sw = 1.0 if s > 0.0 else (-1.0 if s < 0.0 else 0.0)
        rhs[i, 0] = (params[i] * s + eps * sw) * params[12 + i]
        for j in range(6):
            rhs[i, 1 + j] = c_x[i, j] * params[12 + j]
    if not spd_solve_into(m_x, rhs, chol, sol):
        return STATUS_NOT_SPD
    f0 = work[199:205]
    for i in range(6):
        ui = params[18 + i]
        v = 0.0
        for j in range(6):
            v += sol[i, 1 + j] * ui * (y[12 + j] - state[6 + j])
        f0[i] = y[18 + i] + v - sol[i, 0] * ui
    for i in range(6):
        ui = params[18 + i]
        v = 0.0
        for j in range(6):
            v += sol[i, 1 + j] * ui * f0[j]
        w_new = state[6 + i] + dt * (f0[i] - 0.5 * dt * v)
        lim = ramp * params[24 + i]
        w_new = min(max(w_new, -lim), lim)
        state[6 + i] = w_new
        out[i] = w_new * params[30 + i]
        state[i] = state[i] + dt * y[i]
    return STATUS_OK
