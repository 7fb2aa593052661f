"""Gain sets of the force controllers (HSMIC, impedance, proportional): typed and validated.

Every class is a frozen dataclass validated in ``__post_init__``; invalid values raise
:class:`dobhsmic.core.errors.ConfigError` with an "expected X, got Y" message.
:func:`load_gain_set` reads ``config/gain_sets/<name>.yaml`` once per file version.

Unit convention of the gain sets (DESIGN.md section 8)
------------------------------------------------------
The paper states no units for its gains. Worked through eqs. 17-21 along the force-controlled
axis Z (``S_z = 0``) the paper set gives ``K_vz = 8``, ``K_fz = 2``, ``A = -0.2``,
``C2 = 0.1``; on the sliding surface this is eq. 14, ``5 zdd + 5 zd = F_d - F_e``, i.e. a
commanded velocity ``0.2 (F_hat - F_d)`` per newton after a 1 s lag. Against the 20 kN/m
workpiece the loop is ``s^2 + s + 4 = 0`` when translations are in millimetres (20 N/mm:
slow and stable) and ``s^2 + s + 4000 = 0`` in metres (a 10 Hz, 0.8 %-damped loop that a
20 Hz position servo destabilises; ``test/test_hsmic.py`` shows both). A gain set therefore
declares ``translation_unit`` (``mm`` for the paper set): at the controller boundary the
translational components of the pose error, twists, accelerations, the sliding variable ``s``
and the compensator state ``z`` are multiplied by :attr:`GainSet.translation_scale`
(1000 for mm); rotations stay in rad, forces in N and moments in N m. The controllers convert
their output back to SI. The Cartesian model matrices ``M_x`` and ``C_x`` (eq. 6) come from
the dynamics model in SI; eq. 30 is evaluated in controller units with ``M_u = U M_x U^-1`` and
``C_u = U C_x U^-1`` (:mod:`dobhsmic.core.hsmic`), so the torque-like ``T_A'`` of a
translational row is ``M_x`` (kg) times mm/s^2, i.e. mN. The resulting unit of every gain
(translation rows / rotation rows):

- ``M_d``: N/(mm/s^2) / N m/(rad/s^2); ``C_d``: N/(mm/s) / N m/(rad/s);
  ``K_d``: N/mm / N m/rad;
- ``C1``: 1/s; ``C2``: (mm/s) per unit of z / (rad/s) per unit of z (z is in the units that
  make ``C2 z`` a velocity); ``A``: 1/s;
- ``D``: mN/(mm/s) = N/(m/s) / N m/(rad/s); ``epsilon``: mN / N m;
- proportional ``kp``: (mm/s)/N / (rad/s)/(N m).
"""

from __future__ import annotations

from collections.abc import Mapping
import copy
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, ClassVar

import numpy as np
from numpy.typing import NDArray

from dobhsmic.core.errors import ConfigError, check_keys, describe, require
from dobhsmic.core.gains import (
    HsmicGains,
    ImpedanceGains,
    ProportionalGains,
    Vec6,
    as_vec6,
    check_positive,
)
from dobhsmic.core.paths import read_yaml, share_file
from dobhsmic.core.settings import unflatten

Array = NDArray[np.float64]

TRANSLATION_UNITS: dict[str, float] = {'m': 1.0, 'mm': 1000.0}
GAIN_SET_DIR = 'config/gain_sets'
DEFAULT_GAIN_SET = 'paper'

@dataclass(frozen=True)
class GainSet:
    """A named, unit-explicit gain set (``config/gain_sets/<name>.yaml``).

    Attributes:
        name: Name reported in results (``metrics.json: gain_set``).
        translation_unit: ``'mm'`` or ``'m'``: unit of translations inside the controllers.
        hsmic: HSMIC gains.
        impedance: Gains of the ordinary impedance baseline (default: the HSMIC's S, M_d,
            C_d, K_d, which is the paper's comparison).
        proportional: Proportional controller gains.
        observer_k_i: Diagonal K_I of the momentum observer (eq. 9), 1/s, or None when the
            set does not carry one.
        source: The mapping the set was parsed from (None when built in code); overrides
            are applied to it (:meth:`with_overrides`).
    """

    name: str
    translation_unit: str
    hsmic: HsmicGains
    impedance: ImpedanceGains | None = None
    proportional: ProportionalGains = field(default_factory=ProportionalGains)
    observer_k_i: Vec6 | None = None
    source: Mapping[str, Any] | None = field(default=None, compare=False, repr=False)

    def __post_init__(self) -> None:
        require(isinstance(self.name, str) and bool(self.name), ConfigError,
                f'gain set name: expected a non-empty string, got {describe(self.name)}')
        require(self.translation_unit in TRANSLATION_UNITS, ConfigError,
                f'translation_unit: expected one of {sorted(TRANSLATION_UNITS)}, got '
                f'{describe(self.translation_unit)}')
        require(isinstance(self.hsmic, HsmicGains), ConfigError,
                f'hsmic: expected HsmicGains, got {type(self.hsmic).__name__}')
        if self.impedance is None:
            object.__setattr__(self, 'impedance', self.hsmic.impedance())
        require(isinstance(self.impedance, ImpedanceGains), ConfigError,
                f'impedance: expected ImpedanceGains, got {type(self.impedance).__name__}')
        require(isinstance(self.proportional, ProportionalGains), ConfigError,
                f'proportional: expected ProportionalGains, got '
                f'{type(self.proportional).__name__}')
        if self.observer_k_i is not None:
            k_i = as_vec6('observer_k_i', self.observer_k_i)
            check_positive('observer_k_i', k_i)
            object.__setattr__(self, 'observer_k_i', k_i)

    @property
    def translation_scale(self) -> float:
        """Controller units per metre (1000 for mm, 1 for m)."""
        return TRANSLATION_UNITS[self.translation_unit]

    def unit_scale(self) -> Array:
        """Return ``[u, u, u, 1, 1, 1]``: SI twist/pose-error -> controller units."""
        u = self.translation_scale
        return np.array([u, u, u, 1.0, 1.0, 1.0])

    @property
    def impedance_gains(self) -> ImpedanceGains:
        """The impedance baseline gains (never None after construction)."""
        imp = self.impedance
        if imp is None:  # pragma: no cover - set in __post_init__
            return self.hsmic.impedance()
        return imp

    def with_overrides(self, overrides: Mapping[str, Any]) -> GainSet:
        """This set with entries of its file layout replaced, validated as a whole.

        Args:
            overrides: Dotted keys of the gain-set layout (``'impedance.m_d'``,
                ``'sliding_mode.epsilon'``, ``'selection'``, ...) and their values.

        Returns:
            The new set (same name); ``self`` when ``overrides`` is empty.

        Raises:
            ConfigError: When the set has no source mapping or a value is invalid.
        """
        if not overrides:
            return self
        require(self.source is not None, ConfigError,
                f'gain set {self.name!r}: expected a set parsed from a mapping to override, '
                'got one built in code')
        raw = copy.deepcopy(dict(self.source or {}))
        for key, value in unflatten(overrides).items():
            if isinstance(value, dict) and isinstance(raw.get(key), Mapping):
                raw[key] = {**raw[key], **value}
            else:
                raw[key] = value
        return GainSet.from_mapping(raw, name=self.name)

    @classmethod
    def from_mapping(cls, mapping: Mapping[str, Any], *, name: str | None = None) -> GainSet:
        """Build from the YAML layout of ``config/gain_sets/*.yaml``.

        Layout: ``name``, ``translation_unit``, optional ``units`` (documentation; its
        ``translation`` entry must match), ``selection``, ``impedance: {m_d, c_d, k_d}``,
        ``sliding_mode: {c1, c2, a, d, epsilon, boundary_layer}``, optional
        ``impedance_baseline: {selection, m_d, c_d, k_d}``, optional ``proportional: {kp}``,
        optional ``observer: {k_i}``.

        Args:
            mapping: The parsed YAML (dotted keys allowed).
            name: Overrides ``mapping['name']``.

        Returns:
            The validated gain set.
        """
        data = unflatten(mapping)
        check_keys('gain set', data, {
            'name', 'translation_unit', 'units', 'selection', 'impedance', 'sliding_mode',
            'impedance_baseline', 'proportional', 'observer', 'description'})
        unit = data.get('translation_unit')
        require(unit in TRANSLATION_UNITS, ConfigError,
                f'translation_unit: expected one of {sorted(TRANSLATION_UNITS)}, got '
                f'{describe(unit)}')
        units = data.get('units') or {}
        require(isinstance(units, Mapping), ConfigError,
                f'units: expected a mapping, got {describe(units)}')
        if 'translation' in units:
            require(units['translation'] == unit, ConfigError,
                    f'units.translation: expected {unit!r} (= translation_unit), got '
                    f'{describe(units["translation"])}')
        for key in ('selection', 'impedance', 'sliding_mode'):
            require(key in data, ConfigError, f'gain set: expected key {key!r}, got '
                    f'{sorted(data)}')
        imp = data['impedance']
        slide = data['sliding_mode']
        require(isinstance(imp, Mapping) and isinstance(slide, Mapping), ConfigError,
                'gain set: expected mappings under impedance and sliding_mode, got '
                f'{describe(imp)} and {describe(slide)}')
        check_keys('impedance', imp, {'m_d', 'c_d', 'k_d'})
        check_keys('sliding_mode', slide, {'c1', 'c2', 'a', 'd', 'epsilon', 'boundary_layer'})
        hsmic = HsmicGains.from_mapping({'selection': data['selection'], **imp, **slide})
        baseline = None
        if data.get('impedance_baseline') is not None:
            baseline = ImpedanceGains.from_mapping(
                {'selection': data['selection'], **data['impedance_baseline']})
        prop = ProportionalGains.from_mapping(data.get('proportional') or {})
        k_i = None
        observer = data.get('observer') or {}
        if observer:
            check_keys('observer', observer, {'k_i'})
            k_i = observer.get('k_i')
        return cls(name=name or str(data.get('name', '')), translation_unit=str(unit),
                   hsmic=hsmic, impedance=baseline, proportional=prop, observer_k_i=k_i,
                   source=data)


def load_gain_set(name_or_path: str | Path) -> GainSet:
    """Load a gain set by name (``config/gain_sets/<name>.yaml``) or from a YAML path.

    The file is parsed once per version (path and modification time); later calls return
    the same frozen object.

    Args:
        name_or_path: ``'paper'``, ``'sim_tuned'`` or a path to a YAML file.

    Returns:
        The validated gain set.

    Raises:
        ConfigError: Missing file, invalid YAML or invalid values.
    """
    text = str(name_or_path)
    if text.endswith(('.yaml', '.yml')) or '/' in text:
        path = share_file(text)
    else:
        path = share_file(f'{GAIN_SET_DIR}/{text}.yaml')
    key = (str(path.resolve()), path.stat().st_mtime_ns)
    if key not in _GAIN_SETS:
        data = read_yaml(path, 'gain set')
        require(isinstance(data, Mapping), ConfigError,
                f'{path}: expected a mapping at the top level, got {describe(data)}')
        _GAIN_SETS[key] = GainSet.from_mapping(data)
    return _GAIN_SETS[key]


_GAIN_SETS: dict[tuple[str, int], GainSet] = {}
"""Parsed gain sets by resolved file and modification time: each file version is read once."""


@dataclass(frozen=True)
class GainOverrides:
    """Entries replacing those of the named gain set (empty / 0 = the set's value).

    Attributes:
        selection: Diagonal of S (6 values of 0 and 1).
        m_d: Diagonal of M_d.
        c_d: Diagonal of C_d.
        k_d: Diagonal of K_d.
        c1: Diagonal of C1.
        c2: Diagonal of C2.
        a: Diagonal of A.
        d: Diagonal of D.
        boundary_layer: Boundary-layer widths.
        kp: Proportional controller gains.
        epsilon: Switching gain (> 0 overrides).
    """

    selection: tuple[float, ...] = ()
    m_d: tuple[float, ...] = ()
    c_d: tuple[float, ...] = ()
    k_d: tuple[float, ...] = ()
    c1: tuple[float, ...] = ()
    c2: tuple[float, ...] = ()
    a: tuple[float, ...] = ()
    d: tuple[float, ...] = ()
    boundary_layer: tuple[float, ...] = ()
    kp: tuple[float, ...] = ()
    epsilon: float = 0.0

    LAYOUT: ClassVar[dict[str, str]] = {
        'selection': 'selection', 'm_d': 'impedance.m_d', 'c_d': 'impedance.c_d',
        'k_d': 'impedance.k_d', 'c1': 'sliding_mode.c1', 'c2': 'sliding_mode.c2',
        'a': 'sliding_mode.a', 'd': 'sliding_mode.d',
        'boundary_layer': 'sliding_mode.boundary_layer', 'kp': 'proportional.kp'}
    """Field -> key in the gain-set file layout."""

    def __post_init__(self) -> None:
        for name in self.LAYOUT:
            value = getattr(self, name)
            require(len(value) in (0, 6), ConfigError,
                    f'gains.{name}: expected 6 values or none, got {len(value)}')
        require(self.epsilon >= 0.0, ConfigError,
                f'gains.epsilon: expected >= 0 (0 = the set), got {self.epsilon}')

    def layout_overrides(self) -> dict[str, object]:
        """The set entries to replace, as dotted keys of the gain-set layout."""
        out: dict[str, object] = {self.LAYOUT[n]: list(getattr(self, n))
                                  for n in self.LAYOUT if getattr(self, n)}
        if self.epsilon > 0.0:
            out['sliding_mode.epsilon'] = self.epsilon
        return out
