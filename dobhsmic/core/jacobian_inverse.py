"""The damped inverse of the tool Jacobian: one implementation, one fast path.

With ``s_min`` the smallest singular value of ``J`` and ``s_thr`` the threshold
(:attr:`dobhsmic.core.dynamics.RobotDynamics.singular_value_threshold`),

    J^+ = J^T (J J^T + lambda^2 I)^-1,
    lambda^2 = damping * (1 - (s_min / s_thr)^2)   if s_min < s_thr, else 0,

so away from singularities ``J^+ = J^-1`` exactly, and the damping grows smoothly to its
maximum ``damping`` (the value added to the diagonal of ``J J^T`` at an exact singularity,
in units of singular value squared) as the pose approaches one. The singular values come
from the eigenvalues of the symmetric ``J J^T`` (one LAPACK call).

Fast path (:func:`invert_jacobian`): for a square ``J`` the LU inverse and the rigorous bound
``s_min >= 1 / ||J^-1||_F``; when that bound clears the threshold no damping applies and
``J^-1`` is exact, and the singular values (which the control loop never reads) are left to
first access. Otherwise the damped formula above is solved with one Cholesky factorisation.
A non-square ``J`` (a redundant arm) always takes the damped formula.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.linalg import lapack

from dobhsmic.core.errors import ModelError, check_vector

Array = NDArray[np.float64]

_dgetrf = lapack.dgetrf
_dgetri = lapack.dgetri
_dposv = lapack.dposv


def singular_value_extremes(jacobian: Array) -> tuple[float, float]:
    """Return ``(sigma_min, sigma_max)`` of ``J`` from the eigenvalues of ``J J^T``.

    Args:
        jacobian: Jacobian (6, n).

    Returns:
        The smallest and largest singular value (``sigma_min`` is 0 at a singularity).

    Raises:
        ModelError: When LAPACK fails.
    """
    return _extremes(jacobian.dot(jacobian.T))


def _extremes(jjt: Array) -> tuple[float, float]:
    w, info = lapack.dsyevd(jjt, compute_v=0, lower=1)[0::2]
    if info != 0:
        raise ModelError(f'eigenvalues of J J^T: expected LAPACK info 0, got {info}')
    e_min = float(w[0])
    return (math.sqrt(e_min) if e_min > 0.0 else 0.0), math.sqrt(max(float(w[-1]), 0.0))


def damping_for(sigma_min: float, damping: float, threshold: float) -> float:
    """The ``lambda^2`` of the module docstring for a smallest singular value ``sigma_min``."""
    if sigma_min >= threshold:
        return 0.0
    ratio = sigma_min / threshold
    return damping * (1.0 - ratio * ratio)


class JacobianInverse:
    """``J^+`` and its transpose at one configuration, with the singular-value diagnostics.

    Built by :func:`invert_jacobian`. ``J_inv`` (n, 6) maps a twist to joint velocities,
    ``J_inv_T`` (6, n) a joint torque to a wrench (eq. 11). Read-only by convention.

    Attributes:
        J: The Jacobian (6, n) that was inverted.
        J_inv: ``J^+`` (n, 6) (``J^-1`` away from singularities).
        J_inv_T: Its transpose (6, n).
    """

    __slots__ = ('J', 'J_inv', 'J_inv_T', '_sv', '_damping')

    def __init__(self, jacobian: Array, j_inv: Array, j_inv_t: Array,
                 singular_values: tuple[float, float] | None, damping_applied: float) -> None:
        self.J = jacobian
        self.J_inv = j_inv
        self.J_inv_T = j_inv_t
        self._sv = singular_values
        self._damping = damping_applied

    def _singular_values(self) -> tuple[float, float]:
        if self._sv is None:
            self._sv = singular_value_extremes(self.J)
        return self._sv

    @property
    def sigma_min(self) -> float:
        """Smallest singular value of ``J``."""
        return self._singular_values()[0]

    @property
    def condition_number(self) -> float:
        """``sigma_max / sigma_min`` of ``J`` (``inf`` if singular)."""
        sigma_min, sigma_max = self._singular_values()
        return sigma_max / sigma_min if sigma_min > 0.0 else math.inf

    @property
    def damping_applied(self) -> float:
        """The ``lambda^2`` actually used (0 away from singularities)."""
        return self._damping

    def wrench_from_joint_torque(self, tau_nm: ArrayLike) -> Array:
        """Map a joint torque to a tool wrench, ``J^+T tau`` (eq. 11).

        Args:
            tau_nm: Joint torques (n,), N m.

        Returns:
            Wrench (6,) about the tool origin in tool axes.
        """
        tau = check_vector('tau_nm', tau_nm, self.J_inv_T.shape[1])
        return np.asarray(self.J_inv_T.dot(tau))


def invert_jacobian(jacobian: Array, damping: float, threshold: float) -> JacobianInverse:
    """``J^+`` with the adaptive damping of the module docstring (LU fast path first).

    Args:
        jacobian: Jacobian (6, n), float64.
        damping: Maximum ``lambda^2`` (>= 0), reached at an exact singularity.
        threshold: Singular value below which damping starts (> 0).

    Returns:
        The :class:`JacobianInverse`.

    Raises:
        ModelError: When the damped system cannot be factorised (``damping == 0`` at an exact
            singularity).
    """
    if jacobian.shape[0] == jacobian.shape[1]:
        lu, piv, info = _dgetrf(jacobian)
        if info == 0:
            inv, info = _dgetri(lu, piv)
            flat = inv.ravel()
            if info == 0 and flat.dot(flat) * threshold * threshold <= 1.0:
                return JacobianInverse(jacobian, inv, inv.T, None, 0.0)
    return damped_inverse(jacobian, damping, threshold)


def damped_inverse(jacobian: Array, damping: float, threshold: float) -> JacobianInverse:
    """``J^+ = J^T (J J^T + lambda^2 I)^-1`` from the singular values (no fast path).

    Args:
        jacobian: Jacobian (6, n).
        damping: Maximum ``lambda^2`` (>= 0).
        threshold: Singular value below which damping starts (> 0).

    Returns:
        The :class:`JacobianInverse` (singular values computed).

    Raises:
        ModelError: When the damped system cannot be factorised.
    """
    jjt = jacobian.dot(jacobian.T)
    sigma_min, sigma_max = _extremes(jjt)
    lam_sq = damping_for(sigma_min, damping, threshold)
    if lam_sq > 0.0:
        jjt[np.diag_indices(jjt.shape[0])] += lam_sq
    _, x, info = _dposv(jjt, jacobian)
    if info != 0:
        raise ModelError(
            f'damped inverse: expected a non-singular Jacobian or damping > 0, got '
            f'sigma_min={sigma_min:.3g} with damping={damping!r}')
    return JacobianInverse(jacobian, x.T, x, (sigma_min, sigma_max), lam_sq)
