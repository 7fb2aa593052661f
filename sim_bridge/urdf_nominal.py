"""The nominal (observer/controller) model of a URDF arm: the profile's perturbations.

The same perturbations as :func:`dobhsmic.core.description.nominal_spec` applies to the
RB03A1-like arm, written into the URDF's ``<inertial>`` elements so that the nodes read the
nominal model like any robot description:

* the moving link of arm joint ``j`` (the joint's child link): mass and inertia tensor times
  ``link_mass_scale[j]``; centre of mass moved by ``com_shift_m`` along the fixed direction
  :data:`dobhsmic.core.description.COM_SHIFT_DIRECTIONS` of RB03A1 joint
  ``reference_joint[j]`` (normalised, link frame);
* the tool (sensor housing and shaft links of the tool mount): masses and inertias scaled
  together so that the tool weighs ``tool_mass_kg``.

Links without an ``<inertial>`` and the fixed links hanging on a moving link (a UR's
``ee_link``, a Panda's hand and fingers) are left unchanged.
"""

from __future__ import annotations

import dataclasses
import math
import xml.etree.ElementTree as ET

import numpy as np

from dobhsmic.core.description import COM_SHIFT_DIRECTIONS
from dobhsmic.core.errors import ConfigError, require
from dobhsmic.core.robot_model import RobotModel, build_robot_model
from sim_bridge.arm import SimArm
from sim_bridge.profile import NominalModelConfig, SimProfile

_INERTIA_KEYS = ('ixx', 'ixy', 'ixz', 'iyy', 'iyz', 'izz')


def _scale_inertial(link: ET.Element, scale: float, shift_m: np.ndarray) -> None:
    inertial = link.find('inertial')
    if inertial is None:
        return
    mass = inertial.find('mass')
    if mass is not None:
        mass.set('value', repr(float(mass.get('value', '0')) * scale))
    inertia = inertial.find('inertia')
    if inertia is not None:
        for key in _INERTIA_KEYS:
            inertia.set(key, repr(float(inertia.get(key, '0')) * scale))
    if np.any(shift_m):
        origin = inertial.find('origin')
        if origin is None:
            origin = ET.SubElement(inertial, 'origin')
        xyz = np.array([float(v) for v in origin.get('xyz', '0 0 0').split()]) + shift_m
        origin.set('xyz', ' '.join(repr(float(v)) for v in xyz))


def nominal_urdf(arm: SimArm, nominal: NominalModelConfig) -> str:
    """URDF text of the nominal model of ``arm`` (module docstring).

    Args:
        arm: A URDF-built arm.
        nominal: The (arm-scaled) profile's ``nominal_model`` section.

    Returns:
        The perturbed URDF, tool included.

    Raises:
        ConfigError: When the arm has no URDF or the vectors do not fit its joints.
    """
    mount = arm.config.tool_mount
    if arm.urdf_true is None or mount is None:
        raise ConfigError(f'{arm.name}: expected a URDF arm with a tool_mount, got '
                          f'builder={arm.builder!r}')
    require(len(nominal.link_mass_scale) == arm.n, ConfigError,
            f'nominal_model.link_mass_scale: expected {arm.n} values, got '
            f'{len(nominal.link_mass_scale)}')
    root = ET.fromstring(arm.urdf_true)
    links = {link.get('name'): link for link in root.findall('link')}
    child = {j.get('name'): j.find('child').get('link')  # type: ignore[union-attr]
             for j in root.findall('joint') if j.find('child') is not None}
    for j, name in enumerate(arm.joint_names):
        direction = np.array(COM_SHIFT_DIRECTIONS[arm.reference_joint[j]], dtype=np.float64)
        shift = nominal.com_shift_m * direction / np.linalg.norm(direction)
        _scale_inertial(links[child[name]], float(nominal.link_mass_scale[j]), shift)
    if not math.isclose(nominal.tool_mass_kg, mount.mass_kg, rel_tol=1e-12):
        k = nominal.tool_mass_kg / mount.mass_kg
        for name in (mount.housing_link, mount.ft_sensor_frame):
            _scale_inertial(links[name], k, np.zeros(3))
    return ET.tostring(root, encoding='unicode') + '\n'


def nominal_robot_model(arm: SimArm, nominal: NominalModelConfig) -> RobotModel:
    """The nominal :class:`dobhsmic.core.robot_model.RobotModel` of a URDF arm.

    Args:
        arm: A URDF-built arm.
        nominal: The (arm-scaled) profile's ``nominal_model`` section.
    """
    config = dataclasses.replace(arm.config, tool_mount=None)
    return build_robot_model(nominal_urdf(arm, nominal), config)


def true_robot_model(arm: SimArm) -> RobotModel:
    """The true model of a URDF arm (what the simulator integrates), as Pinocchio sees it."""
    if arm.urdf_true is None:
        raise ConfigError(f'{arm.name}: expected a URDF arm, got builder={arm.builder!r}')
    return build_robot_model(arm.urdf_true, dataclasses.replace(arm.config, tool_mount=None))


def nominal_description(arm: SimArm, profile: SimProfile) -> str:
    """URDF text of the nominal model of the simulated arm under ``profile``.

    What a robot_state_publisher would publish for the simulated robot: the RB03A1-like arm's
    nominal URDF (:func:`dobhsmic.core.description.nominal_spec` with the profile's
    perturbation), or a URDF arm's perturbed URDF (:func:`nominal_urdf`).
    """
    if arm.builder == 'spec':
        from dobhsmic.core import description
        from dobhsmic.core.description import NominalPerturbation

        nominal = profile.nominal_model
        pert = NominalPerturbation(tuple(nominal.link_mass_scale), nominal.com_shift_m,
                                   nominal.tool_mass_kg)
        return description.generate_urdf(description.nominal_spec(description.load_spec(),
                                                                  pert))
    return nominal_urdf(arm, arm.scale_profile(profile).nominal_model)
