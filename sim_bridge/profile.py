"""Simulation profiles: every number the simulator uses, loaded from ``config/profiles``.

A profile (DESIGN.md section 7) describes the simulated hardware: servo drive bandwidths, the
motor-signal and F/T sensor noise, the true joint friction, the workpiece contact and how the
nominal (controller) model differs from the true one. :meth:`SimProfile.load` reads
``config/profiles/<name>.yaml`` (or a path) and validates every field; an invalid value raises
:class:`dobhsmic.core.errors.ConfigError` with an "expected X, got Y" message.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
import math
from pathlib import Path
from typing import Any

import numpy as np

from dobhsmic.core.errors import ConfigError, as_vector, check_keys, require
from dobhsmic.core.paths import read_yaml, share_file

Vector6 = tuple[float, ...]
"""One value per joint (six for the RB03A1-like arm the shipped profiles describe)."""
Vector3 = tuple[float, float, float]

PROFILE_DIR = 'config/profiles'


def _vec(name: str, value: Any, size: int | None, *, positive: bool = False,
         nonnegative: bool = False) -> tuple[float, ...]:
    """Validate a vector of ``size`` values (``None``: one per joint, any length >= 1)."""
    if size is None:
        size = max(1, len(value)) if isinstance(value, (list, tuple)) else 1
    arr = as_vector(name, value, size)
    if positive:
        require(bool(np.all(arr > 0.0)), ConfigError,
                f'{name}: expected {size} numbers > 0, got {arr.tolist()}')
    if nonnegative:
        require(bool(np.all(arr >= 0.0)), ConfigError,
                f'{name}: expected {size} numbers >= 0, got {arr.tolist()}')
    return tuple(float(v) for v in arr)


def _positive(name: str, value: float) -> None:
    require(math.isfinite(value) and value > 0.0, ConfigError,
            f'{name}: expected a finite number > 0, got {value!r}')


def _nonnegative(name: str, value: float) -> None:
    require(math.isfinite(value) and value >= 0.0, ConfigError,
            f'{name}: expected a finite number >= 0, got {value!r}')


@dataclass(frozen=True)
class ServoConfig:
    """Cascade position-P / velocity-PI drive (see :mod:`sim_bridge.servo`).

    Attributes:
        position_bandwidth_hz: Closed-loop position bandwidth; ``Kp = 2*pi*f`` (1/s).
        velocity_bandwidth_hz: Closed-loop velocity bandwidth; ``Kv = J_ref * 2*pi*f``.
        velocity_integral_time_s: Integral time ``Ti`` of the velocity PI.
        command_delay_cycles: Control cycles between command arrival and application.
        velocity_feedforward: Add the command difference quotient to the velocity reference.
    """

    position_bandwidth_hz: float = 20.0
    velocity_bandwidth_hz: float = 100.0
    velocity_integral_time_s: float = 0.02
    command_delay_cycles: int = 1
    velocity_feedforward: bool = True

    def __post_init__(self) -> None:
        _positive('servo.position_bandwidth_hz', self.position_bandwidth_hz)
        _positive('servo.velocity_bandwidth_hz', self.velocity_bandwidth_hz)
        _positive('servo.velocity_integral_time_s', self.velocity_integral_time_s)
        require(self.velocity_bandwidth_hz >= 2.0 * self.position_bandwidth_hz, ConfigError,
                'servo.velocity_bandwidth_hz: expected >= 2 * position_bandwidth_hz '
                f'({2.0 * self.position_bandwidth_hz}), got {self.velocity_bandwidth_hz}')
        require(isinstance(self.command_delay_cycles, int) and 0 <= self.command_delay_cycles
                <= 100, ConfigError,
                f'servo.command_delay_cycles: expected an integer in [0, 100], got '
                f'{self.command_delay_cycles!r}')
        require(isinstance(self.velocity_feedforward, bool), ConfigError,
                f'servo.velocity_feedforward: expected a bool, got '
                f'{self.velocity_feedforward!r}')


@dataclass(frozen=True)
class SignalConfig:
    """Motor-signal models: effort noise and ripple, encoder, velocity noise.

    Attributes:
        torque_noise_std_nm: White noise on the measured joint torque, per joint.
        torque_ripple_amplitude_nm: Ripple amplitude ``a`` of ``a*sin(h*N*q + phi)``.
        torque_ripple_harmonic: Harmonic ``h`` per motor revolution (6 for the paper_like arm).
        encoder_bits_per_motor_rev: Encoder resolution per motor revolution; 0 = ideal.
        velocity_noise_std_rad_s: White noise on the joint velocity signal.
    """

    torque_noise_std_nm: Vector6 = (0.0,) * 6
    torque_ripple_amplitude_nm: Vector6 = (0.0,) * 6
    torque_ripple_harmonic: int = 6
    encoder_bits_per_motor_rev: int = 0
    velocity_noise_std_rad_s: float = 0.0

    def __post_init__(self) -> None:
        _vec('signals.torque_noise_std_nm', self.torque_noise_std_nm, None, nonnegative=True)
        _vec('signals.torque_ripple_amplitude_nm', self.torque_ripple_amplitude_nm, None,
             nonnegative=True)
        require(isinstance(self.torque_ripple_harmonic, int)
                and self.torque_ripple_harmonic >= 0, ConfigError,
                'signals.torque_ripple_harmonic: expected an integer >= 0, got '
                f'{self.torque_ripple_harmonic!r}')
        require(isinstance(self.encoder_bits_per_motor_rev, int)
                and 0 <= self.encoder_bits_per_motor_rev <= 32, ConfigError,
                'signals.encoder_bits_per_motor_rev: expected an integer in [0, 32] '
                f'(0 = ideal), got {self.encoder_bits_per_motor_rev!r}')
        _nonnegative('signals.velocity_noise_std_rad_s', self.velocity_noise_std_rad_s)


@dataclass(frozen=True)
class FrictionConfig:
    """True joint friction: viscous + Coulomb with a Stribeck rise at low speed.

    ``tau_f = f_v*dq + (f_c + (r - 1)*f_c*exp(-(dq/v_s)**2)) * sign(dq)`` where ``r`` is the
    Stribeck peak ratio (static peak = ``r * f_c``); ``r = 1`` gives eq. 2 exactly.

    Attributes:
        coulomb_nm: Coulomb friction f_c per joint.
        viscous_nm_s_rad: Viscous coefficient f_v per joint.
        stribeck_peak_ratio: Static peak over Coulomb level (>= 1).
        stribeck_velocity_rad_s: Stribeck velocity v_s.
        sign_velocity_rad_s: Velocity scale of the smooth sign ``tanh(dq / scale)``; the
            default equals :class:`dobhsmic.core.friction.FrictionModel`'s, so in ``ideal``
            the true friction is exactly the eq. 2 model an observer built on the true
            parameters uses.
    """

    coulomb_nm: Vector6 = (0.0,) * 6
    viscous_nm_s_rad: Vector6 = (0.0,) * 6
    stribeck_peak_ratio: float = 1.0
    stribeck_velocity_rad_s: float = 0.01
    sign_velocity_rad_s: float = 1e-3

    def __post_init__(self) -> None:
        _vec('friction.coulomb_nm', self.coulomb_nm, None, nonnegative=True)
        _vec('friction.viscous_nm_s_rad', self.viscous_nm_s_rad, None, nonnegative=True)
        require(math.isfinite(self.stribeck_peak_ratio) and self.stribeck_peak_ratio >= 1.0,
                ConfigError, 'friction.stribeck_peak_ratio: expected a number >= 1, got '
                f'{self.stribeck_peak_ratio!r}')
        _positive('friction.stribeck_velocity_rad_s', self.stribeck_velocity_rad_s)
        _positive('friction.sign_velocity_rad_s', self.sign_velocity_rad_s)


@dataclass(frozen=True)
class FtSensorConfig:
    """F/T sensor white noise in the sensor frame.

    Attributes:
        force_noise_std_n: Noise on fx, fy, fz.
        torque_noise_std_nm: Noise on mx, my, mz.
    """

    force_noise_std_n: Vector3 = (0.0, 0.0, 0.0)
    torque_noise_std_nm: Vector3 = (0.0, 0.0, 0.0)

    def __post_init__(self) -> None:
        _vec('ft_sensor.force_noise_std_n', self.force_noise_std_n, 3, nonnegative=True)
        _vec('ft_sensor.torque_noise_std_nm', self.torque_noise_std_nm, 3, nonnegative=True)


@dataclass(frozen=True)
class ContactConfig:
    """Workpiece contact (see :mod:`sim_bridge.world` for how MuJoCo is parameterised).

    Attributes:
        normal_stiffness_n_m: Normal stiffness k (force over penetration).
        damping_ratio: Normal damping over critical damping ``2*sqrt(k*m_eff)``.
        friction_coefficient: Coulomb coefficient mu (elliptic cone).
    """

    normal_stiffness_n_m: float = 20000.0
    damping_ratio: float = 1.0
    friction_coefficient: float = 0.15

    def __post_init__(self) -> None:
        _positive('contact.normal_stiffness_n_m', self.normal_stiffness_n_m)
        _nonnegative('contact.damping_ratio', self.damping_ratio)
        require(math.isfinite(self.friction_coefficient)
                and 0.0 <= self.friction_coefficient <= 2.0, ConfigError,
                'contact.friction_coefficient: expected a number in [0, 2], got '
                f'{self.friction_coefficient!r}')


@dataclass(frozen=True)
class NominalModelConfig:
    """How the nominal (observer/controller) model differs from the true one.

    Attributes:
        link_mass_scale: Factor on each link mass.
        com_shift_m: Length of the CoM shift of each link.
        tool_mass_kg: Nominal tool mass.
        coulomb_scale: Nominal Coulomb f2 = scale * true f_c.
        viscous_scale: Nominal viscous f1 = scale * true f_v.
    """

    link_mass_scale: Vector6 = (1.0,) * 6
    com_shift_m: float = 0.0
    tool_mass_kg: float = 0.45
    coulomb_scale: float = 1.0
    viscous_scale: float = 1.0

    def __post_init__(self) -> None:
        _vec('nominal_model.link_mass_scale', self.link_mass_scale, None, positive=True)
        _nonnegative('nominal_model.com_shift_m', self.com_shift_m)
        _positive('nominal_model.tool_mass_kg', self.tool_mass_kg)
        _nonnegative('nominal_model.coulomb_scale', self.coulomb_scale)
        _nonnegative('nominal_model.viscous_scale', self.viscous_scale)


@dataclass(frozen=True)
class SimProfile:
    """A complete simulation profile (DESIGN.md section 7).

    Attributes:
        name: Profile name (``paper_like``, ``ideal``, ...).
        physics_dt_s: MuJoCo time step; must divide the 1 ms control cycle.
        servo: Drive configuration.
        signals: Motor-signal models.
        friction: True joint friction.
        ft_sensor: F/T sensor noise.
        contact: Workpiece contact.
        nominal_model: Nominal-model perturbation.
        control_dt_s: Control cycle (1 ms, DESIGN.md section 5).
        arm: The arm the per-joint numbers are scaled to (``''``: as written, for the
            RB03A1-like arm; see :meth:`sim_bridge.arm.SimArm.scale_profile`).
    """

    name: str
    physics_dt_s: float
    servo: ServoConfig
    signals: SignalConfig
    friction: FrictionConfig
    ft_sensor: FtSensorConfig
    contact: ContactConfig
    nominal_model: NominalModelConfig
    control_dt_s: float = 0.001
    arm: str = ''

    def __post_init__(self) -> None:
        require(isinstance(self.name, str) and bool(self.name), ConfigError,
                f'name: expected a non-empty string, got {self.name!r}')
        _positive('physics_dt_s', self.physics_dt_s)
        _positive('control_dt_s', self.control_dt_s)
        per_joint = {'friction.coulomb_nm': self.friction.coulomb_nm,
                     'friction.viscous_nm_s_rad': self.friction.viscous_nm_s_rad,
                     'signals.torque_noise_std_nm': self.signals.torque_noise_std_nm,
                     'signals.torque_ripple_amplitude_nm': self.signals.torque_ripple_amplitude_nm,
                     'nominal_model.link_mass_scale': self.nominal_model.link_mass_scale}
        size = len(self.friction.coulomb_nm)
        for key, values in per_joint.items():
            require(len(values) == size, ConfigError,
                    f'{key}: expected {size} values (one per joint, as friction.coulomb_nm), '
                    f'got {len(values)}')
        ratio = self.control_dt_s / self.physics_dt_s
        require(abs(ratio - round(ratio)) < 1e-9 and round(ratio) >= 1, ConfigError,
                f'physics_dt_s: expected a divisor of control_dt_s = {self.control_dt_s} s, '
                f'got {self.physics_dt_s}')

    @property
    def substeps(self) -> int:
        """Physics steps per control cycle."""
        return int(round(self.control_dt_s / self.physics_dt_s))

    @classmethod
    def load(cls, name_or_path: str | Path) -> SimProfile:
        """Load a profile by name (``'paper_like'``) or YAML path.

        Args:
            name_or_path: A profile name under ``config/profiles`` or a YAML file.

        Returns:
            The validated profile.

        Raises:
            ConfigError: Missing file, unknown or missing keys, invalid values.
        """
        path = Path(name_or_path)
        if path.suffix not in ('.yaml', '.yml'):
            path = Path(PROFILE_DIR) / f'{name_or_path}.yaml'
        file = share_file(path)
        raw = read_yaml(file, 'profile')
        require(isinstance(raw, dict), ConfigError,
                f'{file}: expected a mapping, got {type(raw).__name__}')
        try:
            return cls.from_dict(raw)
        except ConfigError as exc:
            raise ConfigError(f'{file}: {exc}') from exc

    @classmethod
    def from_dict(cls, raw: dict[str, Any]) -> SimProfile:
        """Build a profile from a parsed YAML mapping.

        Args:
            raw: Mapping with the keys of ``config/profiles/*.yaml``.

        Returns:
            The validated profile.

        Raises:
            ConfigError: Unknown or missing keys, invalid values.
        """
        sections: dict[str, type] = {
            'servo': ServoConfig, 'signals': SignalConfig, 'friction': FrictionConfig,
            'ft_sensor': FtSensorConfig, 'contact': ContactConfig,
            'nominal_model': NominalModelConfig}
        top = {'name', 'physics_dt_s', 'control_dt_s', *sections}
        unknown = sorted(set(raw) - top)
        require(not unknown, ConfigError,
                f'expected keys among {sorted(top)}, got unknown {unknown}')
        for key in ('name', 'physics_dt_s', *sections):
            require(key in raw, ConfigError, f'expected key {key!r}, got none')
        built: dict[str, Any] = {}
        for key, kind in sections.items():
            section = raw[key]
            require(isinstance(section, dict), ConfigError,
                    f'{key}: expected a mapping, got {section!r}')
            check_keys(key, section, {f.name for f in dataclasses.fields(kind)})
            values = {k: _convert(v) for k, v in section.items()}
            try:
                built[key] = kind(**values)
            except (TypeError, ValueError) as exc:
                if isinstance(exc, ConfigError):
                    raise
                raise ConfigError(f'{key}: expected valid values, got {section!r}') from exc
        try:
            dt = float(raw['physics_dt_s'])
            control = float(raw.get('control_dt_s', 0.001))
        except (TypeError, ValueError) as exc:
            raise ConfigError(f'physics_dt_s: expected a number, got '
                              f'{raw["physics_dt_s"]!r}') from exc
        return cls(name=str(raw['name']), physics_dt_s=dt, control_dt_s=control, **built)


def _convert(value: Any) -> Any:
    """YAML lists become float tuples; ints and bools stay; other numbers become floats."""
    if isinstance(value, list):
        try:
            return tuple(float(v) for v in value)
        except (TypeError, ValueError) as exc:
            raise ConfigError(f'expected a list of numbers, got {value!r}') from exc
    if isinstance(value, bool) or isinstance(value, int):
        return value
    if isinstance(value, float):
        return value
    return value
