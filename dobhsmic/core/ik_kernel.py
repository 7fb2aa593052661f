"""The damped-least-squares IK of :class:`dobhsmic.core.ik.IKSolver` as one compiled call.

:func:`ik_solve` runs the solver's loop (:mod:`dobhsmic.core.ik`) on a
:class:`dobhsmic.core.chain_kinematics.SerialChain`: at each iterate the tool pose and Jacobian
(:func:`dobhsmic.core.chain_kinematics.fk_jacobian_into`), the error ``e = log6(T^-1 T_t)``,
the convergence test (``|p_t - p|`` and ``|e_w|`` against the tolerances), the step
``dq = J^T (J J^T + lambda^2 I)^-1 e`` with the joint limits and the step limit relative to
the seed. It stops with the solver's statuses, and hands the solve back
(:data:`FALLBACK`) when an error exceeds :data:`SMALL_ERROR`, where the solver maps the
Jacobian through ``Jlog6`` (start-up and re-anchoring, not the 1 kHz warm starts); the caller
then runs the Python loop, so the two paths give the same result. The seed must already be
within the joint limits (the caller clamps it). Agreement with the Python loop:
``test/test_ik_kernel.py`` (1e-12).

Layouts: ``params = [max_step, tol_m, tol_rad, damping]``; ``out = [q (n) | position error |
orientation error | iterations]``.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from dobhsmic.core.chain_kinematics import fk_jacobian_into
from dobhsmic.core.jit import njit
from dobhsmic.core.small_math import log6_into, spd_solve_into

Array = NDArray[np.float64]

CONVERGED, MAX_ITERATIONS, STEP_LIMITED, SINGULAR, FALLBACK = 0, 1, 2, 3, 4


@njit('int64(int64)')
def work_size(n: int) -> int:
    """Length of the scratch vector of :func:`ik_solve` for ``n`` joints."""
    return (n + 5) * 6 + 16 + 6 * n + 102
SMALL_ERROR = 1e-3
"""Above this ``|e|`` the solver uses ``Jlog6`` (the Python loop, :data:`FALLBACK`)."""


@njit('int64(float64[:, :, ::1], float64[:, ::1], int64[::1], float64[:, ::1], int64, '
      'float64[:, :], float64[:], float64[::1], float64[::1], float64[::1], int64, '
      'float64[::1], float64[::1])')
def ik_solve(placements: Array, axes: Array, axis_index: NDArray[np.int64], tool: Array,
             support: int, target: Array, seed: Array, lower: Array, upper: Array,
             params: Array, max_iterations: int, work: Array, out: Array) -> int:
    """Solve ``T(q) = target`` from ``seed`` (module docstring).

    Args:
        placements: Chain constants (:class:`dobhsmic.core.chain_kinematics.SerialChain`).
        axes: Chain constants.
        axis_index: Chain constants.
        tool: Chain constants.
        support: Chain constants.
        target: ``base_T_tool`` target (4, 4).
        seed: Warm start (n,), within the limits.
        lower: Lower joint limits incl. margin (n,).
        upper: Upper joint limits incl. margin (n,).
        params: ``[max_step, tol_m, tol_rad, damping]``.
        max_iterations: Iteration limit.
        work: Scratch (:func:`work_size`).
        out: Written: ``[q | position error | orientation error | iterations]`` (n + 3).

    Returns:
        :data:`CONVERGED`, :data:`MAX_ITERATIONS`, :data:`STEP_LIMITED`, :data:`SINGULAR` or
        :data:`FALLBACK` (``out`` is then undefined).
    """
    n = seed.shape[0]
    max_step, tol_m, tol_rad, damping = params[0], params[1], params[2], params[3]
    if work.shape[0] < work_size(n):
        raise ValueError('ik_solve: expected work_size(n) scratch')
    a = 0
    fk_work = work[a:a + (n + 5) * 6].reshape((n + 5, 6))
    a += (n + 5) * 6
    pose = work[a:a + 16].reshape((4, 4))
    a += 16
    jac = work[a:a + 6 * n].reshape((6, n))
    a += 6 * n
    jjt = work[a:a + 36].reshape((6, 6))
    chol = work[a + 36:a + 72].reshape((6, 6))
    rdt = work[a + 72:a + 81].reshape((3, 3))
    e2 = work[a + 81:a + 87].reshape((6, 1))
    y2 = work[a + 87:a + 93].reshape((6, 1))
    err = work[a + 93:a + 99]
    dp = work[a + 99:a + 102]
    q = out[0:n]
    for i in range(n):
        q[i] = seed[i]
    status = MAX_ITERATIONS
    iterations = 0
    pos_err = 0.0
    rot_err = 0.0
    while True:
        fk_jacobian_into(placements, axes, axis_index, tool, support, q, fk_work, pose, jac)
        # delta = T^-1 T_t: R^T R_t, R^T (p_t - p)
        for r in range(3):
            v = 0.0
            for k in range(3):
                v += pose[k, r] * (target[k, 3] - pose[k, 3])
            dp[r] = v
            for c in range(3):
                w = 0.0
                for k in range(3):
                    w += pose[k, r] * target[k, c]
                rdt[r, c] = w
        log6_into(rdt, dp, err)
        pos_err = math.sqrt(dp[0] * dp[0] + dp[1] * dp[1] + dp[2] * dp[2])
        rot_err = math.sqrt(err[3] * err[3] + err[4] * err[4] + err[5] * err[5])
        if pos_err <= tol_m and rot_err <= tol_rad:
            status = CONVERGED
            break
        if iterations >= max_iterations or status == STEP_LIMITED:
            break
        norm = 0.0
        for i in range(6):
            norm += err[i] * err[i]
        if math.sqrt(norm) > SMALL_ERROR:
            return FALLBACK
        for r in range(6):
            for c in range(6):
                v = 0.0
                for k in range(n):
                    v += jac[r, k] * jac[c, k]
                jjt[r, c] = v + (damping if r == c else 0.0)
            e2[r, 0] = err[r]
        if not spd_solve_into(jjt, e2, chol, y2):
            status = SINGULAR
            break
        largest = 0.0
        for k in range(n):
            v = 0.0
            for r in range(6):
                v += jac[r, k] * y2[r, 0]
            qk = q[k] + v
            qk = lower[k] if qk < lower[k] else (upper[k] if qk > upper[k] else qk)
            q[k] = qk
            d = abs(qk - seed[k])
            if d > largest:
                largest = d
        iterations += 1
        if largest > max_step:
            scale = max_step * (1.0 - 1e-12) / largest
            for k in range(n):
                q[k] = seed[k] + (q[k] - seed[k]) * scale
            status = STEP_LIMITED
    out[n] = pos_err
    out[n + 1] = rot_err
    out[n + 2] = iterations
    return status
