"""Point-contact wrench estimate: a force through a known point from the joint residuals.

Eq. 11 maps the observer residual to a full wrench, ``F_hat = J^-T r``: six unknowns from
six joint residuals, so every joint's model error (friction at a stop, an unmodelled load)
goes straight into some wrench component. When the arm touches its environment with a tool
tip, the external wrench is a force ``f`` through the contact point ``c`` (tool0 frame)::

    w = A f,   A = [I; [c]x]   (6 x 3),     tau_ext = J^T w = J^T A f

so the ``n`` residuals over-determine three unknowns. The weighted least-squares force

    f_hat = (B^T W B)^-1 B^T W r,   B = J^T A,   W = diag(1 / var(r_i))

rejects the part of the model error and noise that no contact force can produce, and the
published wrench is ``A f_hat`` (moments about tool0 consistent with the contact). The
weights are the inverse variances of the residual noise: white effort noise of standard
deviation ``sigma_i`` through the first-order observer of gain ``K_i`` leaves
``sigma_i^2 K_i dt / 2``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from dobhsmic.core.errors import ConfigError, as_vector, require

Array = NDArray[np.float64]


def cross_matrix(c: ArrayLike) -> Array:
    """``[c]x`` with ``[c]x f = c x f``."""
    x, y, z = (float(v) for v in np.asarray(c, dtype=np.float64))
    return np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])


@dataclass(frozen=True, eq=False)
class PointContact:
    """The contact model of the point-contact estimate.

    Attributes:
        contact_point_tool0_m: Contact point ``c`` in tool0 (the tool tip), m.
        residual_std_nm: Standard deviation of each joint's residual noise (n,), N m, or
            empty for equal weights.
    """

    contact_point_tool0_m: ArrayLike = (0.0, 0.0, 0.0)
    residual_std_nm: ArrayLike = ()
    _a: Array = field(init=False, repr=False)
    _weights: Array = field(init=False, repr=False)

    def __post_init__(self) -> None:
        c = as_vector('contact_point_tool0_m', self.contact_point_tool0_m, 3)
        std = np.array(self.residual_std_nm, dtype=np.float64).reshape(-1)
        require(bool(np.all(np.isfinite(std)) and np.all(std > 0.0)), ConfigError,
                f'residual_std_nm: expected positive numbers (one per joint) or none, got '
                f'{std.tolist()}')
        object.__setattr__(self, 'contact_point_tool0_m', c)
        object.__setattr__(self, 'residual_std_nm', std)
        object.__setattr__(self, '_a', np.vstack([np.eye(3), cross_matrix(c)]))
        object.__setattr__(self, '_weights', 1.0 / np.square(std) if std.size else std)

    @property
    def wrench_map(self) -> Array:
        """``A`` (6, 3): wrench about tool0 of a force through the contact point."""
        return self._a

    def check_joints(self, n: int) -> None:
        """Raise :class:`ConfigError` unless the weights fit an ``n``-joint arm."""
        require(self._weights.size in (0, n), ConfigError,
                f'residual_std_nm: expected {n} values (one per joint) or none, got '
                f'{self._weights.size}')

    def wrench(self, jacobian: Array, r_nm: Array) -> Array:
        """``A f_hat`` (6,) from the tool0 Jacobian (6, n) and the residual (n,)."""
        b = jacobian.T.dot(self._a)
        w = self._weights if self._weights.size else np.ones(b.shape[0])
        bw = b.T * w
        force = np.linalg.solve(bw.dot(b), bw.dot(r_nm))
        return np.asarray(self._a.dot(force))


def observer_residual_std(effort_noise_std_nm: ArrayLike, gains_per_s: ArrayLike,
                          dt_s: float) -> Array:
    """Residual noise ``sigma sqrt(K dt / 2)`` per joint of white effort noise ``sigma``."""
    sigma = np.asarray(effort_noise_std_nm, dtype=np.float64)
    gains = np.asarray(gains_per_s, dtype=np.float64)
    return np.asarray(sigma * np.sqrt(gains * dt_s / 2.0))
