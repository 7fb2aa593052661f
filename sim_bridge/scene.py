"""The scene of a simulated run: profile, seed, workpiece and start pose.

A scenario file (``config/scenarios/*.yaml``, the experiment harness's format,
:mod:`sim_experiments.scenario`) names the simulated cell in five sections: ``arm``,
``profile``, ``seed``, ``workpiece`` and ``start``. This module owns those (:class:`Scene`) and
turns them into the simulator's objects: the workpiece (:func:`make_workpiece`), the
profile with the workpiece's contact overrides (:func:`scene_profile`), the compiled world
(:func:`build_sim_world`) and the initial joint configuration (:func:`start_configuration`).
The ``servo_bridge`` node reads only these sections of a scenario file
(:func:`load_scene`); the harness validates the whole file.

The arm (``arm``, ``config/arms/<name>.yaml``, :mod:`sim_bridge.arm`; default the RB03A1-like
arm the scenarios are written for) places the cell: its ``cell_offset_m`` shifts the
workpiece (height and centre) and the start point into the arm's reach
(:func:`place_workpiece`, :func:`place_start`), and the profile's per-joint numbers are scaled
to it (:func:`scene_profile`). For the RB03A1-like arm both are the identity.
"""

from __future__ import annotations

from collections.abc import Mapping
import dataclasses
from dataclasses import dataclass, field
import math
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from dobhsmic.core.errors import ConfigError, describe, require
from dobhsmic.core.paths import read_yaml, share_file
from dobhsmic.core.settings import parse

Array = NDArray[np.float64]

WORKPIECE_TYPES = ('planar', 'curved')
DEFAULT_PROFILE = 'paper_like'
DEFAULT_SEED = 0
DEFAULT_ARM = 'rb03a1_like'
SCENE_KEYS = ('arm', 'profile', 'seed', 'workpiece', 'start')
"""The sections of a scenario file that describe the simulated cell."""


@dataclass(frozen=True)
class WorkpieceSpec:
    """Which workpiece the world holds and where (``sim_bridge.world``).

    Attributes:
        type: ``'planar'`` (experiments 1-3, ``PlanarWorkpiece``) or ``'curved'``
            (experiment 4, ``CurvedWorkpiece``).
        height_m: Planar: height of the top face; curved: height of the apex (``base_link``).
        params: Further keyword arguments of the workpiece class (``centre_xy_m``,
            ``size_xy_m``, ``thickness_m`` / ``apex_xy_m``, ``radius_m``), checked against its
            fields.
        stiffness_n_m: Normal contact stiffness of this workpiece, N/m (None: the profile's,
            20 kN/m for ``paper_like``). A variant, recorded in metrics.json
            (``contact_stiffness_n_m``); the profile file itself is never changed.
        friction_coefficient: Coulomb coefficient of this workpiece (None: the profile's).
    """

    type: str = 'planar'
    height_m: float = 0.25
    params: Mapping[str, Any] = field(default_factory=dict)
    stiffness_n_m: float | None = None
    friction_coefficient: float | None = None

    def __post_init__(self) -> None:
        require(self.type in WORKPIECE_TYPES, ConfigError,
                f'workpiece.type: expected one of {", ".join(WORKPIECE_TYPES)}, '
                f'got {self.type!r}')
        require(self.stiffness_n_m is None or (math.isfinite(self.stiffness_n_m)
                                               and self.stiffness_n_m > 0.0), ConfigError,
                f'workpiece.stiffness_n_m: expected a positive number or null, got '
                f'{self.stiffness_n_m!r}')
        require(self.friction_coefficient is None or (
            math.isfinite(self.friction_coefficient)
            and 0.0 <= self.friction_coefficient <= 2.0), ConfigError,
            f'workpiece.friction_coefficient: expected a number in [0, 2] or null, got '
            f'{self.friction_coefficient!r}')


@dataclass(frozen=True)
class StartSpec:
    """Initial pose: tool pointing down (tool0 Z = -base Z, tool0 X = base X).

    Attributes:
        tool_xy_m: Start point of the tool0 origin in ``base_link`` (x, y).
        penetration_m: Initial depth of the tool0 origin below the workpiece surface; at the
            ``paper_like`` contact stiffness of 20 kN/m, 1.5 mm gives about -30 N.
    """

    tool_xy_m: tuple[float, ...] = (0.30, -0.05)
    penetration_m: float = 0.0015

    def __post_init__(self) -> None:
        require(len(self.tool_xy_m) == 2, ConfigError,
                f'start.tool_xy_m: expected 2 numbers, got {list(self.tool_xy_m)}')
        require(0.0 <= self.penetration_m <= 0.01, ConfigError,
                f'start.penetration_m: expected 0 <= value <= 0.01 m, got {self.penetration_m}')


@dataclass(frozen=True)
class Scene:
    """The simulated cell: the scene sections of a scenario file.

    Attributes:
        arm: The simulated arm (``config/arms/<name>.yaml`` name or path).
        profile: Simulation profile name or path (``config/profiles/``).
        seed: The one seed of every random draw of the simulator.
        workpiece: The workpiece.
        start: Initial pose and penetration.
    """

    arm: str = DEFAULT_ARM
    profile: str = DEFAULT_PROFILE
    seed: int = DEFAULT_SEED
    workpiece: WorkpieceSpec = field(default_factory=WorkpieceSpec)
    start: StartSpec = field(default_factory=StartSpec)


def resolve_scenario_file(path: str | Path) -> Path:
    """Find a scenario file: a path, or a name under ``config/scenarios/``.

    Args:
        path: ``'exp1'``, ``'exp1.yaml'`` or a path to a YAML file.

    Returns:
        The existing file.

    Raises:
        ConfigError: When no such file exists.
    """
    candidate = Path(path)
    if candidate.exists():
        return candidate.resolve()
    name = candidate.name if candidate.suffix in ('.yaml', '.yml') else f'{candidate.name}.yaml'
    try:
        return share_file(Path('config/scenarios') / name)
    except ConfigError:
        raise ConfigError(f'scenario: expected an existing YAML file or a name under '
                          f'config/scenarios/, got {str(path)!r}') from None


def read_scenario_file(path: str | Path) -> tuple[Path, dict[str, Any]]:
    """Read a scenario file as a plain mapping (not validated).

    Args:
        path: Scenario YAML path or a name under ``config/scenarios/`` (``'exp3'``).

    Returns:
        ``(file, mapping)``.

    Raises:
        ConfigError: On a missing file, YAML errors or a top level that is not a mapping.
    """
    file = resolve_scenario_file(path)
    raw = read_yaml(file, 'scenario')
    if raw is None:
        raw = {}
    require(isinstance(raw, dict), ConfigError,
            f'{file}: expected a mapping at the top level, got {describe(raw)}')
    return file, raw


def load_scene(path: str | Path) -> Scene:
    """The scene sections (:data:`SCENE_KEYS`) of a scenario file, validated.

    Args:
        path: Scenario YAML path or a name under ``config/scenarios/``.

    Returns:
        The scene; the file's other sections are the harness's and are not read here.

    Raises:
        ConfigError: On a missing file, YAML errors or invalid scene values.
    """
    file, raw = read_scenario_file(path)
    picked = {key: raw[key] for key in SCENE_KEYS if key in raw}
    try:
        return parse(Scene, picked, label='scenario')
    except ConfigError as exc:
        raise ConfigError(f'{file.name}: {exc}') from exc


def place_workpiece(spec: WorkpieceSpec, arm: str = DEFAULT_ARM) -> WorkpieceSpec:
    """The workpiece moved by the arm's ``cell_offset_m`` (height and centre or apex).

    Args:
        spec: The workpiece section as written (for the RB03A1-like arm).
        arm: The arm.

    Returns:
        ``spec`` itself for a zero offset, else the shifted copy.
    """
    from sim_bridge import world
    from sim_bridge.arm import load_sim_arm

    dx, dy, dz = load_sim_arm(arm).cell_offset_m
    if (dx, dy, dz) == (0.0, 0.0, 0.0):
        return spec
    cls: type = world.PlanarWorkpiece if spec.type == 'planar' else world.CurvedWorkpiece
    key = 'centre_xy_m' if spec.type == 'planar' else 'apex_xy_m'
    default = next(f.default for f in dataclasses.fields(cls) if f.name == key)
    x, y = spec.params.get(key, default)
    params = dict(spec.params, **{key: (float(x) + dx, float(y) + dy)})
    return dataclasses.replace(spec, height_m=spec.height_m + dz, params=params)


def place_start(start: StartSpec, arm: str = DEFAULT_ARM) -> StartSpec:
    """The start point moved by the arm's ``cell_offset_m`` (x, y)."""
    from sim_bridge.arm import load_sim_arm

    dx, dy, _ = load_sim_arm(arm).cell_offset_m
    if (dx, dy) == (0.0, 0.0):
        return start
    x, y = start.tool_xy_m
    return dataclasses.replace(start, tool_xy_m=(float(x) + dx, float(y) + dy))


def make_workpiece(spec: WorkpieceSpec) -> Any:
    """Build the simulator's workpiece object from a scenario's workpiece section.

    Args:
        spec: The workpiece section.

    Returns:
        A ``sim_bridge.world.PlanarWorkpiece`` or ``CurvedWorkpiece``.

    Raises:
        ConfigError: On a parameter the workpiece class does not have.
    """
    from sim_bridge import world

    cls: type = world.PlanarWorkpiece if spec.type == 'planar' else world.CurvedWorkpiece
    height_key = 'surface_height_m' if spec.type == 'planar' else 'apex_height_m'
    names = [f.name for f in dataclasses.fields(cls) if f.name != height_key]
    kwargs: dict[str, Any] = {height_key: spec.height_m}
    for key, value in spec.params.items():
        require(key in names, ConfigError,
                f'workpiece.params.{key}: expected one of {", ".join(names)}, got {key!r}')
        kwargs[key] = tuple(value) if isinstance(value, list) else value
    try:
        return cls(**kwargs)
    except (TypeError, ValueError) as exc:
        if isinstance(exc, ConfigError):
            raise ConfigError(f'workpiece.params: {exc}') from exc
        raise ConfigError(f'workpiece.params: expected valid values, got '
                          f'{describe(dict(spec.params))}') from exc


def scene_profile(profile: str, workpiece: WorkpieceSpec, arm: str = DEFAULT_ARM) -> Any:
    """A simulation profile with the workpiece's contact overrides, scaled to the arm.

    Args:
        profile: Profile name or file.
        workpiece: The workpiece section; ``stiffness_n_m`` / ``friction_coefficient``
            replace the profile's contact values when set.
        arm: The arm its per-joint numbers are scaled to
            (:meth:`sim_bridge.arm.SimArm.scale_profile`; the identity for the RB03A1-like
            arm).

    Returns:
        A ``SimProfile``.
    """
    from sim_bridge.arm import load_sim_arm
    from sim_bridge.profile import SimProfile

    prof = load_sim_arm(arm).scale_profile(SimProfile.load(profile))
    changes: dict[str, float] = {}
    if workpiece.stiffness_n_m is not None:
        changes['normal_stiffness_n_m'] = float(workpiece.stiffness_n_m)
    if workpiece.friction_coefficient is not None:
        changes['friction_coefficient'] = float(workpiece.friction_coefficient)
    if changes:
        prof = dataclasses.replace(prof, contact=dataclasses.replace(prof.contact, **changes))
    return prof


def build_sim_world(workpiece: WorkpieceSpec, profile: Any,
                    arm: str = DEFAULT_ARM) -> tuple[Any, Any]:
    """The world configuration and the compiled MuJoCo world of a workpiece and arm.

    Args:
        workpiece: The workpiece section (as written; placed for the arm here).
        profile: A loaded ``SimProfile`` (physics step, contact parameters).
        arm: The arm.

    Returns:
        ``(WorldConfig, SimWorld)``.
    """
    from sim_bridge import world

    config = world.WorldConfig(workpiece=make_workpiece(place_workpiece(workpiece, arm)),
                               arm=arm)
    return config, world.build_world(config, profile)


def start_configuration(sim_world: Any, start: StartSpec, lift_m: float = 0.0,
                        q_seed: Array | None = None) -> Array:
    """Tool-down joint configuration at ``start.tool_xy_m``, ``start.penetration_m`` deep.

    The simulator's ``SimWorld.contact_pose``, a damped-least-squares solve on the true
    kinematics.

    Args:
        sim_world: The compiled world (:func:`build_sim_world`).
        start: The start section (as written; placed for the world's arm here).
        lift_m: Start this much higher (the free-space calibration run), m.
        q_seed: IK seed (default: the world's reference tool-down configuration).

    Returns:
        Joint positions (n,), rad.
    """
    x, y = place_start(start, sim_world.config.arm).tool_xy_m
    q0 = sim_world.contact_pose(float(x), float(y), start.penetration_m - lift_m, q_seed)
    return np.asarray(q0, dtype=np.float64)


def initial_world(workpiece: WorkpieceSpec, start: StartSpec, profile: Any,
                  arm: str = DEFAULT_ARM) -> tuple[Any, Array]:
    """World configuration and initial joint configuration of a scene.

    Cheap: one MuJoCo compile, no simulation; the servo bridge node uses it too.

    Args:
        workpiece: The workpiece section.
        start: The start section.
        profile: A loaded ``SimProfile`` (:func:`scene_profile`).
        arm: The arm.

    Returns:
        ``(WorldConfig, q_initial_rad)``.
    """
    config, sim_world = build_sim_world(workpiece, profile, arm)
    return config, start_configuration(sim_world, start)
