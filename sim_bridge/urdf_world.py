"""The simulated robot of any serial arm, compiled by MuJoCo from its URDF.

MuJoCo reads URDF directly. :func:`urdf_robot_spec` takes the true arm's URDF (the vendor
description with the project's tool appended, :class:`dobhsmic.core.tool_mount.ToolMount`),
lets MuJoCo compile it (``fusestatic="false"`` keeps the fixed links as bodies, so the sensor
and tool frames survive; collision meshes come from the package the URDF names, visuals are
dropped unless asked for) and adds what :func:`dobhsmic.core.description.generate_mjcf` gives
the RB03A1-like arm, with the same names so that :mod:`sim_bridge.world` and
:mod:`sim_bridge.simulator` treat both alike:

* the reflected rotor inertia ``J_m N^2`` as joint ``armature``; URDF damping and friction
  zeroed on the arm joints (the profile's friction is the truth, applied by the simulator);
* sites ``ft_sensor`` (the sensor measuring frame) and ``tool0`` (the tool tip frame,
  whatever the URDF calls it), force/torque sensors ``ft_force``/``ft_torque`` on the
  ``ft_sensor`` site;
* the one colliding robot geom, the sphere ``tool_tip`` (``contype=2``) whose lowest point is
  the tool origin; every URDF geom is made non-colliding;
* one ``<joint>_motor`` torque actuator per arm joint, in joint order, first; then a stiff
  position actuator per extra joint (a gripper's fingers) holding its locked position.
"""

from __future__ import annotations

import re
import xml.etree.ElementTree as ET

import mujoco

from dobhsmic.core.errors import ConfigError, require
from dobhsmic.core.urdf_source import resolve_package_uris
from sim_bridge.arm import SimArm

EXTRA_JOINT_KP = 2000.0
"""Position gain (N/m or N m/rad) of the actuators holding the extra joints."""
EXTRA_JOINT_DAMPING = 20.0
"""Damping (N s/m or N m s/rad) added to the extra joints."""
_VISUAL = re.compile(r'<visual\b.*?</visual>', re.S)


def _mujoco_urdf(urdf_xml: str, visuals: bool) -> str:
    """URDF text prepared for MuJoCo: absolute mesh paths, compiler options, visuals."""
    text = resolve_package_uris(urdf_xml)
    if not visuals:
        text = _VISUAL.sub('', text)
    compiler = ('<mujoco><compiler fusestatic="false" strippath="false" '
                'discardvisual="false" angle="radian"/></mujoco>')
    end = text.rfind('</robot>')
    require(end >= 0, ConfigError, 'URDF: expected a closing </robot>, got none')
    return text[:end] + compiler + '\n</robot>\n'


def urdf_robot_spec(arm: SimArm, *, timestep_s: float = 0.0005,
                    visuals: bool = False) -> mujoco.MjSpec:
    """The simulated arm (module docstring) as an editable MuJoCo spec.

    Args:
        arm: A URDF-built arm (:func:`sim_bridge.arm.load_sim_arm`).
        timestep_s: Physics step.
        visuals: Keep the URDF's visual meshes (for viewing; they do not collide).

    Returns:
        The spec (compile it with ``spec.compile()``); numbers keep full precision.

    Raises:
        ConfigError: When the arm has no URDF or no tool mount.
    """
    mount = arm.config.tool_mount
    if arm.urdf_true is None or mount is None:
        raise ConfigError(f'{arm.name}: expected a URDF arm with a tool_mount, got '
                          f'builder={arm.builder!r}, tool_mount={mount!r}')
    spec = mujoco.MjSpec.from_string(_mujoco_urdf(arm.urdf_true, visuals))
    spec.option.timestep = timestep_s
    spec.option.gravity = [0.0, 0.0, -9.81]
    for geom in spec.geoms:
        geom.contype = 0
        geom.conaffinity = 0
    index = {name: i for i, name in enumerate(arm.joint_names)}
    for joint in spec.joints:
        i = index.get(joint.name)
        if i is None:
            joint.damping = [EXTRA_JOINT_DAMPING, 0.0, 0.0]
            continue
        joint.armature = float(arm.armature_kg_m2[i])
        joint.damping = [0.0, 0.0, 0.0]
        joint.frictionloss = 0.0
    ft_body = spec.body(mount.ft_sensor_frame)
    tool_body = spec.body(mount.tool_frame)
    require(ft_body is not None and tool_body is not None, ConfigError,
            f'{arm.name}: expected bodies {mount.ft_sensor_frame!r} and {mount.tool_frame!r} '
            'in the compiled URDF, got none')
    ft_body.add_site(name='ft_sensor', size=[0.01, 0.01, 0.01])
    r = mount.tip_radius_m
    tip = ft_body.add_geom(name='tool_tip', type=mujoco.mjtGeom.mjGEOM_SPHERE,
                           size=[r, 0.0, 0.0], pos=[0.0, 0.0, mount.shaft_length_m - r],
                           contype=2, conaffinity=0, condim=3, rgba=[0.9, 0.1, 0.1, 1.0])
    tip.mass = 0.0
    tool_body.add_site(name='tool0', size=[0.005, 0.005, 0.005])
    for i, name in enumerate(arm.joint_names):
        lim = float(arm.effort_limit_nm[i])
        spec.add_actuator(name=f'{name}_motor', target=name,
                          trntype=mujoco.mjtTrn.mjTRN_JOINT, ctrlrange=[-lim, lim])
    for name, hold in zip(arm.extra_joint_names, arm.extra_hold_q):
        act = spec.add_actuator(name=f'{name}_hold', target=name,
                                trntype=mujoco.mjtTrn.mjTRN_JOINT)
        act.set_to_position(kp=EXTRA_JOINT_KP)
        act.ctrlrange = [hold, hold]
    spec.add_sensor(name='ft_force', type=mujoco.mjtSensor.mjSENS_FORCE,
                    objtype=mujoco.mjtObj.mjOBJ_SITE, objname='ft_sensor')
    spec.add_sensor(name='ft_torque', type=mujoco.mjtSensor.mjSENS_TORQUE,
                    objtype=mujoco.mjtObj.mjOBJ_SITE, objname='ft_sensor')
    return spec


_GEOM_TYPES = {'box': mujoco.mjtGeom.mjGEOM_BOX, 'sphere': mujoco.mjtGeom.mjGEOM_SPHERE}
CONTACT_SENSOR_DATA = 1 | 2 | 4 | 16
"""``data="found force torque pos"`` of the contact sensor as MuJoCo's bit field."""
CONTACT_SENSOR_NETFORCE = 3
"""``reduce="netforce"``."""


def add_workpiece(spec: mujoco.MjSpec, geom_mjcf: str, *, tool_tip: str, workpiece: str,
                  sensor: str, friction_coefficient: float) -> None:
    """Add a workpiece ``<geom>`` (its MJCF text), the tip/workpiece pair and contact sensor.

    The same elements :func:`sim_bridge.world.build_world` writes as XML for the RB03A1-like
    arm: the pair's ``solref``/``solimp`` are set after compilation.

    Args:
        spec: The arm's spec.
        geom_mjcf: ``<geom .../>`` of the workpiece (``PlanarWorkpiece.mjcf()``, ...).
        tool_tip: Name of the tip geom.
        workpiece: Name of the workpiece geom.
        sensor: Name of the contact sensor.
        friction_coefficient: Coulomb coefficient of the pair.
    """
    el = ET.fromstring(geom_mjcf)
    kind = str(el.get('type'))
    require(kind in _GEOM_TYPES, ConfigError,
            f'workpiece: expected a box or sphere geom, got {kind!r}')

    def floats(key: str) -> list[float]:
        return [float(v) for v in str(el.get(key)).split()]

    size = floats('size') + [0.0] * 2
    spec.worldbody.add_geom(name=workpiece, type=_GEOM_TYPES[kind], size=size[:3],
                            pos=floats('pos'), contype=int(str(el.get('contype'))),
                            conaffinity=int(str(el.get('conaffinity'))),
                            condim=int(str(el.get('condim'))), rgba=floats('rgba'))
    mu = float(friction_coefficient)
    spec.add_pair(geomname1=tool_tip, geomname2=workpiece, condim=3,
                  friction=[mu, mu, 0.0, 0.0, 0.0], solref=[-1.0, -1.0],
                  solreffriction=[-1.0, -1.0])
    spec.add_sensor(name=sensor, type=mujoco.mjtSensor.mjSENS_CONTACT,
                    objtype=mujoco.mjtObj.mjOBJ_GEOM, objname=tool_tip,
                    reftype=mujoco.mjtObj.mjOBJ_GEOM, refname=workpiece,
                    intprm=[CONTACT_SENSOR_DATA, CONTACT_SENSOR_NETFORCE, 1])
