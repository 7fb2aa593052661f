"""Compiled small dense math of the 1 ms loop: SO(3) log/exp, SPD solves, matrix products.

Helpers for the kernels of :mod:`dobhsmic.core.hsmic_kernel` (and the other per-cycle
kernels): plain loops over float64 arrays, compiled with :func:`dobhsmic.core.jit.njit`.
They agree with Pinocchio's ``log3``/``exp3`` and LAPACK's ``dposv`` to rounding
(``test/test_small_math.py``: 1e-14 on unit-scale inputs), not bitwise: the order of the
floating-point operations differs.

* :func:`log3_into`: the rotation vector of ``R`` (``|w| < pi``), from ``theta =
  atan2(|vee(R - R^T)| / 2, (tr R - 1) / 2)``, ``w = theta / (2 sin theta) vee(R - R^T)``
  (series ``(1 + theta^2 / 6) / 2`` below 1e-4 rad); within 0.01 rad of pi, where the
  antisymmetric part vanishes, from the symmetric part ``(R + R^T) / 2 - cos theta I =
  (1 - cos theta) a a^T`` with the sign of the antisymmetric part.
* :func:`exp3_into`: Rodrigues' formula (series below 1e-4 rad).
* :func:`log6_into`: the twist ``[v; w]`` of an SE(3) element, ``w = log3(R)``,
  ``v = alpha p - w x p / 2 + beta (w . p) w`` with ``alpha = (theta/2) cot(theta/2)`` and
  ``beta = (1 - alpha) / theta^2`` (series below 0.02 rad, where the closed form cancels).
* :func:`spd_solve_into`: ``A X = B`` for a symmetric positive definite ``A`` by Cholesky,
  reading the upper triangle of ``A`` (as ``dposv`` does).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from dobhsmic.core.jit import njit

Array = NDArray[np.float64]
_SMALL_ANGLE = 1e-4
_NEAR_PI = 1e-2
_SERIES_LOG6 = 0.02


@njit('void(float64[:, :], float64[:])')
def log3_into(r: Array, out: Array) -> None:
    """Rotation vector of the rotation matrix ``r`` (3, 3) into ``out`` (3,), rad.

    Args:
        r: A rotation matrix (any 2-D layout).
        out: Written: ``w`` with ``exp3(w) = r`` and ``|w| <= pi``.
    """
    vx = r[2, 1] - r[1, 2]
    vy = r[0, 2] - r[2, 0]
    vz = r[1, 0] - r[0, 1]
    c = 0.5 * (r[0, 0] + r[1, 1] + r[2, 2] - 1.0)
    s = 0.5 * math.sqrt(vx * vx + vy * vy + vz * vz)
    theta = math.atan2(s, c)
    if theta < math.pi - _NEAR_PI:
        k = 0.5 * (1.0 + theta * theta / 6.0) if theta < _SMALL_ANGLE else 0.5 * theta / s
        out[0] = k * vx
        out[1] = k * vy
        out[2] = k * vz
        return
    # Near pi: (R + R^T) / 2 - c I = (1 - c) a a^T; its column of largest diagonal gives the
    # axis a, the antisymmetric part (2 sin(theta) a) its sign.
    big = 0
    for i in range(1, 3):
        if r[i, i] > r[big, big]:
            big = i
    scale = 1.0 / math.sqrt((r[big, big] - c) * (1.0 - c))
    dot = 0.0
    for i in range(3):
        col = r[big, big] - c if i == big else 0.5 * (r[i, big] + r[big, i])
        out[i] = col * scale
    dot = out[0] * vx + out[1] * vy + out[2] * vz
    sign = -theta if dot < 0.0 else theta
    for i in range(3):
        out[i] *= sign


@njit('void(float64[:, :], float64[:], float64[:])')
def log6_into(r: Array, p: Array, out: Array) -> None:
    """Twist ``[v; w]`` (6,) of the rigid transform ``(r, p)`` (module docstring).

    Args:
        r: Rotation (3, 3).
        p: Translation (3,).
        out: Written: ``[v; w]`` (6,).
    """
    w = out[3:6]
    log3_into(r, w)
    t2 = w[0] * w[0] + w[1] * w[1] + w[2] * w[2]
    t = math.sqrt(t2)
    if t < _SERIES_LOG6:           # the closed form cancels badly for small angles
        alpha = 1.0 - t2 / 12.0 - t2 * t2 / 720.0 - t2 * t2 * t2 / 30240.0
        beta = 1.0 / 12.0 + t2 / 720.0 + t2 * t2 / 30240.0
    else:
        st, ct = math.sin(t), math.cos(t)
        alpha = t * st / (2.0 * (1.0 - ct))
        beta = 1.0 / t2 - st / (2.0 * t * (1.0 - ct))
    wp = w[0] * p[0] + w[1] * p[1] + w[2] * p[2]
    out[0] = alpha * p[0] - 0.5 * (w[1] * p[2] - w[2] * p[1]) + beta * wp * w[0]
    out[1] = alpha * p[1] - 0.5 * (w[2] * p[0] - w[0] * p[2]) + beta * wp * w[1]
    out[2] = alpha * p[2] - 0.5 * (w[0] * p[1] - w[1] * p[0]) + beta * wp * w[2]


@njit('void(float64[:], float64[:, :])')
def exp3_into(w: Array, out: Array) -> None:
    """Rotation matrix ``exp([w]x)`` (Rodrigues) of the rotation vector ``w`` (3,) into ``out``.

    Args:
        w: Rotation vector (3,), rad.
        out: Written: the rotation matrix (3, 3).
    """
    x, y, z = w[0], w[1], w[2]
    t2 = x * x + y * y + z * z
    t = math.sqrt(t2)
    if t < _SMALL_ANGLE:
        a = 1.0 - t2 / 6.0
        b = 0.5 - t2 / 24.0
        c = 1.0 - 0.5 * t2
    else:
        a = math.sin(t) / t
        b = (1.0 - math.cos(t)) / t2
        c = math.cos(t)
    out[0, 0] = c + b * x * x
    out[1, 1] = c + b * y * y
    out[2, 2] = c + b * z * z
    out[0, 1] = b * x * y - a * z
    out[1, 0] = b * x * y + a * z
    out[0, 2] = b * x * z + a * y
    out[2, 0] = b * x * z - a * y
    out[1, 2] = b * y * z - a * x
    out[2, 1] = b * y * z + a * x


@njit('boolean(float64[:, :], float64[:, :], float64[:, :], float64[:, :])')
def spd_solve_into(a: Array, b: Array, work: Array, x: Array) -> bool:
    """Solve ``a x = b`` for a symmetric positive definite ``a`` (Cholesky, upper triangle).

    Args:
        a: The matrix (n, n); only ``a[i, j]`` with ``i <= j`` are read.
        b: Right-hand sides (n, k).
        work: Scratch (n, n): the Cholesky factor.
        x: Written: the solution (n, k) (may not alias ``b``).

    Returns:
        False when ``a`` is not positive definite (``x`` is then undefined).
    """
    n = a.shape[0]
    k = b.shape[1]
    for j in range(n):
        d = a[j, j]
        for p in range(j):
            d -= work[j, p] * work[j, p]
        if not d > 0.0:
            return False
        d = math.sqrt(d)
        work[j, j] = d
        for i in range(j + 1, n):
            v = a[j, i]
            for p in range(j):
                v -= work[i, p] * work[j, p]
            work[i, j] = v / d
    for c in range(k):
        for i in range(n):                 # L y = b
            v = b[i, c]
            for p in range(i):
                v -= work[i, p] * x[p, c]
            x[i, c] = v / work[i, i]
        for i in range(n - 1, -1, -1):     # L^T x = y
            v = x[i, c]
            for p in range(i + 1, n):
                v -= work[p, i] * x[p, c]
            x[i, c] = v / work[i, i]
    return True


@njit('void(float64[:, :], float64[:, :], float64[:, :], float64[:, :], float64[:, ::1], '
      'float64[:, ::1], float64[:, ::1])')
def cartesian_matrices_into(m: Array, c_r: Array, j_dot: Array, j_inv: Array, work: Array,
                            m_x: Array, c_x: Array) -> None:
    """Eq. 6 matrices ``M_x = J^+T M J^+`` and ``C_x = J^+T (C_r - M J^+ J_dot) J^+``.

    Args:
        m: Joint mass matrix (n, n).
        c_r: Joint Coriolis matrix (n, n).
        j_dot: Jacobian time derivative (6, n).
        j_inv: ``J^+`` (n, 6).
        work: Scratch (n, 6 + n + 6).
        m_x: Written: (6, 6).
        c_x: Written: (6, 6).
    """
    n = m.shape[0]
    mj = work[:, 0:6]                 # M J^+  (n, 6)
    inner = work[:, 6:6 + n]          # C_r - M J^+ J_dot  (n, n)
    right = work[:, 6 + n:12 + n]     # inner J^+  (n, 6)
    for i in range(n):
        for j in range(6):
            v = 0.0
            for k in range(n):
                v += m[i, k] * j_inv[k, j]
            mj[i, j] = v
    for i in range(n):
        for j in range(n):
            v = 0.0
            for k in range(6):
                v += mj[i, k] * j_dot[k, j]
            inner[i, j] = c_r[i, j] - v
    for i in range(n):
        for j in range(6):
            v = 0.0
            for k in range(n):
                v += inner[i, k] * j_inv[k, j]
            right[i, j] = v
    for i in range(6):
        for j in range(6):
            a = 0.0
            b = 0.0
            for k in range(n):
                a += j_inv[k, i] * mj[k, j]
                b += j_inv[k, i] * right[k, j]
            m_x[i, j] = a
            c_x[i, j] = b
