"""The gains of each force controller: HSMIC, the impedance baseline, proportional.

Diagonal matrices are 6-vectors (a scalar is broadcast), in the controller units of their
gain set (:mod:`dobhsmic.core.gain_sets`: translations in ``translation_unit``). Every class
is a frozen dataclass validated in ``__post_init__``; invalid values raise
:class:`dobhsmic.core.errors.ConfigError` with an "expected X, got Y" message.
"""

from __future__ import annotations

from collections.abc import Mapping
import dataclasses
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from dobhsmic.core.errors import ConfigError, as_float, as_vector, check_keys, require
from dobhsmic.core.settings import unflatten

Array = NDArray[np.float64]
Vec6 = tuple[float, float, float, float, float, float]


def as_vec6(name: str, value: ArrayLike) -> Vec6:
    """Return ``value`` (a scalar is broadcast) as a tuple of 6 finite floats or raise."""
    arr = as_vector(name, value, 6)
    return (float(arr[0]), float(arr[1]), float(arr[2]), float(arr[3]), float(arr[4]),
            float(arr[5]))


def check_positive(name: str, value: Vec6) -> None:
    """Raise ConfigError unless every entry of the diagonal ``value`` is > 0."""
    require(all(v > 0.0 for v in value), ConfigError,
            f'{name}: expected a positive definite diagonal (every entry > 0), got {value}')


@dataclass(frozen=True)
class ImpedanceGains:
    """Hybrid impedance model of eqs. 13-16 (diagonal matrices as 6-vectors).

    Attributes:
        selection: Diagonal of S: 1 = impedance (position) control, 0 = force control.
        m_d: Diagonal of the desired inertia M_d (> 0).
        c_d: Diagonal of the desired damping C_d (> 0).
        k_d: Diagonal of the desired stiffness K_d (>= 0; only acts where S = 1).
    """

    selection: Vec6
    m_d: Vec6
    c_d: Vec6
    k_d: Vec6

    def __post_init__(self) -> None:
        for name in ('selection', 'm_d', 'c_d', 'k_d'):
            object.__setattr__(self, name, as_vec6(name, getattr(self, name)))
        require(all(v in (0.0, 1.0) for v in self.selection), ConfigError,
                f'selection: expected a diagonal of 0 and 1, got {self.selection}')
        check_positive('m_d', self.m_d)
        check_positive('c_d', self.c_d)
        require(all(v >= 0.0 for v in self.k_d), ConfigError,
                f'k_d: expected a positive semi-definite diagonal (>= 0), got {self.k_d}')

    @classmethod
    def from_mapping(cls, mapping: Mapping[str, Any]) -> ImpedanceGains:
        """Build from ``{selection, m_d, c_d, k_d}``.

        Args:
            mapping: The four keys, each a 6-vector or a scalar.

        Returns:
            The validated gains.
        """
        data = unflatten(mapping)
        check_keys('impedance gains', data, {'selection', 'm_d', 'c_d', 'k_d'})
        try:
            return cls(**data)
        except TypeError as exc:
            raise ConfigError(f'impedance gains: expected selection, m_d, c_d, k_d, got '
                              f'{sorted(data)}') from exc


@dataclass(frozen=True)
class HsmicGains:
    """Gains of the hybrid sliding-mode impedance controller (eqs. 15-31).

    Attributes:
        selection: Diagonal of S (1 = impedance/position control, 0 = force control).
        m_d: Diagonal of M_d (> 0).
        c_d: Diagonal of C_d (> 0).
        k_d: Diagonal of K_d (>= 0).
        c1: Diagonal of C1 (>= 0), eq. 18.
        c2: Diagonal of C2 (nonsingular: every entry != 0), eqs. 17-18.
        a: Diagonal of A (semi-negative: every entry <= 0), eq. 17.
        d: Diagonal of D (> 0), eq. 22.
        epsilon: Switching gain of eq. 23 (> 0).
        boundary_layer: Per-axis width phi of the optional boundary layer, in the units of
            ``s``: ``sat(s / phi)`` replaces ``sgn(s)`` on axes with phi > 0; 0 = the paper's
            pure ``sgn(s)``.
    """

    selection: Vec6
    m_d: Vec6
    c_d: Vec6
    k_d: Vec6
    c1: Vec6
    c2: Vec6
    a: Vec6
    d: Vec6
    epsilon: float
    boundary_layer: Vec6 = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0)

    def __post_init__(self) -> None:
        imp = ImpedanceGains(self.selection, self.m_d, self.c_d, self.k_d)
        for name in ('selection', 'm_d', 'c_d', 'k_d'):
            object.__setattr__(self, name, getattr(imp, name))
        for name in ('c1', 'c2', 'a', 'd', 'boundary_layer'):
            object.__setattr__(self, name, as_vec6(name, getattr(self, name)))
        require(all(v >= 0.0 for v in self.c1), ConfigError,
                f'c1: expected a diagonal with entries >= 0, got {self.c1}')
        require(all(v != 0.0 for v in self.c2), ConfigError,
                f'c2: expected a nonsingular diagonal (no zero entry), got {self.c2}')
        require(all(v <= 0.0 for v in self.a), ConfigError,
                f'a: expected a semi-negative diagonal (every entry <= 0), got {self.a}')
        check_positive('d', self.d)
        require(all(v >= 0.0 for v in self.boundary_layer), ConfigError,
                f'boundary_layer: expected entries >= 0, got {self.boundary_layer}')
        object.__setattr__(self, 'epsilon', as_float('epsilon', self.epsilon, positive=True))

    def impedance(self) -> ImpedanceGains:
        """Return the impedance part (S, M_d, C_d, K_d)."""
        return ImpedanceGains(self.selection, self.m_d, self.c_d, self.k_d)

    def compensator_gains(self) -> tuple[Array, Array, Array]:
        """Return the diagonals of K_pz, K_vz, K_fz from eq. 21.

        Returns:
            ``(k_pz, k_vz, k_fz)``, each ``(6,)``.
        """
        m_d, c_d, k_d = np.array(self.m_d), np.array(self.c_d), np.array(self.k_d)
        c1, c2, a = np.array(self.c1), np.array(self.c2), np.array(self.a)
        k_vz = (c_d / m_d + a) / c2          # C2^-1 (M_d^-1 C_d + C2 A C2^-1), diagonal
        k_pz = (k_d / m_d + a * c1) / c2     # C2^-1 (M_d^-1 K_d + C2 A C2^-1 C1)
        k_fz = 1.0 / (c2 * m_d)              # C2^-1 M_d^-1
        return k_pz, k_vz, k_fz

    @classmethod
    def from_mapping(cls, mapping: Mapping[str, Any]) -> HsmicGains:
        """Build from a flat mapping of the field names.

        Args:
            mapping: ``selection, m_d, c_d, k_d, c1, c2, a, d, epsilon[, boundary_layer]``.

        Returns:
            The validated gains.
        """
        data = unflatten(mapping)
        names = {f.name for f in dataclasses.fields(cls)}
        check_keys('hsmic gains', data, names)
        missing = sorted(n for n in names - set(data) if n != 'boundary_layer')
        require(not missing, ConfigError,
                f'hsmic gains: expected all of {sorted(names)}, got {missing} missing')
        return cls(**data)


@dataclass(frozen=True)
class ProportionalGains:
    """Proportional force controller: adjustment velocity = kp * (F_hat - F_d) per axis.

    Attributes:
        kp: Per-axis gain in (controller translation unit / s) per N and (rad/s) per N m; zero
            on axes that are not force controlled.
    """

    kp: Vec6 = (0.0, 0.0, 0.2, 0.0, 0.0, 0.0)

    def __post_init__(self) -> None:
        object.__setattr__(self, 'kp', as_vec6('kp', self.kp))
        require(all(v >= 0.0 for v in self.kp), ConfigError,
                f'kp: expected entries >= 0, got {self.kp}')

    @classmethod
    def from_mapping(cls, mapping: Mapping[str, Any]) -> ProportionalGains:
        """Build from ``{kp}``.

        Args:
            mapping: ``{'kp': 6-vector or scalar}``.

        Returns:
            The validated gains.
        """
        data = unflatten(mapping)
        check_keys('proportional gains', data, {'kp'})
        return cls(**data)
