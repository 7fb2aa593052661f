"""The identified joint friction law: eq. 2 extended by a Stribeck term.

Per joint ``i``::

    tau_f,i(v) = (f_c + (f_s - f_c) exp(-(v / v_s)^2)) tanh(v / s) + f_v v

with Coulomb level ``f_c``, static (break-away) level ``f_s``, Stribeck velocity ``v_s``,
viscous coefficient ``f_v`` and the smooth-sign scale ``s`` of
:func:`dobhsmic.core.friction.smooth_sign`. With ``f_s = f_c`` it is the paper's eq. 2
(:meth:`FrictionLaw.eq2`), bit for bit the :class:`dobhsmic.core.friction.FrictionModel`
torque. Why the extension: below about ``2 v_s`` the friction of a geared joint rises
towards its break-away level while eq. 2 stays at ``f_c``; the constant-velocity sweeps of
the identification measure that rise (:mod:`dobhsmic.core.identification.friction_fit`)
and keep the Stribeck term only where it is significant.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from dobhsmic.core.errors import ConfigError, as_float, require
from dobhsmic.core.friction import FrictionModel

Array = NDArray[np.float64]

NO_STRIBECK_VELOCITY_RAD_S = 1.0
"""``v_s`` stored for a joint without a Stribeck term (``f_s = f_c``; the value is unused)."""


def _vector(name: str, value: ArrayLike, n: int | None, nonnegative: bool) -> Array:
    arr = np.array(value, dtype=np.float64).reshape(-1)
    require(arr.size > 0 and (n is None or arr.size == n), ConfigError,
            f'{name}: expected {n if n is not None else "one or more"} numbers, got '
            f'{arr.size}')
    require(bool(np.all(np.isfinite(arr))), ConfigError,
            f'{name}: expected finite numbers, got {arr.tolist()}')
    if nonnegative:
        require(bool(np.all(arr >= 0.0)), ConfigError,
                f'{name}: expected values >= 0, got {arr.tolist()}')
    arr.flags.writeable = False
    return arr


@dataclass(frozen=True, eq=False)
class FrictionLaw:
    """Viscous + Coulomb + Stribeck friction per joint (module docstring).

    Attributes:
        coulomb_nm: f_c per joint, N m.
        static_nm: f_s per joint (>= 0), N m; equal to f_c where there is no Stribeck term.
        stribeck_velocity_rad_s: v_s per joint (> 0), rad/s.
        viscous_nm_s_rad: f_v per joint, N m s/rad.
        sign_velocity_rad_s: Smooth-sign scale s (> 0), rad/s.
    """

    coulomb_nm: Array
    static_nm: Array
    stribeck_velocity_rad_s: Array
    viscous_nm_s_rad: Array
    sign_velocity_rad_s: float = 1e-3

    def __post_init__(self) -> None:
        fc = _vector('friction.coulomb_nm', self.coulomb_nm, None, True)
        n = fc.size
        object.__setattr__(self, 'coulomb_nm', fc)
        object.__setattr__(self, 'static_nm',
                           _vector('friction.static_nm', self.static_nm, n, True))
        vs = _vector('friction.stribeck_velocity_rad_s', self.stribeck_velocity_rad_s, n,
                     True)
        require(bool(np.all(vs > 0.0)), ConfigError,
                f'friction.stribeck_velocity_rad_s: expected values > 0, got {vs.tolist()}')
        object.__setattr__(self, 'stribeck_velocity_rad_s', vs)
        object.__setattr__(self, 'viscous_nm_s_rad',
                           _vector('friction.viscous_nm_s_rad', self.viscous_nm_s_rad, n,
                                   True))
        object.__setattr__(self, 'sign_velocity_rad_s',
                           as_float('friction.sign_velocity_rad_s', self.sign_velocity_rad_s,
                                    positive=True))

    @property
    def n(self) -> int:
        """Number of joints."""
        return int(self.coulomb_nm.size)

    @property
    def has_stribeck(self) -> Array:
        """Per joint: the law has a Stribeck term (``f_s != f_c``)."""
        return np.asarray(self.static_nm != self.coulomb_nm)

    @classmethod
    def eq2(cls, viscous_nm_s_rad: ArrayLike, coulomb_nm: ArrayLike,
            sign_velocity_rad_s: float = 1e-3) -> FrictionLaw:
        """The paper's eq. 2 law (no Stribeck term)."""
        fc = np.array(coulomb_nm, dtype=np.float64).reshape(-1)
        return cls(fc, fc.copy(), np.full(fc.size, NO_STRIBECK_VELOCITY_RAD_S),
                   np.array(viscous_nm_s_rad, dtype=np.float64), sign_velocity_rad_s)

    def torque(self, dq: Array) -> Array:
        """Friction torque (n,) at joint velocities ``dq`` (n,), N m (not re-validated)."""
        level = self.coulomb_nm + (self.static_nm - self.coulomb_nm) * np.exp(
            -np.square(dq / self.stribeck_velocity_rad_s))
        return level * np.tanh(dq / self.sign_velocity_rad_s) + self.viscous_nm_s_rad * dq

    def joint_torque(self, joint: int, v: ArrayLike) -> Array:
        """Friction of one joint at velocities ``v`` (any shape), N m."""
        v = np.asarray(v, dtype=np.float64)
        fc = self.coulomb_nm[joint]
        level = fc + (self.static_nm[joint] - fc) * np.exp(
            -np.square(v / self.stribeck_velocity_rad_s[joint]))
        return np.asarray(level * np.tanh(v / self.sign_velocity_rad_s)
                          + self.viscous_nm_s_rad[joint] * v)

    def for_joints(self, n: int) -> FrictionLaw:
        """This law for an ``n``-joint arm (the observer's check).

        Raises:
            ConfigError: When the law has another number of joints.
        """
        require(self.n == n, ConfigError,
                f'friction: expected {n} joints (one per joint of the model), got {self.n}')
        return self

    def to_eq2(self) -> FrictionModel:
        """The eq. 2 part (f_v, f_c) as the observer's :class:`FrictionModel`."""
        return FrictionModel(viscous_nm_s_rad=self.viscous_nm_s_rad,
                             coulomb_nm=self.coulomb_nm,
                             sign_velocity_rad_s=self.sign_velocity_rad_s)

    def to_mapping(self) -> dict[str, Any]:
        """Plain mapping (YAML) of the parameters."""
        return {'sign_velocity_rad_s': self.sign_velocity_rad_s,
                'coulomb_nm': self.coulomb_nm.tolist(), 'static_nm': self.static_nm.tolist(),
                'stribeck_velocity_rad_s': self.stribeck_velocity_rad_s.tolist(),
                'viscous_nm_s_rad': self.viscous_nm_s_rad.tolist()}

    @classmethod
    def from_mapping(cls, raw: Mapping[str, Any]) -> FrictionLaw:
        """Inverse of :meth:`to_mapping`.

        Raises:
            ConfigError: On missing, unknown or invalid keys.
        """
        keys = {'coulomb_nm', 'static_nm', 'stribeck_velocity_rad_s', 'viscous_nm_s_rad',
                'sign_velocity_rad_s'}
        missing = sorted(keys - set(raw))
        unknown = sorted(set(raw) - keys)
        require(not missing and not unknown, ConfigError,
                f'friction: expected keys {sorted(keys)}, got missing {missing}, unknown '
                f'{unknown}')
        return cls(raw['coulomb_nm'], raw['static_nm'], raw['stribeck_velocity_rad_s'],
                   raw['viscous_nm_s_rad'], raw['sign_velocity_rad_s'])
