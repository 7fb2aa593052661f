"""Every setting of the identification procedure, with its default, in one place.

:class:`IdentificationSettings` composes the settings of each step (sweeps, excitation,
inertial fit, limits, run-time safety) and the few procedure-wide ones. It loads from a
nested mapping (a YAML file or ``--set`` overrides), rejecting unknown keys;
:func:`settings_from_overrides` is the one parser of the command lines' ``--set KEY=VALUE``
and ``--short`` (in-process ``dobhsmic identify`` and ``--ros`` alike).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field, fields, replace
from typing import Any

from dobhsmic.core.errors import ConfigError, as_float, describe, require
from dobhsmic.core.identification.excitation import ExcitationSettings
from dobhsmic.core.identification.execution import SafetySettings
from dobhsmic.core.identification.friction_sweeps import SweepSettings
from dobhsmic.core.identification.inertial_fit import InertialFitSettings
from dobhsmic.core.identification.limits import MotionLimits, WorkspaceBox

SHORT_PROCEDURE: Mapping[str, Mapping[str, Any]] = {
    'sweep': {'speeds_rad_s': [0.002, 0.005, 0.01, 0.02, 0.035, 0.06, 0.12],
              'min_steady_s': 1.0, 'max_steady_s': 1.0},
    'excitation': {'periods': 1, 'ramp_s': 2.0, 'candidates': 10}}
"""The short procedure (``--short``): about 190 s of motion on a 6-joint arm instead of 630 s."""


@dataclass(frozen=True)
class IdentificationSettings:
    """The whole procedure.

    Attributes:
        sweep: Friction sweeps.
        excitation: Inertial excitation.
        inertial: Inertial fit signal processing.
        limits: Motion limits every planned motion must respect.
        safety: Run-time checks.
        joints: Joints swept for friction (0-based; empty: all).
        base_configuration_rad: Configuration the sweeps and the excitation are centred on
            (empty: where the robot is when the procedure starts).
        sign_velocity_rad_s: Smooth-sign scale of the identified friction law, rad/s.
        friction_p_value: Significance level of the Stribeck extension.
        ripple_max_order: Highest ripple order scanned.
        ripple_order: Datasheet ripple order (0: take the scan's most significant).
        ripple_significance: Amplitude / standard error needed to keep a ripple.
        base_samples: Random samples of the base-parameter reduction (0: 30 n).
    """

    sweep: SweepSettings = field(default_factory=SweepSettings)
    excitation: ExcitationSettings = field(default_factory=ExcitationSettings)
    inertial: InertialFitSettings = field(default_factory=InertialFitSettings)
    limits: MotionLimits = field(default_factory=MotionLimits)
    safety: SafetySettings = field(default_factory=SafetySettings)
    joints: tuple[int, ...] = ()
    base_configuration_rad: tuple[float, ...] = ()
    sign_velocity_rad_s: float = 1e-3
    friction_p_value: float = 0.01
    ripple_max_order: int = 12
    ripple_order: int = 0
    ripple_significance: float = 5.0
    base_samples: int = 0

    def __post_init__(self) -> None:
        as_float('identification.sign_velocity_rad_s', self.sign_velocity_rad_s, positive=True)
        p = as_float('identification.friction_p_value', self.friction_p_value, positive=True)
        require(p < 1.0, ConfigError,
                f'identification.friction_p_value: expected a value in (0, 1), got {p}')
        for name in ('ripple_max_order', 'ripple_order', 'base_samples'):
            value = getattr(self, name)
            require(isinstance(value, int) and value >= 0, ConfigError,
                    f'identification.{name}: expected an integer >= 0, got {value!r}')
        require(self.ripple_max_order >= 1, ConfigError,
                f'identification.ripple_max_order: expected >= 1, got {self.ripple_max_order}')
        as_float('identification.ripple_significance', self.ripple_significance,
                 positive=True)
        require(all(isinstance(j, int) and j >= 0 for j in self.joints), ConfigError,
                f'identification.joints: expected joint indices >= 0, got {list(self.joints)}')

    def swept_joints(self, n: int) -> tuple[int, ...]:
        """The joints swept for friction on an ``n``-joint arm.

        Raises:
            ConfigError: When an index is not a joint of the arm.
        """
        joints = self.joints or tuple(range(n))
        require(all(j < n for j in joints), ConfigError,
                f'identification.joints: expected indices below {n}, got {list(joints)}')
        return tuple(joints)

    @classmethod
    def from_mapping(cls, raw: Mapping[str, Any]) -> IdentificationSettings:
        """Build from a nested mapping.

        Sections ``sweep``, ``excitation``, ``inertial``, ``limits`` (with
        ``limits.workspace``) and ``safety``; the other keys are top level.

        Raises:
            ConfigError: On unknown keys or invalid values.
        """
        sections: dict[str, type] = {'sweep': SweepSettings, 'excitation': ExcitationSettings,
                                     'inertial': InertialFitSettings, 'limits': MotionLimits,
                                     'safety': SafetySettings}
        kwargs: dict[str, Any] = {}
        top = {f.name for f in fields(cls)} - set(sections)
        for key, value in raw.items():
            if key in sections:
                kwargs[key] = _section(key, sections[key], value)
            elif key in top:
                kwargs[key] = tuple(value) if isinstance(value, list) else value
            else:
                raise ConfigError(f'identification: expected keys among '
                                  f'{sorted(top | set(sections))}, got {key!r}')
        return cls(**kwargs)

    def replace(self, **changes: Any) -> IdentificationSettings:
        """A copy with top-level fields changed."""
        return replace(self, **changes)


def _section(name: str, cls: type, value: Any) -> Any:
    require(isinstance(value, Mapping), ConfigError,
            f'identification.{name}: expected a mapping, got {describe(value)}')
    allowed = {f.name for f in fields(cls) if f.init}
    unknown = sorted(set(value) - allowed)
    require(not unknown, ConfigError,
            f'identification.{name}: expected keys among {sorted(allowed)}, got {unknown}')
    kwargs = {k: tuple(v) if isinstance(v, list) else v for k, v in value.items()}
    if cls is MotionLimits and isinstance(kwargs.get('workspace'), Mapping):
        box = dict(kwargs['workspace'])
        box = {k: tuple(v) if isinstance(v, list) else v for k, v in box.items()}
        kwargs['workspace'] = WorkspaceBox(**box)
    try:
        return cls(**kwargs)
    except TypeError as exc:
        raise ConfigError(f'identification.{name}: expected valid fields, got {exc}') from exc


def settings_from_overrides(overrides: list[str], short: bool = False,
                            ) -> IdentificationSettings:
    """The procedure settings of a command line.

    Args:
        overrides: ``KEY=VALUE`` items, dotted keys into the sections
            (``sweep.speeds_rad_s=[0.002, 0.01]``), YAML values.
        short: Start from :data:`SHORT_PROCEDURE` instead of the full procedure.

    Raises:
        ConfigError: On a malformed item, an unknown key or an invalid value.
    """
    import yaml

    raw: dict[str, Any] = {k: dict(v) for k, v in (SHORT_PROCEDURE if short else {}).items()}
    for item in overrides:
        require('=' in item, ConfigError, f'--set: expected KEY=VALUE, got {item!r}')
        key, text = item.split('=', 1)
        node = raw
        parts = key.strip().split('.')
        for part in parts[:-1]:
            node = node.setdefault(part, {})
            require(isinstance(node, dict), ConfigError,
                    f'--set {key}: expected {part} to be a section, got a value')
        try:
            node[parts[-1]] = yaml.safe_load(text)
        except yaml.YAMLError as exc:
            raise ConfigError(f'--set {key}: expected a YAML value, got {text!r}') from exc
    return IdentificationSettings.from_mapping(raw) if raw else IdentificationSettings()
