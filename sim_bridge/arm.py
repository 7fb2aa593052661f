"""The simulated arm: which robot, its drive data, and the profile numbers scaled to it.

An arm is named by ``config/arms/<name>.yaml`` (:class:`dobhsmic.core.arm_config.ArmConfig`
for the ``model`` section). Its ``simulation`` section says how the simulator builds it:

``builder: spec``
    The RB03A1-like arm, generated from ``config/robot/rb03a1_like.yaml``
    (:mod:`dobhsmic.core.description`), exactly as before URDF arms existed.
``builder: urdf`` (default)
    Any serial arm from its URDF (:mod:`sim_bridge.urdf_world`): the vendor's kinematics
    and inertias, the arm YAML's drive data, the project's tool mounted on the flange.

``reference_q_rad`` is the arm's working configuration (tool pointing down over the
workpiece): the seed of the world's tool-down IK, the pose of the contact's effective mass
and of the drives' reference inertia. ``cell_offset_m`` moves the experiments' cell (the
scenarios are written for the RB03A1-like arm: workpiece, start point and paths) into this
arm's reach, ``(dx, dy, dz)`` in the base frame (:mod:`sim_bridge.scene`).

Profile scaling (``profile_scaling``). The shipped profiles give per-joint numbers (torque
noise and ripple, true friction, nominal link-mass factors) for the RB03A1-like arm. For
another arm, joint ``j`` takes the numbers of RB03A1 joint ``reference_joint[j]`` (the joint of
the same role: base, shoulder, elbow, wrist), and the torque-valued ones (noise, ripple,
Coulomb and viscous friction) are multiplied by ``effort_limit_nm[j] /
rb03a1_max_torque_nm[reference_joint[j]]``: drive friction and current-sensing noise scale
with the size of motor and gear, for which the peak torque is the measure a URDF gives. The
link-mass factors and every scalar (encoder bits, velocity noise, F/T noise, contact) are
taken unchanged.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
import functools
from typing import Any

import numpy as np
from numpy.typing import NDArray

from dobhsmic.core.arm_config import ArmConfig
from dobhsmic.core.description import DEFAULT_SPEC_FILE, load_spec
from dobhsmic.core.errors import ConfigError, as_vector, check_keys, require
from sim_bridge.profile import SimProfile

Array = NDArray[np.float64]
DEFAULT_ARM = 'rb03a1_like'


@dataclass(frozen=True, eq=False)
class SimArm:
    """What the simulator needs to know about the arm (module docstring).

    Attributes:
        config: The arm YAML.
        builder: ``'spec'`` or ``'urdf'``.
        joint_names: Arm joints in model order.
        lower_rad: Joint lower limits.
        upper_rad: Joint upper limits.
        effort_limit_nm: Drive torque saturation.
        reduction_ratio: Gear ratio N.
        armature_kg_m2: Reflected rotor inertia ``J_m N^2``.
        reference_q_rad: Working configuration (IK seed, m_eff and servo reference pose).
        reference_joint: RB03A1 joint whose profile numbers each joint takes.
        profile_scale: Factor on the torque-valued profile numbers per joint.
        cell_offset_m: Shift of the scenarios' cell (workpiece, start, paths), m.
        extra_joint_names: Non-arm joints of the simulated world (held in place).
        extra_hold_q: Their held positions.
        urdf_true: URDF of the true robot with the tool (``None`` for the spec builder).
    """

    config: ArmConfig
    builder: str
    joint_names: tuple[str, ...]
    lower_rad: Array
    upper_rad: Array
    effort_limit_nm: Array
    reduction_ratio: Array
    armature_kg_m2: Array
    reference_q_rad: Array
    reference_joint: tuple[int, ...]
    profile_scale: Array
    cell_offset_m: tuple[float, float, float]
    extra_joint_names: tuple[str, ...] = ()
    extra_hold_q: tuple[float, ...] = ()
    urdf_true: str | None = None

    @property
    def n(self) -> int:
        """Number of arm joints."""
        return len(self.joint_names)

    @property
    def name(self) -> str:
        """Arm name."""
        return self.config.name

    def scale_profile(self, profile: SimProfile) -> SimProfile:
        """The profile with its per-joint numbers mapped and scaled to this arm.

        Returns ``profile`` itself for the RB03A1-like arm (identity map, unit scale), so
        its runs stay bit-identical, and for a profile already scaled to this arm
        (``profile.arm``), so scaling twice is harmless.

        Raises:
            ConfigError: When the profile's vectors do not have six (RB03A1) values, or it
                was scaled to another arm.
        """
        if profile.arm == self.name:
            return profile
        require(profile.arm == '', ConfigError,
                f'profile {profile.name!r}: expected numbers as written (for the RB03A1-like '
                f'arm), got numbers already scaled to {profile.arm!r}')
        ref = list(self.reference_joint)
        if ref == list(range(len(profile.friction.coulomb_nm))) and bool(
                np.all(self.profile_scale == 1.0)):
            return profile
        k = self.profile_scale

        def per_joint(values: tuple[float, ...], key: str, scale: bool) -> tuple[float, ...]:
            arr = np.asarray(values, dtype=np.float64)
            require(arr.shape[0] > max(ref), ConfigError,
                    f'{key}: expected a value for RB03A1 joint {max(ref)}, got {arr.size}')
            out = arr[ref] * (k if scale else 1.0)
            return tuple(float(v) for v in out)

        sig, fr, nom = profile.signals, profile.friction, profile.nominal_model
        return dataclasses.replace(
            profile, arm=self.name,
            signals=dataclasses.replace(
                sig, torque_noise_std_nm=per_joint(sig.torque_noise_std_nm,
                                                   'signals.torque_noise_std_nm', True),
                torque_ripple_amplitude_nm=per_joint(sig.torque_ripple_amplitude_nm,
                                                     'signals.torque_ripple_amplitude_nm',
                                                     True)),
            friction=dataclasses.replace(
                fr, coulomb_nm=per_joint(fr.coulomb_nm, 'friction.coulomb_nm', True),
                viscous_nm_s_rad=per_joint(fr.viscous_nm_s_rad, 'friction.viscous_nm_s_rad',
                                           True)),
            nominal_model=dataclasses.replace(
                nom, link_mass_scale=per_joint(nom.link_mass_scale,
                                               'nominal_model.link_mass_scale', False)))


def _section(raw: dict[str, Any], key: str) -> dict[str, Any]:
    value = raw.get(key) or {}
    require(isinstance(value, dict), ConfigError,
            f'simulation.{key}: expected a mapping, got {value!r}')
    return value


def load_sim_arm(arm: str | ArmConfig = DEFAULT_ARM) -> SimArm:
    """Load the simulated arm by name, YAML path or config (cached by name or path).

    Raises:
        ConfigError: On an invalid ``simulation`` section.
        ModelError: When the URDF does not fit the arm YAML.
    """
    if isinstance(arm, ArmConfig):
        return _load_sim_arm(arm)
    return _cached_sim_arm(str(arm))


@functools.lru_cache(maxsize=16)
def _cached_sim_arm(arm: str) -> SimArm:
    return _load_sim_arm(ArmConfig.load(arm))


def _load_sim_arm(config: ArmConfig) -> SimArm:
    """:func:`load_sim_arm` of a parsed config."""
    sim = config.simulation or {}
    require(isinstance(sim, dict), ConfigError,
            f'simulation: expected a mapping, got {sim!r}')
    check_keys('simulation', sim,
               {'builder', 'spec_file', 'reference_q_rad', 'profile_scaling', 'cell_offset_m'})
    builder = str(sim.get('builder', 'urdf'))
    require(builder in ('spec', 'urdf'), ConfigError,
            f'simulation.builder: expected spec or urdf, got {builder!r}')
    rb03 = load_spec(DEFAULT_SPEC_FILE)
    if builder == 'spec':
        spec = load_spec(str(sim.get('spec_file', DEFAULT_SPEC_FILE)))
        names = spec.joint_names
        lower, upper = np.array(spec.lower_rad), np.array(spec.upper_rad)
        effort, ratio = np.array(spec.max_torque_nm), np.array(spec.reduction_ratio)
        armature, urdf_true = spec.armature_kg_m2, None
        extras: tuple[str, ...] = ()
        holds: tuple[float, ...] = ()
    else:
        from dobhsmic.core.robot_model import build_robot_model
        if config.urdf is None:
            raise ConfigError(f'{config.name}: expected model.urdf for the urdf builder, '
                              'got none')
        model = build_robot_model(config.urdf, config)
        names, lower, upper = model.joint_names, model.lower_rad, model.upper_rad
        effort, ratio = model.effort_limit_nm, model.reduction_ratio
        armature = model.motor_inertia_kg_m2 * ratio * ratio
        extras = tuple(model.locked_joints)
        holds = tuple(model.locked_joints.values())
        urdf_true = model.urdf_xml
    n = len(names)
    require(sim.get('reference_q_rad') is not None, ConfigError,
            'simulation.reference_q_rad: expected the working configuration, got none')
    ref_q = as_vector('simulation.reference_q_rad', sim['reference_q_rad'], n)
    scaling = _section(sim, 'profile_scaling')
    ref_joint = tuple(int(i) for i in scaling.get('reference_joint', range(n)))
    require(len(ref_joint) == n and all(0 <= i < len(rb03.joint_names) for i in ref_joint),
            ConfigError, f'simulation.profile_scaling.reference_joint: expected {n} indices '
            f'in [0, {len(rb03.joint_names) - 1}], got {list(ref_joint)}')
    rule = str(scaling.get('rule', 'none'))
    require(rule in ('none', 'effort_ratio'), ConfigError,
            f'simulation.profile_scaling.rule: expected none or effort_ratio, got {rule!r}')
    scale = (effort / np.array(rb03.max_torque_nm)[list(ref_joint)] if rule == 'effort_ratio'
             else np.ones(n))
    return SimArm(config=config, builder=builder, joint_names=tuple(names),
                  lower_rad=np.asarray(lower, dtype=np.float64),
                  upper_rad=np.asarray(upper, dtype=np.float64),
                  effort_limit_nm=np.asarray(effort, dtype=np.float64),
                  reduction_ratio=np.asarray(ratio, dtype=np.float64),
                  armature_kg_m2=np.asarray(armature, dtype=np.float64),
                  reference_q_rad=ref_q, reference_joint=ref_joint,
                  profile_scale=np.asarray(scale, dtype=np.float64),
                  cell_offset_m=tuple(float(v) for v in as_vector(
                      'simulation.cell_offset_m', sim.get('cell_offset_m', (0.0, 0.0, 0.0)),
                      3)),  # type: ignore[arg-type]
                  extra_joint_names=extras,
                  extra_hold_q=holds, urdf_true=urdf_true)
