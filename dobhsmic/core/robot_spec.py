"""The robot spec: links, tool and drives of a serial arm, as validated frozen dataclasses.

:class:`RobotSpec` is what ``config/robot/*.yaml`` describes (read by
:func:`load_spec`): modified-DH joint placements, link inertias
from solid primitives (:class:`Shape`, so physically valid by construction), the tool of F/T
sensor housing and flange shaft (:class:`ToolSpec`), and per joint the limits, reduction ratio
and rotor inertia. :class:`NominalPerturbation` is how a simulation profile's nominal model
differs from it (:func:`load_profile_perturbation`, applied by :func:`nominal_spec`). The URDF
and MJCF text is written by :mod:`dobhsmic.core.description`.
"""

from __future__ import annotations

from collections.abc import Sequence
import dataclasses
from dataclasses import dataclass, field
import math
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from dobhsmic.core.errors import ConfigError, as_vector, require
from dobhsmic.core.paths import read_yaml, share_file

JOINT_NAMES: tuple[str, ...] = tuple(f'joint_{i}' for i in range(1, 7))
DEFAULT_SPEC_FILE = 'config/robot/rb03a1_like.yaml'
# Fixed, documented directions of the nominal centre-of-mass shift, one per link, in the link
# frame. The shift has length ``com_shift_m`` along the normalised direction.
COM_SHIFT_DIRECTIONS: tuple[tuple[float, float, float], ...] = (
    (1.0, 1.0, 1.0), (1.0, -1.0, 1.0), (-1.0, 1.0, 1.0),
    (1.0, 1.0, -1.0), (-1.0, -1.0, 1.0), (1.0, -1.0, -1.0))

Array = NDArray[np.float64]


@dataclass(frozen=True)
class Inertial:
    """Mass properties of one rigid body in its own frame.

    Attributes:
        mass_kg: Mass.
        com_m: Centre of mass in the body frame.
        inertia_kg_m2: 3x3 inertia tensor about the centre of mass, body-frame axes.
    """

    mass_kg: float
    com_m: tuple[float, float, float]
    inertia_kg_m2: tuple[tuple[float, float, float], ...]

    def matrix(self) -> Array:
        """Return the inertia tensor about the centre of mass as a 3x3 array."""
        return np.array(self.inertia_kg_m2, dtype=float)


@dataclass(frozen=True)
class Shape:
    """A solid primitive: ``cylinder`` (radius, length, axis) or ``box`` (size)."""

    type: str
    centre_m: tuple[float, float, float]
    radius_m: float = 0.0
    length_m: float = 0.0
    axis: str = 'z'
    size_m: tuple[float, float, float] = (0.0, 0.0, 0.0)

    def inertia(self, mass_kg: float) -> Array:
        """Inertia tensor about the shape centre for a uniform solid of ``mass_kg``."""
        if self.type == 'box':
            x, y, z = self.size_m
            return np.diag([y * y + z * z, x * x + z * z, x * x + y * y]) * mass_kg / 12.0
        r, h = self.radius_m, self.length_m
        axial = 0.5 * mass_kg * r * r
        radial = mass_kg * (3.0 * r * r + h * h) / 12.0
        idx = 'xyz'.index(self.axis)
        diag = [radial, radial, radial]
        diag[idx] = axial
        return np.diag(diag)


@dataclass(frozen=True)
class LinkSpec:
    """One moving link: its mass, the primitive it is modelled as, and a CoM offset."""

    name: str
    mass_kg: float
    shape: Shape
    com_offset_m: tuple[float, float, float] = (0.0, 0.0, 0.0)

    def inertial(self) -> Inertial:
        """Mass properties of the link in its joint frame."""
        com = np.array(self.shape.centre_m) + np.array(self.com_offset_m)
        inertia = self.shape.inertia(self.mass_kg)
        return Inertial(self.mass_kg, vec3(com), mat33(inertia))


@dataclass(frozen=True)
class ToolSpec:
    """F/T sensor housing plus flange shaft (paper Fig. 2)."""

    housing_mass_kg: float
    housing_radius_m: float
    sensor_frame_offset_m: float
    sensor_yaw_deg: float
    shaft_mass_kg: float
    shaft_radius_m: float
    shaft_length_m: float
    tip_radius_m: float

    @property
    def mass_kg(self) -> float:
        """Total tool mass (housing + shaft)."""
        return self.housing_mass_kg + self.shaft_mass_kg

    def housing_inertial(self) -> Inertial:
        """Housing in the ``flange`` frame: a cylinder from the flange face to the sensor."""
        shape = Shape('cylinder', (0.0, 0.0, self.sensor_frame_offset_m / 2.0),
                      radius_m=self.housing_radius_m, length_m=self.sensor_frame_offset_m)
        return Inertial(self.housing_mass_kg, shape.centre_m,
                        mat33(shape.inertia(self.housing_mass_kg)))

    def shaft_inertial(self) -> Inertial:
        """Shaft in the ``ft_sensor`` frame: a cylinder from the sensor to ``tool0``."""
        shape = Shape('cylinder', (0.0, 0.0, self.shaft_length_m / 2.0),
                      radius_m=self.shaft_radius_m, length_m=self.shaft_length_m)
        return Inertial(self.shaft_mass_kg, shape.centre_m,
                        mat33(shape.inertia(self.shaft_mass_kg)))


@dataclass(frozen=True)
class RobotSpec:
    """Everything needed to generate the URDF and the MJCF.

    Attributes:
        name: Robot name.
        mdh: Modified-DH rows ``(alpha_{i-1} rad, a_{i-1} m, d_i m, theta_offset rad)``.
        flange_offset_m: d6, wrist centre to flange along the joint-6 axis.
        lower_rad, upper_rad: Joint range (paper Table 1).
        max_speed_rad_s: Joint speed limits (paper Table 1).
        reduction_ratio: Reducer ratios N (paper Table 1).
        motor_inertia_kg_m2: Rotor inertia J_m on the motor side.
        max_torque_nm: Drive torque saturation per joint.
        base_mass_kg: Mass of the fixed base (counts for the total only).
        links: The six moving links.
        tool: The F/T sensor and flange shaft.
    """

    name: str
    mdh: tuple[tuple[float, float, float, float], ...]
    flange_offset_m: float
    lower_rad: tuple[float, ...]
    upper_rad: tuple[float, ...]
    max_speed_rad_s: tuple[float, ...]
    reduction_ratio: tuple[float, ...]
    motor_inertia_kg_m2: tuple[float, ...]
    max_torque_nm: tuple[float, ...]
    base_mass_kg: float
    links: tuple[LinkSpec, ...]
    tool: ToolSpec
    joint_names: tuple[str, ...] = field(default=JOINT_NAMES)

    @property
    def armature_kg_m2(self) -> Array:
        """Reflected rotor inertia J_m * N**2 per joint."""
        return np.array(self.motor_inertia_kg_m2) * np.array(self.reduction_ratio) ** 2

    @property
    def total_mass_kg(self) -> float:
        """Base + links + tool."""
        return self.base_mass_kg + sum(link.mass_kg for link in self.links) + self.tool.mass_kg

    def joint_placement(self, i: int) -> Array:
        """4x4 placement of joint frame ``i`` (0-based) in its parent frame at q_i = 0."""
        alpha, a, d, offset = self.mdh[i]
        return rot_x(alpha) @ translation(a, 0.0, 0.0) @ translation(0.0, 0.0, d) @ rot_z(offset)


@dataclass(frozen=True)
class NominalPerturbation:
    """How the nominal (controller) model differs from the true (simulated) one.

    Attributes:
        link_mass_scale: Factor on each link mass (inertia scaled with it).
        com_shift_m: Length of the CoM shift of every link, along COM_SHIFT_DIRECTIONS.
        tool_mass_kg: Nominal tool mass (housing and shaft scaled together).
    """

    link_mass_scale: tuple[float, ...] = (1.0,) * 6
    com_shift_m: float = 0.0
    tool_mass_kg: float | None = None

    @classmethod
    def from_profile(cls, profile: dict[str, Any]) -> 'NominalPerturbation':
        """Build from the ``nominal_model`` section of a profile mapping."""
        nominal = profile.get('nominal_model', {})
        scale = as_vector('nominal_model.link_mass_scale',
                          nominal.get('link_mass_scale', [1.0] * 6), 6)
        require(bool(np.all(scale > 0.0)), ConfigError,
                f'nominal_model.link_mass_scale: expected positive factors, got {scale}')
        shift = float(nominal.get('com_shift_m', 0.0))
        require(shift >= 0.0, ConfigError,
                f'nominal_model.com_shift_m: expected >= 0, got {shift}')
        tool = nominal.get('tool_mass_kg')
        if tool is not None:
            require(float(tool) > 0.0, ConfigError,
                    f'nominal_model.tool_mass_kg: expected > 0, got {tool}')
        return cls(tuple(float(s) for s in scale), shift,
                   None if tool is None else float(tool))


def vec3(v: Sequence[float] | Array) -> tuple[float, float, float]:
    """A 3-vector as a tuple of floats."""
    a = [float(x) for x in v]
    return (a[0], a[1], a[2])


def mat33(m: Array) -> tuple[tuple[float, float, float], ...]:
    """A 3x3 matrix as nested tuples of floats."""
    return tuple(vec3(row) for row in np.asarray(m))


def translation(x: float, y: float, z: float) -> Array:
    """Homogeneous translation (4, 4)."""
    t = np.eye(4)
    t[:3, 3] = (x, y, z)
    return t


def rot_x(angle: float) -> Array:
    """Homogeneous rotation about X (4, 4)."""
    c, s = math.cos(angle), math.sin(angle)
    t = np.eye(4)
    t[1:3, 1:3] = [[c, -s], [s, c]]
    return t


def rot_z(angle: float) -> Array:
    """Homogeneous rotation about Z (4, 4)."""
    c, s = math.cos(angle), math.sin(angle)
    t = np.eye(4)
    t[0:2, 0:2] = [[c, -s], [s, c]]
    return t


# ----------------------------------------------------------------------------- files


def load_spec(path: str | Path = DEFAULT_SPEC_FILE) -> RobotSpec:
    """Load a :class:`RobotSpec` from its YAML source.

    Args:
        path: YAML file, absolute or relative to the share directory.

    Returns:
        The validated spec.

    Raises:
        ConfigError: On missing keys or invalid values.
    """
    file = share_file(path)
    raw = read_yaml(file, 'robot spec')
    try:
        return _spec_from_dict(raw)
    except KeyError as exc:
        raise ConfigError(f'{file}: expected key {exc.args[0]!r}, got none') from exc


def _spec_from_dict(raw: dict[str, Any]) -> RobotSpec:
    mdh_rows = raw['mdh']
    require(len(mdh_rows) == 6, ConfigError, f'mdh: expected 6 rows, got {len(mdh_rows)}')
    mdh = tuple((math.radians(r[0]), float(r[1]), float(r[2]), math.radians(r[3]))
                for r in mdh_rows)
    ranges = np.radians(np.array(raw['joint_range_deg'], dtype=float))
    require(ranges.shape == (6, 2) and bool(np.all(ranges[:, 0] < ranges[:, 1])), ConfigError,
            f'joint_range_deg: expected 6 [lower, upper] pairs, got {raw["joint_range_deg"]}')
    links = []
    for item in raw['links']:
        s = item['shape']
        shape = Shape(s['type'], vec3(s['centre']), radius_m=float(s.get('radius', 0.0)),
                      length_m=float(s.get('length', 0.0)), axis=s.get('axis', 'z'),
                      size_m=vec3(s.get('size', [0.0, 0.0, 0.0])))
        mass = float(item['mass_kg'])
        require(mass > 0.0, ConfigError, f'{item["name"]}: expected mass > 0, got {mass}')
        links.append(LinkSpec(item['name'], mass, shape))
    require(len(links) == 6, ConfigError, f'links: expected 6, got {len(links)}')
    t = raw['tool']
    tool = ToolSpec(float(t['sensor_housing']['mass_kg']), float(t['sensor_housing']['radius']),
                    float(t['sensor_frame_offset_m']), float(t['sensor_yaw_deg']),
                    float(t['shaft']['mass_kg']), float(t['shaft']['radius']),
                    float(t['shaft']['length_m']), float(t['shaft']['tip_radius']))

    def six(key: str) -> tuple[float, ...]:
        vec = as_vector(key, raw[key], 6)
        require(bool(np.all(vec > 0.0)), ConfigError, f'{key}: expected > 0, got {vec}')
        return tuple(float(v) for v in vec)

    return RobotSpec(
        name=str(raw['name']), mdh=mdh, flange_offset_m=float(raw['flange_offset_m']),
        lower_rad=tuple(float(v) for v in ranges[:, 0]),
        upper_rad=tuple(float(v) for v in ranges[:, 1]),
        max_speed_rad_s=tuple(math.radians(v) for v in six('max_speed_deg_s')),
        reduction_ratio=six('reduction_ratio'), motor_inertia_kg_m2=six('motor_inertia_kg_m2'),
        max_torque_nm=six('max_torque_nm'), base_mass_kg=float(raw['base_mass_kg']),
        links=tuple(links), tool=tool)


def nominal_spec(spec: RobotSpec, perturbation: NominalPerturbation) -> RobotSpec:
    """Apply a nominal-model perturbation to the true spec.

    Args:
        spec: The true robot.
        perturbation: Mass scales, CoM shift and tool mass.

    Returns:
        A new spec; the kinematics, limits and armature are unchanged.
    """
    links = []
    for link, scale, direction in zip(spec.links, perturbation.link_mass_scale,
                                      COM_SHIFT_DIRECTIONS):
        unit = np.array(direction) / np.linalg.norm(direction)
        offset = np.array(link.com_offset_m) + perturbation.com_shift_m * unit
        links.append(dataclasses.replace(link, mass_kg=link.mass_kg * scale,
                                         com_offset_m=vec3(offset)))
    tool = spec.tool
    if perturbation.tool_mass_kg is not None and not math.isclose(
            perturbation.tool_mass_kg, tool.mass_kg, rel_tol=1e-12):
        k = perturbation.tool_mass_kg / tool.mass_kg
        tool = dataclasses.replace(tool, housing_mass_kg=tool.housing_mass_kg * k,
                                   shaft_mass_kg=tool.shaft_mass_kg * k)
    return dataclasses.replace(spec, links=tuple(links), tool=tool)


def load_profile_perturbation(profile: str | Path) -> NominalPerturbation:
    """Read the ``nominal_model`` section of a profile by name or path.

    Args:
        profile: A profile name such as ``'paper_like'`` or a YAML path.

    Returns:
        The perturbation it describes.
    """
    path = Path(profile)
    if path.suffix not in ('.yaml', '.yml'):
        path = Path('config/profiles') / f'{profile}.yaml'
    return NominalPerturbation.from_profile(read_yaml(share_file(path), 'profile'))
