"""Typed, validated configuration of the force controllers (HSMIC, impedance, proportional).

Every class is a frozen dataclass validated in ``__post_init__``; invalid values raise
:class:`dobhsmic.core.errors.ConfigError` with an "expected X, got Y" message. Mappings
(possibly flattened, dotted) are parsed by :func:`dobhsmic.core.settings.parse`;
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
import dataclasses
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray
import yaml

from dobhsmic.core.errors import ConfigError, as_float, as_vector, describe, require
from dobhsmic.core.paths import share_file
from dobhsmic.core.settings import check_keys, unflatten

Array = NDArray[np.float64]
Vec6 = tuple[float, float, float, float, float, float]

TRANSLATION_UNITS: dict[str, float] = {'m': 1.0, 'mm': 1000.0}
CONTROLLER_TYPES: tuple[str, ...] = ('none', 'hsmic', 'impedance', 'proportional')
"""``none`` runs no force controller: the reference is followed as planned (experiment 1)."""
GAIN_SET_DIR = 'config/gain_sets'
DEFAULT_GAIN_SET = 'paper'
CONTROL_DT_S = 0.001
"""The control cycle dT of the observer, the controllers and the simulated drives, s."""
DEFAULT_DESIRED_FORCE_N = -40.0


def _vec6(name: str, value: ArrayLike) -> Vec6:
    """Return ``value`` (a scalar is broadcast) as a tuple of 6 finite floats or raise."""
    arr = as_vector(name, value, 6)
    return (float(arr[0]), float(arr[1]), float(arr[2]), float(arr[3]), float(arr[4]),
            float(arr[5]))


def _positive(name: str, value: Vec6) -> None:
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
            object.__setattr__(self, name, _vec6(name, getattr(self, name)))
        require(all(v in (0.0, 1.0) for v in self.selection), ConfigError,
                f'selection: expected a diagonal of 0 and 1, got {self.selection}')
        _positive('m_d', self.m_d)
        _positive('c_d', self.c_d)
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
            object.__setattr__(self, name, _vec6(name, getattr(self, name)))
        require(all(v >= 0.0 for v in self.c1), ConfigError,
                f'c1: expected a diagonal with entries >= 0, got {self.c1}')
        require(all(v != 0.0 for v in self.c2), ConfigError,
                f'c2: expected a nonsingular diagonal (no zero entry), got {self.c2}')
        require(all(v <= 0.0 for v in self.a), ConfigError,
                f'a: expected a semi-negative diagonal (every entry <= 0), got {self.a}')
        _positive('d', self.d)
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
        object.__setattr__(self, 'kp', _vec6('kp', self.kp))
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
            k_i = _vec6('observer_k_i', self.observer_k_i)
            _positive('observer_k_i', k_i)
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
        try:
            data = yaml.safe_load(path.read_text())
        except yaml.YAMLError as exc:
            raise ConfigError(f'{path}: expected valid YAML, got {exc}') from exc
        require(isinstance(data, Mapping), ConfigError,
                f'{path}: expected a mapping at the top level, got {describe(data)}')
        _GAIN_SETS[key] = GainSet.from_mapping(data)
    return _GAIN_SETS[key]


_GAIN_SETS: dict[tuple[str, int], GainSet] = {}
"""Parsed gain sets by resolved file and modification time: each file version is read once."""


@dataclass(frozen=True)
class StartupConfig:
    """Start-up behaviour (DESIGN.md section 5, paper section 6.2.3).

    Phases, with ``t`` the time since motion start:

    - ``waiting`` for ``t < engage_delay_s``: the controller is inactive, its output is zero
      and its states (z, the adjustment velocity) are held at their reset values;
    - ``ramp`` for ``engage_delay_s <= t < engage_delay_s + ramp_s``: the adjustment velocity
      is limited per axis to ``ramp(t) * max_adjust_speed`` (per cycle ``|X_A| <=
      ramp(t) * max_adjust_speed * dT``) with ``ramp`` rising linearly from 0 to 1;
    - ``active`` afterwards: the hard safety limit ``max_adjust_speed`` still applies.

    Attributes:
        engage_delay_s: Delay between motion start and controller engagement (>= 0).
        ramp_s: Duration of the limited (ramped) phase (>= 0).
        max_adjust_speed_m_s: Translational adjustment speed limit (> 0).
        max_adjust_rot_rad_s: Rotational adjustment speed limit (> 0).
    """

    engage_delay_s: float = 2.0
    ramp_s: float = 4.0
    max_adjust_speed_m_s: float = 0.01
    max_adjust_rot_rad_s: float = 0.1

    def __post_init__(self) -> None:
        object.__setattr__(self, 'engage_delay_s',
                           as_float('engage_delay_s', self.engage_delay_s, non_negative=True))
        object.__setattr__(self, 'ramp_s', as_float('ramp_s', self.ramp_s, non_negative=True))
        object.__setattr__(self, 'max_adjust_speed_m_s', as_float(
            'max_adjust_speed_m_s', self.max_adjust_speed_m_s, positive=True))
        object.__setattr__(self, 'max_adjust_rot_rad_s', as_float(
            'max_adjust_rot_rad_s', self.max_adjust_rot_rad_s, positive=True))

    def phase(self, t_s: float) -> tuple[str, float]:
        """Return the phase and the ramp factor in [0, 1] at ``t_s`` after motion start.

        Args:
            t_s: Time since motion start.

        Returns:
            ``(phase, factor)`` with phase ``'waiting'``, ``'ramp'`` or ``'active'``.
        """
        if t_s < self.engage_delay_s:
            return 'waiting', 0.0
        t_ramp = t_s - self.engage_delay_s
        if t_ramp < self.ramp_s:
            return 'ramp', t_ramp / self.ramp_s
        return 'active', 1.0

    def speed_limit_si(self) -> Array:
        """Return the per-axis hard adjustment speed limit ``[v, v, v, w, w, w]`` in SI."""
        v, w = self.max_adjust_speed_m_s, self.max_adjust_rot_rad_s
        return np.array([v, v, v, w, w, w])


@dataclass(frozen=True)
class SafetyConfig:
    """Safety limits applied by :class:`dobhsmic.core.pipeline.ForceControlPipeline`.

    Attributes:
        force_limit_n: ``|F_hat_z|`` above this latches the ``backoff`` state (> 0).
        backoff_speed_m_s: Retraction speed along -Z of tool0 while backing off (> 0).
        joint_speed_scale: Fraction (0, 1] of the joint speed limits (paper Table 1) that a
            command may move per cycle.
        joint_limit_margin_rad: Margin kept inside the joint position limits (>= 0).
    """

    force_limit_n: float = 150.0
    backoff_speed_m_s: float = 0.005
    joint_speed_scale: float = 1.0
    joint_limit_margin_rad: float = 0.0

    def __post_init__(self) -> None:
        object.__setattr__(self, 'force_limit_n',
                           as_float('force_limit_n', self.force_limit_n, positive=True))
        object.__setattr__(self, 'backoff_speed_m_s',
                           as_float('backoff_speed_m_s', self.backoff_speed_m_s, positive=True))
        scale = as_float('joint_speed_scale', self.joint_speed_scale, positive=True)
        require(scale <= 1.0, ConfigError,
                f'joint_speed_scale: expected a number in (0, 1], got {scale}')
        object.__setattr__(self, 'joint_speed_scale', scale)
        object.__setattr__(self, 'joint_limit_margin_rad', as_float(
            'joint_limit_margin_rad', self.joint_limit_margin_rad, non_negative=True))


@dataclass(frozen=True)
class ControllerConfig:
    """Everything a force controller and the pipeline need besides the models.

    Attributes:
        type: One of :data:`CONTROLLER_TYPES` (``'none'``: no force controller).
        gain_set: The gain set (:data:`DEFAULT_GAIN_SET` by default).
        desired_wrench_tool0: F_d, the desired external wrench ON the robot in tool0
            (DESIGN.md section 4: pressing gives fz < 0, e.g. ``[0, 0, -40, 0, 0, 0]``). Only
            its force-controlled components ((I - S) F_d) are used.
        dt_s: Control cycle dT (> 0).
        startup: Start-up phases and adjustment limits.
        safety: Pipeline safety limits.
        force_dims_feedforward: True (default): the reference's motion along force-controlled
            axes is a feed-forward the controller adjusts around (the recorded planning
            trajectory of experiment 4 is followed and corrected); False: the paper's literal
            ``e_I = x - S x_d``, i.e. the reference is ignored along force-controlled axes.
            Both are identical when the reference does not move along those axes (exp. 1-3).
    """

    type: str = 'hsmic'
    gain_set: GainSet = field(default_factory=lambda: load_gain_set(DEFAULT_GAIN_SET))
    desired_wrench_tool0: Vec6 = (0.0, 0.0, DEFAULT_DESIRED_FORCE_N, 0.0, 0.0, 0.0)
    dt_s: float = CONTROL_DT_S
    startup: StartupConfig = field(default_factory=StartupConfig)
    safety: SafetyConfig = field(default_factory=SafetyConfig)
    force_dims_feedforward: bool = True

    def __post_init__(self) -> None:
        require(self.type in CONTROLLER_TYPES, ConfigError,
                f'type: expected one of {list(CONTROLLER_TYPES)}, got {describe(self.type)}')
        require(isinstance(self.gain_set, GainSet), ConfigError,
                f'gain_set: expected GainSet, got {type(self.gain_set).__name__}')
        object.__setattr__(self, 'desired_wrench_tool0',
                           _vec6('desired_wrench_tool0', self.desired_wrench_tool0))
        object.__setattr__(self, 'dt_s', as_float('dt_s', self.dt_s, positive=True))
        require(isinstance(self.startup, StartupConfig), ConfigError,
                f'startup: expected StartupConfig, got {type(self.startup).__name__}')
        require(isinstance(self.safety, SafetyConfig), ConfigError,
                f'safety: expected SafetyConfig, got {type(self.safety).__name__}')
        require(isinstance(self.force_dims_feedforward, bool), ConfigError,
                'force_dims_feedforward: expected true or false, got '
                f'{describe(self.force_dims_feedforward)}')

    @property
    def desired_force_n(self) -> float:
        """The desired tool0 fz (N, on the robot)."""
        return self.desired_wrench_tool0[2]
