"""What one dynamics pass gives: joint-space terms (eq. 1) and the tool-frame terms (eq. 6).

Both are produced by :class:`dobhsmic.core.dynamics.RobotDynamics`; they hold arrays only (no
Pinocchio data), so they stay valid whatever runs after them.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from dobhsmic.core.errors import InputError
from dobhsmic.core.jacobian_inverse import JacobianInverse
from dobhsmic.core.small_math import cartesian_matrices_into

Array = NDArray[np.float64]


class JointTerms(NamedTuple):
    """Joint-space quantities at one state from one pass (fresh arrays; a named tuple).

    Attributes:
        q: Joint positions (n,), rad.
        dq: Joint velocities (n,), rad/s.
        M: Mass matrix incl. armature (n, n), kg m^2.
        C_r: Coriolis matrix with ``M_dot = C_r + C_r^T`` (n, n).
        G: Gravity torque (n,), N m.
        J: LOCAL tool Jacobian (6, n).
        J_dot: Its time derivative (6, n), or None when the pass ran without kinematics.
        pose: ``base_T_tool`` (4, 4), or None when the pass ran without kinematics.
    """

    q: Array
    dq: Array
    M: Array
    C_r: Array
    G: Array
    J: Array
    J_dot: Array | None
    pose: Array | None


class CartesianDynamics:
    """Eq. 6 terms in the tool frame: ``M_x xdd + C_x xd + G_x + F_f = T + F``.

    Built by :meth:`RobotDynamics.cartesian` (or :meth:`RobotDynamics.cartesian_from_terms`)
    from one :class:`JointTerms` and one :class:`JacobianInverse`: ``M_x`` and ``C_x`` on
    construction (one compiled kernel,
    :func:`dobhsmic.core.small_math.cartesian_matrices_into`), ``G_x``, ``F_f`` and the
    singular-value diagnostics on first access.
    Read-only by convention.

    Attributes:
        M_x: ``J^-T M J^-1`` (6, 6).
        C_x: ``J^-T (C_r - M J^-1 J_dot) J^-1`` (6, 6).

    A redundant arm (``J`` 6 x n, n > 6, joints following ``q_dot = J^+ x_dot``): ``J^-1``
    becomes the right pseudo-inverse ``J^+ = J^T A``, ``A = (J J^T + lambda^2 I)^-1``, whose
    time derivative has a null-space part, ``d/dt J^+ = -J^+ J_dot J^+ + (I - J^+ J) J_dot^T
    A``; so ``C_x`` gains ``J^+T M (I - J^+ J) J_dot^T A`` and
    ``J^+T (M q_ddot + C_r q_dot + G) = M_x x_ddot + C_x x_dot + G_x`` holds exactly
    (docs/ANY_ARM.md). With six joints that term is zero and not computed.
    """

    __slots__ = ('_terms', '_inverse', 'M_x', 'C_x', '_G_x', '_F_f', '_tau_f')

    def __init__(self, terms: JointTerms, inverse: JacobianInverse,
                 friction_torque_nm: Array | None = None) -> None:
        if terms.J_dot is None or terms.pose is None:
            raise InputError('terms: expected a pass with kinematics (J_dot and pose), got '
                             'one without')
        self._terms = terms
        self._inverse = inverse
        n = terms.M.shape[0]
        self.M_x: Array = np.empty((6, 6))
        self.C_x: Array = np.empty((6, 6))
        cartesian_matrices_into(terms.M, terms.C_r, terms.J_dot, inverse.J_inv,
                                np.empty((n, 12 + n)), self.M_x, self.C_x)
        jac = inverse.J
        if jac.shape[1] > jac.shape[0]:
            # Redundant arm: the null-space part of d/dt J^+ (class docstring).
            inv, inv_t = inverse.J_inv, inverse.J_inv_T
            jjt = jac.dot(jac.T)
            jjt[np.diag_indices(jjt.shape[0])] += inverse.damping_applied
            null = np.eye(jac.shape[1]) - inv.dot(jac)
            self.C_x = self.C_x + inv_t.dot(terms.M).dot(null).dot(
                np.linalg.solve(jjt, terms.J_dot).T)
        self._G_x: Array | None = None
        self._F_f: Array | None = None
        self._tau_f = friction_torque_nm

    @property
    def pose(self) -> Array:
        """``base_T_tool0`` (4, 4)."""
        return self._terms.pose  # type: ignore[return-value]  # checked on construction

    @property
    def J(self) -> Array:  # noqa: N802
        """LOCAL Jacobian (6, n)."""
        return self._terms.J

    @property
    def J_dot(self) -> Array:  # noqa: N802
        """d/dt of ``J`` (6, n)."""
        return self._terms.J_dot  # type: ignore[return-value]  # checked on construction

    @property
    def J_inv(self) -> Array:  # noqa: N802
        """Damped inverse ``J^+`` (n, 6) (equals ``J^-1`` away from singularities)."""
        return self._inverse.J_inv

    @property
    def M(self) -> Array:  # noqa: N802
        """Joint mass matrix (n, n)."""
        return self._terms.M

    @property
    def C_r(self) -> Array:  # noqa: N802
        """Joint Coriolis matrix (n, n)."""
        return self._terms.C_r

    @property
    def G(self) -> Array:  # noqa: N802
        """Joint gravity torque (n,)."""
        return self._terms.G

    @property
    def G_x(self) -> Array:  # noqa: N802
        """``J^-T G`` (6,), N and N m."""
        if self._G_x is None:
            self._G_x = self._inverse.J_inv_T.dot(self._terms.G)
        return self._G_x

    @property
    def F_f(self) -> Array:  # noqa: N802
        """``J^-T tau_f`` (6,) of the friction given to ``cartesian`` (zeros if none)."""
        if self._F_f is None:
            self._F_f = (np.zeros(6) if self._tau_f is None
                         else self._inverse.J_inv_T.dot(self._tau_f))
        return self._F_f

    @property
    def sigma_min(self) -> float:
        """Smallest singular value of ``J``."""
        return self._inverse.sigma_min

    @property
    def condition_number(self) -> float:
        """``sigma_max / sigma_min`` of ``J`` (``inf`` if singular)."""
        return self._inverse.condition_number

    @property
    def damping_applied(self) -> float:
        """The ``lambda^2`` actually used (0 away from singularities)."""
        return self._inverse.damping_applied

    def wrench_from_joint_torque(self, tau_nm: ArrayLike) -> Array:
        """Map a joint torque to a tool0 wrench, ``J^-T tau`` (damped inverse).

        Args:
            tau_nm: Joint torques (n,), N m.

        Returns:
            Wrench (6,) about the tool0 origin in tool0 axes.
        """
        return self._inverse.wrench_from_joint_torque(tau_nm)
