"""The RB03A1-like robot description: one parametric source, two generated formats.

``config/robot/rb03a1_like.yaml`` is the single source of truth, read into a
:class:`dobhsmic.core.robot_spec.RobotSpec` by :func:`load_spec`. :func:`generate_urdf`
writes the URDF used by Pinocchio (the observer and controller models) and
:func:`generate_mjcf` the MJCF used by MuJoCo (the simulated "true" robot). Both share the
same kinematic tree, the same link inertias (computed from solid primitives, so they are
physically valid by construction) and the same reflected rotor inertia
(armature = J_m * N**2). The URDF carries the reduction ratio and rotor inertia in standard
``<transmission>`` elements (``<mechanicalReduction>`` plus a ``<motorInertia>`` child that
ROS transmission parsers ignore), so a URDF alone is enough to rebuild the armature.

The *nominal* model is produced from the *true* one by :func:`nominal_spec` with the
perturbations of a simulation profile (``nominal_model`` section of
``config/profiles/<name>.yaml``): link masses scaled, centres of mass moved, tool mass set.

Frames (DESIGN.md section 4): ``base_link``; ``link_1`` .. ``link_6`` (modified-DH joint
frames); ``flange`` (d6 beyond the wrist centre); ``ft_sensor`` (sensor measuring frame,
D' = 0.126 m behind ``tool0`` along Z, R(tool0 -> ft_sensor) = Rz(-120 deg) as eq. 12 says);
``tool0`` (tip of the flange shaft, axes parallel to the flange, Z out of the robot).
"""

from __future__ import annotations

from collections.abc import Sequence
import dataclasses
import math
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray
import yaml

from dobhsmic.core.errors import ConfigError, as_vector, require
from dobhsmic.core.paths import share_file
from dobhsmic.core.robot_spec import (
    JOINT_NAMES,
    Inertial,
    LinkSpec,
    NominalPerturbation,
    RobotSpec,
    Shape,
    ToolSpec,
    mat33,
    rot_z,
    vec3,
)

__all__ = ['COM_SHIFT_DIRECTIONS', 'DEFAULT_SPEC_FILE', 'DESCRIPTION_FILES', 'JOINT_NAMES',
           'Inertial', 'LinkSpec', 'NominalPerturbation', 'RobotSpec', 'Shape', 'ToolSpec',
           'generate_mjcf', 'generate_urdf', 'load_profile_perturbation', 'load_spec', 'main',
           'nominal_spec', 'write_description_files']

DEFAULT_SPEC_FILE = 'config/robot/rb03a1_like.yaml'
# Fixed, documented directions of the nominal centre-of-mass shift, one per link, in the link
# frame. The shift has length ``com_shift_m`` along the normalised direction.
COM_SHIFT_DIRECTIONS: tuple[tuple[float, float, float], ...] = (
    (1.0, 1.0, 1.0), (1.0, -1.0, 1.0), (-1.0, 1.0, 1.0),
    (1.0, 1.0, -1.0), (-1.0, -1.0, 1.0), (1.0, -1.0, -1.0))

Array = NDArray[np.float64]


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
    with open(file, encoding='utf-8') as stream:
        raw = yaml.safe_load(stream)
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
    with open(share_file(path), encoding='utf-8') as stream:
        return NominalPerturbation.from_profile(yaml.safe_load(stream))


# ----------------------------------------------------------------------------- URDF


def generate_urdf(spec: RobotSpec) -> str:
    """Return the URDF text of ``spec`` (Pinocchio's input).

    Args:
        spec: The robot to describe.

    Returns:
        URDF XML as a string, deterministic for a given spec.
    """
    out = ['<?xml version="1.0"?>',
           '<!-- Generated by dobhsmic.core.description from the robot spec; '
           'do not edit. -->',
           f'<robot name="{spec.name}">',
           '  <link name="base_link">',
           _urdf_inertial(Inertial(spec.base_mass_kg, (0.0, 0.0, 0.1),
                                   mat33(np.diag([0.05, 0.05, 0.04])))),
           '    <collision><origin xyz="0 0 0.09"/><geometry>'
           '<cylinder radius="0.09" length="0.18"/></geometry></collision>',
           '  </link>']
    parent = 'base_link'
    for i, link in enumerate(spec.links):
        placement = spec.joint_placement(i)
        out.append(f'  <link name="{link.name}">')
        out.append(_urdf_inertial(link.inertial()))
        out.append(_urdf_collision(link.shape))
        out.append('  </link>')
        out.append(f'  <joint name="{spec.joint_names[i]}" type="revolute">')
        out.append(f'    <parent link="{parent}"/><child link="{link.name}"/>')
        out.append(f'    {_urdf_origin(placement)}')
        out.append('    <axis xyz="0 0 1"/>')
        out.append(f'    <limit lower="{_f(spec.lower_rad[i])}" '
                   f'upper="{_f(spec.upper_rad[i])}" '
                   f'velocity="{_f(spec.max_speed_rad_s[i])}" '
                   f'effort="{_f(spec.max_torque_nm[i])}"/>')
        out.append('  </joint>')
        parent = link.name
    tool = spec.tool
    yaw = math.radians(tool.sensor_yaw_deg)
    out += ['  <link name="flange">', _urdf_inertial(tool.housing_inertial()),
            f'    <collision><origin xyz="0 0 {_f(tool.sensor_frame_offset_m / 2)}"/><geometry>'
            f'<cylinder radius="{_f(tool.housing_radius_m)}" '
            f'length="{_f(tool.sensor_frame_offset_m)}"/></geometry></collision>',
            '  </link>',
            '  <joint name="flange_joint" type="fixed">',
            f'    <parent link="{parent}"/><child link="flange"/>',
            f'    <origin xyz="0 0 {_f(spec.flange_offset_m)}" rpy="0 0 0"/>', '  </joint>',
            '  <link name="ft_sensor">', _urdf_inertial(tool.shaft_inertial()),
            f'    <collision><origin xyz="0 0 {_f(tool.shaft_length_m / 2)}"/><geometry>'
            f'<cylinder radius="{_f(tool.shaft_radius_m)}" length="{_f(tool.shaft_length_m)}"/>'
            '</geometry></collision>',
            '  </link>',
            '  <joint name="ft_sensor_joint" type="fixed">',
            '    <parent link="flange"/><child link="ft_sensor"/>',
            f'    <origin xyz="0 0 {_f(tool.sensor_frame_offset_m)}" rpy="0 0 {_f(yaw)}"/>',
            '  </joint>',
            '  <link name="tool0"/>',
            '  <joint name="tool0_joint" type="fixed">',
            '    <parent link="ft_sensor"/><child link="tool0"/>',
            f'    <origin xyz="0 0 {_f(tool.shaft_length_m)}" rpy="0 0 {_f(-yaw)}"/>',
            '  </joint>']
    for i, name in enumerate(spec.joint_names):
        out += [f'  <transmission name="{name}_transmission">',
                '    <type>transmission_interface/SimpleTransmission</type>',
                f'    <joint name="{name}"><hardwareInterface>hardware_interface/'
                'PositionJointInterface</hardwareInterface></joint>',
                f'    <actuator name="{name}_motor">',
                f'      <mechanicalReduction>{_f(spec.reduction_ratio[i])}</mechanicalReduction>',
                f'      <motorInertia>{_f(spec.motor_inertia_kg_m2[i])}</motorInertia>',
                '    </actuator>', '  </transmission>']
    out.append('</robot>')
    return '\n'.join(out) + '\n'


def _urdf_inertial(inertial: Inertial) -> str:
    i = inertial.matrix()
    c = inertial.com_m
    return (f'    <inertial><origin xyz="{_f(c[0])} {_f(c[1])} {_f(c[2])}" rpy="0 0 0"/>'
            f'<mass value="{_f(inertial.mass_kg)}"/>'
            f'<inertia ixx="{_f(i[0, 0])}" ixy="{_f(i[0, 1])}" ixz="{_f(i[0, 2])}" '
            f'iyy="{_f(i[1, 1])}" iyz="{_f(i[1, 2])}" izz="{_f(i[2, 2])}"/></inertial>')


def _urdf_collision(shape: Shape) -> str:
    c = shape.centre_m
    if shape.type == 'box':
        s = shape.size_m
        geom = f'<box size="{_f(s[0])} {_f(s[1])} {_f(s[2])}"/>'
        rpy = '0 0 0'
    else:
        geom = f'<cylinder radius="{_f(shape.radius_m)}" length="{_f(shape.length_m)}"/>'
        rpy = {'z': '0 0 0', 'x': f'0 {_f(math.pi / 2)} 0', 'y': f'{_f(math.pi / 2)} 0 0'}[
            shape.axis]
    return (f'    <collision><origin xyz="{_f(c[0])} {_f(c[1])} {_f(c[2])}" rpy="{rpy}"/>'
            f'<geometry>{geom}</geometry></collision>')


def _urdf_origin(placement: Array) -> str:
    xyz = placement[:3, 3]
    rpy = _rpy(placement[:3, :3])
    return (f'<origin xyz="{_f(xyz[0])} {_f(xyz[1])} {_f(xyz[2])}" '
            f'rpy="{_f(rpy[0])} {_f(rpy[1])} {_f(rpy[2])}"/>')


# ----------------------------------------------------------------------------- MJCF


def _mj_tool(spec: RobotSpec, indent: int) -> list[str]:
    """MJCF lines of the flange, the F/T sensor housing and the shaft with its tip and sites."""
    pad = ' ' * indent
    tool = spec.tool
    yaw = math.radians(tool.sensor_yaw_deg)
    housing = tool.housing_inertial()
    shaft = tool.shaft_inertial()
    tip_z = tool.shaft_length_m - tool.tip_radius_m
    return [f'{pad}<body name="flange" pos="0 0 {_f(spec.flange_offset_m)}">',
            _mj_inertial(housing, indent + 2),
            f'{pad}  <geom type="cylinder" size="{_f(tool.housing_radius_m)} '
            f'{_f(tool.sensor_frame_offset_m / 2)}" pos="0 0 {_f(tool.sensor_frame_offset_m / 2)}"'
            ' rgba="0.6 0.6 0.65 1"/>',
            f'{pad}  <body name="ft_sensor" pos="0 0 {_f(tool.sensor_frame_offset_m)}" '
            f'{_mj_quat(rot_z(yaw))}>',
            _mj_inertial(shaft, indent + 4),
            f'{pad}    <site name="ft_sensor" pos="0 0 0" size="0.01"/>',
            f'{pad}    <geom type="cylinder" size="{_f(tool.shaft_radius_m)} '
            f'{_f(tool.shaft_length_m / 2)}" pos="0 0 {_f(tool.shaft_length_m / 2)}" '
            'rgba="0.75 0.75 0.8 1"/>',
            f'{pad}    <geom name="tool_tip" type="sphere" size="{_f(tool.tip_radius_m)}" '
            f'pos="0 0 {_f(tip_z)}" contype="2" conaffinity="0" condim="3" '
            'rgba="0.9 0.1 0.1 1"/>',
            f'{pad}    <site name="tool0" pos="0 0 {_f(tool.shaft_length_m)}" '
            f'{_mj_quat(rot_z(-yaw))} size="0.005"/>',
            f'{pad}  </body>', f'{pad}</body>']


def generate_mjcf(spec: RobotSpec, *, world_extra: str = '', assets_extra: str = '',
                  sensors_extra: str = '', timestep_s: float = 0.0005) -> str:
    """Return an MJCF model of ``spec`` (the simulated robot) as a string.

    The robot geoms are visual only (``contype=conaffinity=0``) except the shaft tip, a sphere
    of ``contype=2`` whose lowest point is the ``tool0`` origin; workpieces that should touch
    it use ``conaffinity=2``. Sites ``ft_sensor`` and ``tool0`` carry the frames; the force
    and torque sensors ``ft_force`` / ``ft_torque`` sit on the ``ft_sensor`` site, whose body
    is the flange shaft. One ``motor`` actuator per joint, gear 1, torque in N m.

    Args:
        spec: The robot to describe.
        world_extra: MJCF elements appended to ``<worldbody>`` (workpieces, lights).
        assets_extra: MJCF elements appended to ``<asset>``.
        sensors_extra: MJCF elements appended to ``<sensor>``.
        timestep_s: Physics step.

    Returns:
        MJCF XML text.
    """
    out = [f'<mujoco model="{spec.name}">',
           '  <!-- Generated by dobhsmic.core.description from the robot spec. -->',
           '  <compiler angle="radian" inertiafromgeom="false" autolimits="true"/>',
           f'  <option timestep="{_f(timestep_s)}" gravity="0 0 -9.81" integrator="implicitfast"'
           ' cone="elliptic"/>',
           '  <default><geom contype="0" conaffinity="0" rgba="0.85 0.55 0.15 1"/></default>',
           '  <asset>', assets_extra, '  </asset>',
           '  <worldbody>',
           '    <body name="base_link" pos="0 0 0">',
           _mj_inertial(Inertial(spec.base_mass_kg, (0.0, 0.0, 0.1),
                                 mat33(np.diag([0.05, 0.05, 0.04]))), 6),
           '      <geom type="cylinder" size="0.09 0.09" pos="0 0 0.09" rgba="0.3 0.3 0.3 1"/>']
    indent = 6
    for i, link in enumerate(spec.links):
        placement = spec.joint_placement(i)
        pad = ' ' * indent
        out.append(f'{pad}<body name="{link.name}" {_mj_pose(placement)}>')
        pad2 = pad + '  '
        out.append(f'{pad2}<joint name="{spec.joint_names[i]}" type="hinge" axis="0 0 1" '
                   f'range="{_f(spec.lower_rad[i])} {_f(spec.upper_rad[i])}" '
                   f'armature="{_f(spec.armature_kg_m2[i])}" damping="0" frictionloss="0"/>')
        out.append(_mj_inertial(link.inertial(), indent + 2))
        out.append(pad2 + _mj_geom(link.shape))
        indent += 2
    out += _mj_tool(spec, indent)
    for _ in spec.links:
        indent -= 2
        out.append(' ' * indent + '</body>')
    out += ['    </body>', world_extra, '  </worldbody>', '  <actuator>']
    for i, name in enumerate(spec.joint_names):
        lim = spec.max_torque_nm[i]
        out.append(f'    <motor name="{name}_motor" joint="{name}" gear="1" '
                   f'ctrlrange="{_f(-lim)} {_f(lim)}"/>')
    out += ['  </actuator>', '  <sensor>',
            '    <force name="ft_force" site="ft_sensor"/>',
            '    <torque name="ft_torque" site="ft_sensor"/>',
            sensors_extra, '  </sensor>', '</mujoco>']
    return '\n'.join(line for line in out if line) + '\n'


def _mj_inertial(inertial: Inertial, indent: int) -> str:
    i = inertial.matrix()
    c = inertial.com_m
    return (' ' * indent + f'<inertial pos="{_f(c[0])} {_f(c[1])} {_f(c[2])}" '
            f'mass="{_f(inertial.mass_kg)}" '
            f'fullinertia="{_f(i[0, 0])} {_f(i[1, 1])} {_f(i[2, 2])} '
            f'{_f(i[0, 1])} {_f(i[0, 2])} {_f(i[1, 2])}"/>')


def _mj_geom(shape: Shape) -> str:
    c = shape.centre_m
    pos = f'pos="{_f(c[0])} {_f(c[1])} {_f(c[2])}"'
    if shape.type == 'box':
        s = np.array(shape.size_m) / 2.0
        return f'<geom type="box" size="{_f(s[0])} {_f(s[1])} {_f(s[2])}" {pos}/>'
    zaxis = {'x': '1 0 0', 'y': '0 1 0', 'z': '0 0 1'}[shape.axis]
    return (f'<geom type="cylinder" size="{_f(shape.radius_m)} {_f(shape.length_m / 2)}" {pos} '
            f'zaxis="{zaxis}"/>')


def _mj_pose(placement: Array) -> str:
    p = placement[:3, 3]
    return f'pos="{_f(p[0])} {_f(p[1])} {_f(p[2])}" {_mj_quat(placement)}'


def _mj_quat(transform: Array) -> str:
    q = _quat_wxyz(transform[:3, :3])
    return f'quat="{_f(q[0])} {_f(q[1])} {_f(q[2])} {_f(q[3])}"'


# ----------------------------------------------------------------------------- maths


def _f(x: float) -> str:
    """Shortest exact text of a float."""
    return repr(float(x))


def _rpy(r: Array) -> tuple[float, float, float]:
    """URDF roll-pitch-yaw (R = Rz(y) Ry(p) Rx(r)) of a rotation matrix."""
    pitch = math.atan2(-r[2, 0], math.hypot(r[0, 0], r[1, 0]))
    if abs(math.cos(pitch)) < 1e-12:
        return (math.atan2(-r[1, 2], r[1, 1]), pitch, 0.0)
    roll = math.atan2(r[2, 1], r[2, 2])
    yaw = math.atan2(r[1, 0], r[0, 0])
    return (_clean(roll), _clean(pitch), _clean(yaw))


def _clean(x: float) -> float:
    return 0.0 if abs(x) < 1e-15 else x


def _quat_wxyz(r: Array) -> tuple[float, float, float, float]:
    """Unit quaternion (w, x, y, z) of a rotation matrix (Shepperd's method)."""
    tr = r[0, 0] + r[1, 1] + r[2, 2]
    if tr > 0.0:
        s = 2.0 * math.sqrt(tr + 1.0)
        q = (0.25 * s, (r[2, 1] - r[1, 2]) / s, (r[0, 2] - r[2, 0]) / s, (r[1, 0] - r[0, 1]) / s)
    elif r[0, 0] > r[1, 1] and r[0, 0] > r[2, 2]:
        s = 2.0 * math.sqrt(1.0 + r[0, 0] - r[1, 1] - r[2, 2])
        q = ((r[2, 1] - r[1, 2]) / s, 0.25 * s, (r[0, 1] + r[1, 0]) / s, (r[0, 2] + r[2, 0]) / s)
    elif r[1, 1] > r[2, 2]:
        s = 2.0 * math.sqrt(1.0 + r[1, 1] - r[0, 0] - r[2, 2])
        q = ((r[0, 2] - r[2, 0]) / s, (r[0, 1] + r[1, 0]) / s, 0.25 * s, (r[1, 2] + r[2, 1]) / s)
    else:
        s = 2.0 * math.sqrt(1.0 + r[2, 2] - r[0, 0] - r[1, 1])
        q = ((r[1, 0] - r[0, 1]) / s, (r[0, 2] + r[2, 0]) / s, (r[1, 2] + r[2, 1]) / s, 0.25 * s)
    return (_clean(q[0]), _clean(q[1]), _clean(q[2]), _clean(q[3]))


# ----------------------------------------------------------------------------- files

DESCRIPTION_FILES = {
    'true_urdf': 'description/rb03a1_like.urdf',
    'nominal_urdf': 'description/rb03a1_like_nominal_paper_like.urdf',
    'true_mjcf': 'description/rb03a1_like.xml',
}


def write_description_files(root: str | Path) -> list[Path]:
    """(Re)generate the shipped description files under ``root``.

    Args:
        root: The package source directory (the one holding ``config/``).

    Returns:
        The paths written.
    """
    root = Path(root)
    spec = load_spec(root / DEFAULT_SPEC_FILE)
    nominal = nominal_spec(spec, load_profile_perturbation(
        root / 'config/profiles/paper_like.yaml'))
    texts = {'true_urdf': generate_urdf(spec), 'nominal_urdf': generate_urdf(nominal),
             'true_mjcf': generate_mjcf(spec)}
    written = []
    for key, rel in DESCRIPTION_FILES.items():
        path = root / rel
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(texts[key], encoding='utf-8')
        written.append(path)
    return written


def main(argv: Sequence[str] | None = None) -> int:
    """Console entry: regenerate the shipped files, or write one model for a profile.

    ``python -m dobhsmic.core.description`` regenerates ``description/`` in the source tree;
    ``python -m dobhsmic.core.description --profile NAME --format urdf -o FILE`` writes the
    nominal model of profile ``NAME`` (``--true`` for the true model).
    """
    import argparse
    parser = argparse.ArgumentParser(description='Generate the robot description files.')
    parser.add_argument('--root', default=str(Path(__file__).resolve().parents[2]),
                        help='package source directory (default: this source tree)')
    parser.add_argument('--profile', help='write the nominal model of this profile')
    parser.add_argument('--true', action='store_true', help='write the true model instead')
    parser.add_argument('--format', choices=('urdf', 'mjcf'), default='urdf')
    parser.add_argument('-o', '--output', help='output file (default: stdout)')
    args = parser.parse_args(argv)
    if args.profile is None and not args.true:
        for path in write_description_files(args.root):
            print(f'wrote {path}')
        return 0
    spec = load_spec()
    if not args.true:
        spec = nominal_spec(spec, load_profile_perturbation(args.profile))
    text = generate_urdf(spec) if args.format == 'urdf' else generate_mjcf(spec)
    if args.output:
        Path(args.output).write_text(text, encoding='utf-8')
    else:
        print(text, end='')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
