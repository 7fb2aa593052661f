"""Joint friction: the paper's eq. 2 model and the simulator's Stribeck model.

Eq. 2 of the paper is ``tau_f = f1 * dq + f2 * sgn(dq)`` per joint (viscous ``f1``, Coulomb
``f2``). A hard ``sgn`` is discontinuous at zero velocity: with a few mrad/s of velocity noise
around standstill the estimated friction would jump by ``2 * f2`` from one sample to the next
and that chatter would go straight into the observer residual and the wrench estimate. Every
model here therefore uses

    smooth_sign(v, scale) = tanh(v / scale)

which is continuous and monotonic, equals ``sgn(v)`` to better than 0.2 % for
``|v| > 4 * scale`` and is linear (slope ``1 / scale``) inside the noise band, so velocity noise
of standard deviation ``sigma << scale`` only produces friction noise of about
``f2 * sigma / scale``.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from dobhsmic.core.errors import ConfigError, InputError, as_vector, describe, require

Array = NDArray[np.float64]



def smooth_sign(v: ArrayLike, velocity_scale_rad_s: float) -> Array:
    """Continuous sign function ``tanh(v / velocity_scale_rad_s)``.

    Args:
        v: Velocities (any shape), rad/s.
        velocity_scale_rad_s: Velocity at which the function reaches ``tanh(1) = 0.76``;
            must be positive.

    Returns:
        Array of the same shape as ``v`` with values in ``(-1, 1)``.

    Raises:
        InputError: When the scale is not a positive finite number.
    """
    scale = float(velocity_scale_rad_s)
    if not (scale > 0.0 and np.isfinite(scale)):
        raise InputError(f'velocity_scale_rad_s: expected a positive number, got {scale!r}')
    return np.tanh(np.asarray(v, dtype=np.float64) / scale)


@dataclass(frozen=True, eq=False)
class FrictionModel:
    """Eq. 2 joint friction ``viscous * dq + coulomb * smooth_sign(dq)``.

    After construction both array fields hold read-only float64 arrays of shape (n,), one
    value per joint (``n`` from ``viscous_nm_s_rad``; a scalar ``coulomb_nm`` is broadcast).
    The default model has ``n = 0``: no friction, on any arm (:meth:`for_joints` turns it
    into ``n`` zeros).

    Attributes:
        viscous_nm_s_rad: Viscous coefficients f1 per joint (>= 0), N m s/rad.
        coulomb_nm: Coulomb levels f2 per joint (>= 0), N m.
        sign_velocity_rad_s: Velocity scale of :func:`smooth_sign` (> 0), rad/s.
    """

    viscous_nm_s_rad: ArrayLike = field(default_factory=lambda: np.zeros(0))
    coulomb_nm: ArrayLike = field(default_factory=lambda: np.zeros(0))
    sign_velocity_rad_s: float = 1e-3
    _viscous: Array = field(init=False, repr=False)
    _coulomb: Array = field(init=False, repr=False)

    def __post_init__(self) -> None:
        n_v, n_c = int(np.size(self.viscous_nm_s_rad)), int(np.size(self.coulomb_nm))
        n = max(n_v, n_c)
        require(n_v in (0, 1, n) and n_c in (0, 1, n), ConfigError,
                f'friction: expected viscous_nm_s_rad and coulomb_nm with one value per joint '
                f'(the same number), got {n_v} and {n_c}')
        # An unspecified (empty) coefficient is zero on every joint, a scalar is broadcast.
        viscous = as_vector('viscous_nm_s_rad', self.viscous_nm_s_rad if n_v else 0.0, n)
        coulomb = as_vector('coulomb_nm', self.coulomb_nm if n_c else 0.0, n)
        require(bool(np.all(viscous >= 0.0)), ConfigError,
                f'viscous_nm_s_rad: expected values >= 0, got {viscous.tolist()}')
        require(bool(np.all(coulomb >= 0.0)), ConfigError,
                f'coulomb_nm: expected values >= 0, got {coulomb.tolist()}')
        try:
            scale = float(self.sign_velocity_rad_s)
        except (TypeError, ValueError) as exc:
            raise ConfigError('sign_velocity_rad_s: expected a positive number, got '
                              f'{describe(self.sign_velocity_rad_s)}') from exc
        require(scale > 0.0 and bool(np.isfinite(scale)), ConfigError,
                f'sign_velocity_rad_s: expected a positive number, got {scale!r}')
        viscous.flags.writeable = False
        coulomb.flags.writeable = False
        object.__setattr__(self, 'viscous_nm_s_rad', viscous)
        object.__setattr__(self, 'coulomb_nm', coulomb)
        object.__setattr__(self, '_viscous', viscous)
        object.__setattr__(self, '_coulomb', coulomb)
        object.__setattr__(self, 'sign_velocity_rad_s', scale)

    @property
    def viscous(self) -> Array:
        """Viscous coefficients as a typed read-only array (n,), N m s/rad."""
        return self._viscous

    @property
    def coulomb(self) -> Array:
        """Coulomb levels as a typed read-only array (n,), N m."""
        return self._coulomb

    @property
    def n(self) -> int:
        """Number of joints (0 for the default model without friction)."""
        return int(self._viscous.size)

    @classmethod
    def zero(cls) -> FrictionModel:
        """A model without friction (any arm)."""
        return cls()

    @classmethod
    def zeros(cls, n: int) -> FrictionModel:
        """A model without friction for ``n`` joints."""
        return cls(viscous_nm_s_rad=np.zeros(n), coulomb_nm=np.zeros(n))

    def for_joints(self, n: int) -> FrictionModel:
        """This model for an ``n``-joint arm: itself, or ``n`` zeros for the default model.

        Raises:
            ConfigError: When it has values for another number of joints.
        """
        if self.n == n:
            return self
        require(self.n == 0, ConfigError,
                f'friction: expected {n} values per coefficient (one per joint), got {self.n}')
        return FrictionModel(np.zeros(n), np.zeros(n), self.sign_velocity_rad_s)

    @classmethod
    def from_mapping(cls, values: Mapping[str, Any]) -> FrictionModel:
        """Build from a mapping (YAML section or ROS parameters).

        Args:
            values: Keys ``viscous_nm_s_rad``, ``coulomb_nm`` and optionally
                ``sign_velocity_rad_s``.

        Returns:
            The validated model.

        Raises:
            ConfigError: On unknown keys or invalid values.
        """
        from dobhsmic.core.settings import parse

        return parse(cls, values, 'friction')

    def torque(self, dq: Array) -> Array:
        """Friction torque of eq. 2.

        Args:
            dq: Joint velocities (n,), rad/s (not re-validated: this runs every cycle).

        Returns:
            Friction torque (n,), N m, opposing the motion when subtracted from the drive.
        """
        return self._viscous * dq + self._coulomb * np.tanh(dq / self.sign_velocity_rad_s)


def stribeck_friction(dq: ArrayLike, coulomb: ArrayLike, viscous: ArrayLike,
                      peak_ratio: float | ArrayLike, stribeck_velocity: float | ArrayLike,
                      sign_scale: float) -> Array:
    """True (simulated) joint friction with a Stribeck peak.

    ``(f_c + (f_s - f_c) * exp(-(v / v_s)^2)) * smooth_sign(v, sign_scale) + f_v * v`` with
    ``f_s = peak_ratio * f_c``. With ``peak_ratio = 1`` it equals
    :meth:`FrictionModel.torque` bit for bit.

    Args:
        dq: Joint velocities, rad/s.
        coulomb: Coulomb levels f_c, N m.
        viscous: Viscous coefficients f_v, N m s/rad.
        peak_ratio: Static (break-away) level over Coulomb level, >= 1 typically.
        stribeck_velocity: Stribeck velocity v_s (> 0), rad/s.
        sign_scale: Velocity scale of :func:`smooth_sign` (> 0), rad/s.

    Returns:
        Friction torque with the broadcast shape of the inputs, N m.
    """
    v = np.asarray(dq, dtype=np.float64)
    f_c = np.asarray(coulomb, dtype=np.float64)
    f_v = np.asarray(viscous, dtype=np.float64)
    v_s = np.asarray(stribeck_velocity, dtype=np.float64)
    if not np.all(v_s > 0.0):
        raise InputError(f'stribeck_velocity: expected positive values, got {describe(v_s)}')
    f_s = np.asarray(peak_ratio, dtype=np.float64) * f_c
    level = f_c + (f_s - f_c) * np.exp(-np.square(v / v_s))
    return f_v * v + level * smooth_sign(v, sign_scale)
