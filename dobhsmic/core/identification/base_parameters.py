"""Inertial parameters, Pinocchio's joint-torque regressor and the base-parameter reduction.

The rigid-body torque is linear in the inertial parameters: ``tau = Y(q, dq, ddq) theta``
with Pinocchio's :func:`pinocchio.computeJointTorqueRegressor` (ten parameters per body,
``m, m c_x, m c_y, m c_z, I_xx, I_xy, I_yy, I_xz, I_yz, I_zz`` in the joint frame, inertia
about the joint origin) and one column ``ddq_i`` per joint for the armature (rotor inertia
reflected through the gear). Many columns are zero or linear combinations of others for
every motion (the base of the arm does not move, the first axis is vertical, ...). The
*base parameters* are the identifiable combinations (Gautier's numerical reduction):

1. stack the regressor of random ``(q, dq, ddq)`` samples, ``W``;
2. QR with column pivoting, ``W P = Q R``; the rank ``r`` is the number of diagonal entries
   of ``R`` above ``rank_tolerance * |R_00|``;
3. the pivoted first ``r`` columns are independent, the rest depend on them:
   ``W_dep = W_ind K`` with ``K = R_11^-1 R_12``;
4. base parameters ``beta = theta_ind + K theta_dep``, and ``Y theta = Y_ind beta`` for
   every motion.

:meth:`BaseParameters.full_from_base` maps identified base parameters back to a full
parameter set (the smallest weighted change of a prior, usually the nominal model), which
gives the same torques for every motion and can be written into a Pinocchio model.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy import linalg

from dobhsmic.core.dynamics import RobotDynamics
from dobhsmic.core.errors import InputError, require

Array = NDArray[np.float64]

BODY_PARAMETERS = ('m', 'mcx', 'mcy', 'mcz', 'Ixx', 'Ixy', 'Iyy', 'Ixz', 'Iyz', 'Izz')
"""Pinocchio's order of the ten inertial parameters of a body (joint frame)."""


def parameter_names(joint_names: Sequence[str]) -> tuple[str, ...]:
    """Names ``<joint>.<parameter>`` of the full vector (bodies, then armatures)."""
    names = [f'{j}.{p}' for j in joint_names for p in BODY_PARAMETERS]
    names += [f'{j}.armature' for j in joint_names]
    return tuple(names)


def full_parameters(dynamics: RobotDynamics) -> Array:
    """The model's full parameter vector (10 n body parameters, then n armatures)."""
    theta, armature = dynamics.inertial_parameters()
    return np.concatenate([theta, armature])


def with_full_parameters(dynamics: RobotDynamics, theta: ArrayLike) -> RobotDynamics:
    """A copy of ``dynamics`` with a full parameter vector (bodies, then armatures)."""
    th = np.asarray(theta, dtype=np.float64)
    return dynamics.with_inertial_parameters(th[:10 * dynamics.n], th[10 * dynamics.n:])


def torque_regressor(dynamics: RobotDynamics, q: Array, dq: Array, ddq: Array) -> Array:
    """Full regressor ``(n, 11 n)`` with ``tau = Y theta`` (bodies, then armature columns).

    Args:
        dynamics: The model.
        q: Joint positions (n,), rad.
        dq: Joint velocities (n,), rad/s.
        ddq: Joint accelerations (n,), rad/s^2.
    """
    return np.hstack([dynamics.joint_torque_regressor(q, dq, ddq), np.diag(ddq)])


@dataclass(frozen=True)
class BaseParameters:
    """The base-parameter structure of a model (module docstring).

    Attributes:
        names: Names of the full parameters.
        independent: Indices of the full parameters that carry each base parameter.
        dependent: Indices of the parameters folded into the base parameters.
        combination: ``K`` (r, len(dependent)), ``beta = theta[ind] + K theta[dep]``.
    """

    names: tuple[str, ...]
    independent: NDArray[np.int64]
    dependent: NDArray[np.int64]
    combination: Array

    @property
    def rank(self) -> int:
        """Number of base parameters."""
        return int(self.independent.size)

    @property
    def size(self) -> int:
        """Number of full parameters."""
        return len(self.names)

    def base_names(self, tolerance: float = 1e-9) -> tuple[str, ...]:
        """Readable combination of each base parameter, e.g. ``joint_2.Ixx + 0.0576 ...``."""
        out = []
        for i, lead in enumerate(self.independent):
            terms = [self.names[lead]]
            for k, dep in enumerate(self.dependent):
                c = self.combination[i, k]
                if abs(c) > tolerance:
                    terms.append(f'{c:+.4g} {self.names[dep]}')
            out.append(' '.join(terms))
        return tuple(out)

    def project(self, theta: ArrayLike) -> Array:
        """Base parameters of a full parameter vector."""
        th = np.asarray(theta, dtype=np.float64)
        require(th.shape == (self.size,), InputError,
                f'theta: expected {self.size} parameters, got shape {th.shape}')
        return np.asarray(th[self.independent] + self.combination.dot(th[self.dependent]))

    def matrix(self) -> Array:
        """``P`` (r, p) with ``beta = P theta``."""
        p = np.zeros((self.rank, self.size))
        p[np.arange(self.rank), self.independent] = 1.0
        p[:, self.dependent] = self.combination
        return p

    def base_regressor(self, full_regressor: Array) -> Array:
        """Columns of the full regressor that multiply the base parameters."""
        return np.asarray(full_regressor[..., self.independent])

    def full_from_base(self, beta: ArrayLike, prior: ArrayLike, scale: ArrayLike) -> Array:
        """Full parameters with base parameters ``beta``, closest to ``prior``.

        Minimises ``sum(((theta - prior) / scale)^2)`` subject to ``P theta = beta``.

        Args:
            beta: Base parameters (r,).
            prior: Full prior parameters (p,), e.g. the nominal model's.
            scale: Expected size of a change per full parameter (p,), > 0.

        Returns:
            Full parameters (p,).
        """
        b = np.asarray(beta, dtype=np.float64)
        th0 = np.asarray(prior, dtype=np.float64)
        d2 = np.square(np.asarray(scale, dtype=np.float64))
        require(b.shape == (self.rank,) and th0.shape == (self.size,) and d2.shape
                == (self.size,) and bool(np.all(d2 > 0.0)), InputError,
                f'full_from_base: expected beta ({self.rank},), prior and positive scale '
                f'({self.size},), got {b.shape}, {th0.shape}, {d2.shape}')
        p = self.matrix()
        gram = (p * d2).dot(p.T)
        return np.asarray(th0 + d2 * p.T.dot(np.linalg.solve(gram, b - p.dot(th0))))


def base_parameters(dynamics: RobotDynamics, samples: int = 0, seed: int = 0,
                    rank_tolerance: float = 1e-8) -> BaseParameters:
    """Numerical base-parameter reduction of a model from random motions.

    Args:
        dynamics: The model.
        samples: Random ``(q, dq, ddq)`` samples (0: ``30 n``).
        seed: Seed of the samples.
        rank_tolerance: Relative threshold on the diagonal of ``R``.

    Returns:
        The structure (independent of the model's inertial values).
    """
    n = dynamics.n
    rng = np.random.default_rng(seed)
    lo = np.where(np.isfinite(dynamics.lower_rad), dynamics.lower_rad, -np.pi)
    hi = np.where(np.isfinite(dynamics.upper_rad), dynamics.upper_rad, np.pi)
    rows = [torque_regressor(dynamics, rng.uniform(lo, hi), rng.normal(size=n),
                             rng.normal(size=n)) for _ in range(samples or 30 * n)]
    w = np.vstack(rows)
    _, r, perm = linalg.qr(w, mode='economic', pivoting=True)
    diag = np.abs(np.diag(r))
    rank = int(np.sum(diag > rank_tolerance * diag[0]))
    k = linalg.solve_triangular(r[:rank, :rank], r[:rank, rank:])
    k[np.abs(k) < 1e-10] = 0.0
    return BaseParameters(parameter_names(dynamics.joint_names),
                          np.asarray(perm[:rank], dtype=np.int64),
                          np.asarray(perm[rank:], dtype=np.int64), np.asarray(k))


def pseudo_inertia_eigenvalues(theta_body: ArrayLike) -> Array:
    """Eigenvalues of the 4x4 pseudo-inertia of one body (all > 0: physically consistent).

    Args:
        theta_body: The ten parameters of :data:`BODY_PARAMETERS`.
    """
    m, hx, hy, hz, ixx, ixy, iyy, ixz, iyz, izz = np.asarray(theta_body, dtype=np.float64)
    inertia = np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])
    sigma = 0.5 * np.trace(inertia) * np.eye(3) - inertia
    h = np.array([hx, hy, hz])
    pseudo = np.block([[sigma, h[:, None]], [h[None, :], np.array([[m]])]])
    return np.asarray(np.linalg.eigvalsh(pseudo))
