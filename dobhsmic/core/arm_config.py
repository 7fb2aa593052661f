"""Per-robot configuration (``config/arms/<name>.yaml``): what a URDF does not say.

A vendor URDF carries the kinematics, the link inertias and usually effort limits, but
rarely the gear ratios, the rotor inertias or a friction model the observer can use. An arm
YAML has two sections:

``model`` (read here, used by the core and the nodes)
    ``urdf`` (a path or ``package://`` URI; the nodes may take the text from
    ``robot_description`` instead), ``joints`` (the arm's joints by name; other joints are
    locked), ``base_frame``, ``tool_frame``, an optional ``tool_mount``
    (:class:`dobhsmic.core.tool_mount.ToolMount`) and ``drives``: ``reduction_ratio``,
    ``motor_inertia_kg_m2``, ``effort_limit_nm``, ``coulomb_nm``, ``viscous_nm_s_rad``, one
    value per joint in ``joints`` order. A value given here wins over the URDF's
    (``<transmission>`` ``mechanicalReduction`` / ``motorInertia``, ``<limit effort>``,
    ``<dynamics friction damping>``); what neither gives defaults to N = 1, J_m = 0, no
    friction, and an effort limit is then an error.
``simulation`` (read by ``sim_bridge``)
    start configuration, workpiece placement, and how the simulation profile's per-joint
    numbers (made for the RB03A1-like arm) scale to this arm.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from dobhsmic.core.errors import ConfigError, as_vector, check_keys, require
from dobhsmic.core.paths import read_yaml, share_file
from dobhsmic.core.tool_mount import ToolMount

ARM_DIR = 'config/arms'
DRIVE_KEYS = ('reduction_ratio', 'motor_inertia_kg_m2', 'effort_limit_nm', 'coulomb_nm',
              'viscous_nm_s_rad')


@dataclass(frozen=True)
class DriveOverrides:
    """Per-joint drive data that override (or fill in for) the URDF; ``None`` = from URDF.

    Attributes:
        reduction_ratio: Gear ratio N per joint (> 0).
        motor_inertia_kg_m2: Rotor inertia J_m per joint, motor side (>= 0).
        effort_limit_nm: Peak joint torque per joint (> 0).
        coulomb_nm: Nominal Coulomb friction f2 per joint (>= 0).
        viscous_nm_s_rad: Nominal viscous friction f1 per joint (>= 0).
    """

    reduction_ratio: tuple[float, ...] | None = None
    motor_inertia_kg_m2: tuple[float, ...] | None = None
    effort_limit_nm: tuple[float, ...] | None = None
    coulomb_nm: tuple[float, ...] | None = None
    viscous_nm_s_rad: tuple[float, ...] | None = None

    @classmethod
    def from_mapping(cls, raw: dict[str, Any] | None, n_joints: int) -> DriveOverrides:
        """Validate the ``drives`` section for ``n_joints`` joints.

        Raises:
            ConfigError: On unknown keys, wrong lengths or out-of-range values.
        """
        raw = raw or {}
        require(isinstance(raw, dict), ConfigError, f'drives: expected a mapping, got {raw!r}')
        unknown = sorted(set(raw) - set(DRIVE_KEYS))
        require(not unknown, ConfigError,
                f'drives: expected keys among {list(DRIVE_KEYS)}, got unknown {unknown}')
        values: dict[str, tuple[float, ...] | None] = {}
        for key in DRIVE_KEYS:
            if raw.get(key) is None:
                values[key] = None
                continue
            vec = as_vector(f'drives.{key}', raw[key], n_joints)
            strict = key in ('reduction_ratio', 'effort_limit_nm')
            ok = bool(np.all(vec > 0.0)) if strict else bool(np.all(vec >= 0.0))
            require(ok, ConfigError, f'drives.{key}: expected {n_joints} values '
                    f'{"> 0" if strict else ">= 0"}, got {vec.tolist()}')
            values[key] = tuple(float(v) for v in vec)
        return cls(**values)


@dataclass(frozen=True)
class ArmConfig:
    """The ``model`` section of an arm YAML (module docstring).

    Attributes:
        name: Arm name (the YAML's ``name``).
        urdf: URDF path or ``package://`` URI (``None``: the caller supplies the text).
        joint_names: The arm's joints by name; the model keeps them in URDF tree order.
        base_frame: Frame poses are expressed in (a frame fixed to the URDF root).
        tool_frame: The controlled frame (the tool tip).
        ft_sensor_frame: The F/T sensor measuring frame (``None`` if the arm has none).
        tool_mount: Tool to append to the URDF (``None``: the URDF has the tool already).
        drives: Drive data overriding the URDF.
        locked_joints: Positions (rad or m) of joints the model locks (default 0).
        source_file: The YAML it came from (``None`` when built in code).
        simulation: The raw ``simulation`` section (parsed by ``sim_bridge``).
    """

    name: str
    urdf: str | None
    joint_names: tuple[str, ...]
    base_frame: str | None = None
    tool_frame: str = 'tool0'
    ft_sensor_frame: str | None = 'ft_sensor'
    tool_mount: ToolMount | None = None
    drives: DriveOverrides = DriveOverrides()
    locked_joints: tuple[tuple[str, float], ...] = ()
    source_file: str | None = None
    simulation: dict[str, Any] | None = None

    @property
    def n(self) -> int:
        """Number of arm joints."""
        return len(self.joint_names)

    @classmethod
    def load(cls, name_or_path: str | Path) -> ArmConfig:
        """Load ``config/arms/<name>.yaml`` (by arm name) or a YAML path.

        Raises:
            ConfigError: Missing file, unknown keys or invalid values.
        """
        path = Path(name_or_path)
        if path.suffix not in ('.yaml', '.yml'):
            path = Path(ARM_DIR) / f'{name_or_path}.yaml'
        file = share_file(path)
        raw = read_yaml(file, 'arm YAML')
        try:
            return cls.from_mapping(raw, source_file=str(file))
        except ConfigError as exc:
            raise ConfigError(f'{file}: {exc}') from exc

    @classmethod
    def from_mapping(cls, raw: Any, *, source_file: str | None = None) -> ArmConfig:
        """Build from a parsed arm YAML (keys ``name``, ``model``, ``simulation``).

        Raises:
            ConfigError: On unknown keys or invalid values.
        """
        require(isinstance(raw, dict), ConfigError,
                f'expected a mapping with name/model/simulation, got {type(raw).__name__}')
        unknown = sorted(set(raw) - {'name', 'model', 'simulation'})
        require(not unknown, ConfigError,
                f'expected keys among [model, name, simulation], got unknown {unknown}')
        require('name' in raw and 'model' in raw, ConfigError,
                f'expected keys name and model, got {sorted(raw)}')
        model = raw['model']
        require(isinstance(model, dict), ConfigError, f'model: expected a mapping, got {model!r}')
        check_keys('model', model, {'urdf', 'joints', 'base_frame', 'tool_frame',
                                    'ft_sensor_frame', 'tool_mount', 'drives', 'locked_joints'})
        joints = model.get('joints')
        require(isinstance(joints, list) and bool(joints)
                and all(isinstance(j, str) for j in joints), ConfigError,
                f'model.joints: expected a list of joint names, got {joints!r}')
        mount = (ToolMount.from_mapping(model['tool_mount'])
                 if model.get('tool_mount') is not None else None)
        tool_frame = str(model.get('tool_frame', mount.tool_frame if mount else 'tool0'))
        ft_default = mount.ft_sensor_frame if mount else 'ft_sensor'
        locked = model.get('locked_joints') or {}
        require(isinstance(locked, dict), ConfigError,
                f'model.locked_joints: expected a mapping name -> position, got {locked!r}')
        return cls(
            name=str(raw['name']),
            urdf=None if model.get('urdf') is None else str(model['urdf']),
            joint_names=tuple(joints),
            base_frame=None if model.get('base_frame') is None else str(model['base_frame']),
            tool_frame=tool_frame,
            ft_sensor_frame=(None if 'ft_sensor_frame' in model
                             and model['ft_sensor_frame'] is None
                             else str(model.get('ft_sensor_frame', ft_default))),
            tool_mount=mount,
            drives=DriveOverrides.from_mapping(model.get('drives'), len(joints)),
            locked_joints=tuple((str(k), float(v)) for k, v in locked.items()),
            source_file=source_file,
            simulation=raw.get('simulation'))
