"""The robot model the ROS way: a URDF string (``robot_description``) or file, plus an arm YAML.

:func:`build_robot_model` turns URDF text into the Pinocchio model the observer, controller
and IK use:

1. the tool of :class:`dobhsmic.core.tool_mount.ToolMount` is appended when the arm YAML
   names one (a vendor URDF ends at the flange);
2. the arm's joints are picked by name (``joints`` of the arm YAML, or every 1-DoF joint
   that is not a ``<mimic>`` of another); every other joint (a gripper's fingers) is locked
   at its ``locked_joints`` position (0 by default) with ``pinocchio.buildReducedModel``, so
   its links count as rigid payload of the link it hangs on;
3. the model is re-rooted at ``base_frame`` (a frame fixed to the URDF root, e.g. a UR's
   ``base_link`` below ``world``): joint and frame placements and the gravity vector are
   expressed in it, so every pose is ``base_T_frame``;
4. the drive data come from the arm YAML where it gives them and from the URDF otherwise
   (:mod:`dobhsmic.core.urdf_drives`): ``model.armature = J_m N^2``, ``model.effortLimit``.

The joint order of every vector is the model's (URDF tree order), whatever the order of the
YAML's ``joints`` or of a ``/joint_states`` message (see :mod:`dobhsmic.core.joint_map`).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
import xml.etree.ElementTree as ET

import numpy as np
from numpy.typing import NDArray
import pinocchio as pin

from dobhsmic.core.arm_config import ArmConfig, DriveOverrides
from dobhsmic.core.dynamics import DEFAULT_SINGULAR_VALUE_THRESHOLD, RobotDynamics
from dobhsmic.core.errors import ModelError, require
from dobhsmic.core.urdf_drives import read_urdf_drive_data
from dobhsmic.core.urdf_source import load_urdf_text

Array = NDArray[np.float64]


@dataclass(frozen=True, eq=False)
class RobotModel:
    """A serial arm's Pinocchio model and its drive data (module docstring).

    Attributes:
        model: Reduced, re-rooted Pinocchio model with armature and effort limits set.
        urdf_xml: The URDF text it was built from (tool appended).
        joint_names: Arm joints in model order.
        base_frame: Frame every pose is expressed in.
        tool_frame: The controlled frame.
        ft_sensor_frame: F/T sensor frame (``None`` when the model has none).
        reduction_ratio: N per joint.
        motor_inertia_kg_m2: J_m per joint (motor side).
        effort_limit_nm: Peak joint torque per joint.
        coulomb_nm: Nominal Coulomb friction f2 per joint.
        viscous_nm_s_rad: Nominal viscous friction f1 per joint.
        locked_joints: Positions of the locked (non-arm) joints.
    """

    model: pin.Model
    urdf_xml: str
    joint_names: tuple[str, ...]
    base_frame: str
    tool_frame: str
    ft_sensor_frame: str | None
    reduction_ratio: Array
    motor_inertia_kg_m2: Array
    effort_limit_nm: Array
    coulomb_nm: Array
    viscous_nm_s_rad: Array
    locked_joints: dict[str, float]

    @property
    def n(self) -> int:
        """Number of arm joints."""
        return len(self.joint_names)

    @property
    def lower_rad(self) -> Array:
        """Lower joint limits (model order)."""
        return np.array(self.model.lowerPositionLimit, dtype=np.float64)

    @property
    def upper_rad(self) -> Array:
        """Upper joint limits (model order)."""
        return np.array(self.model.upperPositionLimit, dtype=np.float64)

    @property
    def velocity_limit_rad_s(self) -> Array:
        """Joint speed limits (model order)."""
        return np.array(self.model.velocityLimit, dtype=np.float64)

    def dynamics(self, *, tool_frame: str | None = None,
                 singular_value_threshold: float = DEFAULT_SINGULAR_VALUE_THRESHOLD,
                 ) -> RobotDynamics:
        """A :class:`RobotDynamics` on a copy of the model (each owner gets its own).

        Args:
            tool_frame: Default frame of poses/Jacobians (default :attr:`tool_frame`).
            singular_value_threshold: ``s_thr`` of the damped inverse.
        """
        from dobhsmic.core.friction import FrictionModel

        dyn = RobotDynamics(pin.Model(self.model), tool_frame=tool_frame or self.tool_frame,
                            joint_names=self.joint_names, reduction_ratio=self.reduction_ratio,
                            singular_value_threshold=singular_value_threshold)
        dyn.nominal_friction = FrictionModel(viscous_nm_s_rad=self.viscous_nm_s_rad,
                                             coulomb_nm=self.coulomb_nm)
        return dyn


def _one_dof_joints(model: pin.Model) -> list[str]:
    return [model.names[j] for j in range(1, model.njoints)
            if model.joints[j].nq == 1 and model.joints[j].nv == 1]


def _select_joints(model: pin.Model, wanted: Sequence[str] | None,
                   mimic: set[str]) -> list[str]:
    """Arm joints in model (tree) order; raise on unknown or multi-DoF joints."""
    names = list(model.names)
    if wanted is None:
        return [n for n in _one_dof_joints(model) if n not in mimic]
    missing = [w for w in wanted if w not in names]
    require(not missing, ModelError,
            f'joints: expected names of joints in the URDF, got missing {missing} (URDF '
            f'joints: {names[1:]})')
    bad = [w for w in wanted if model.joints[names.index(w)].nq != 1
           or model.joints[names.index(w)].nv != 1]
    require(not bad, ModelError,
            f'joints: expected 1-DoF revolute or prismatic joints, got {bad} (continuous or '
            'multi-DoF joints are not supported)')
    require(len(set(wanted)) == len(wanted), ModelError,
            f'joints: expected unique names, got {list(wanted)}')
    return [n for n in names[1:] if n in wanted]


def _rebase(model: pin.Model, base_frame: str) -> None:
    """Express placements and gravity in ``base_frame`` (fixed to the root) in place."""
    require(model.existFrame(base_frame), ModelError,
            f'base_frame: expected a frame of the URDF, got {base_frame!r} (frames: '
            f'{[f.name for f in model.frames]})')
    frame = model.frames[model.getFrameId(base_frame)]
    require(frame.parentJoint == 0, ModelError,
            f'base_frame: expected a frame fixed to the URDF root, got {base_frame!r} '
            f'moving with joint {model.names[frame.parentJoint]!r}')
    root_T_base = pin.SE3(frame.placement)      # a copy: the loop below rewrites the frame
    inv = root_T_base.inverse()
    for j in range(1, model.njoints):
        if model.parents[j] == 0:
            model.jointPlacements[j] = inv * model.jointPlacements[j]
    for i in range(model.nframes):
        f = model.frames[i]
        if f.parentJoint == 0:
            f.placement = inv * f.placement
            model.frames[i] = f
    model.gravity = pin.Motion(root_T_base.rotation.T @ model.gravity.linear, np.zeros(3))


def _merge(name: str, override: tuple[float, ...] | None, urdf: Array, default: float,
           joints: Sequence[str], required: bool = False) -> Array:
    """YAML value where given, else the URDF's, else ``default`` (or an error)."""
    if override is not None:
        return np.array(override, dtype=np.float64)
    out = urdf.copy()
    gaps = np.isnan(out)
    if required and np.any(gaps):
        raise ModelError(f'{name}: expected a value per joint from the arm YAML (drives.{name})'
                         f' or the URDF, got none for {[j for j, g in zip(joints, gaps) if g]}')
    out[gaps] = default
    return out


def build_robot_model(urdf: str, arm: ArmConfig | None = None, *,
                      joint_names: Sequence[str] | None = None, base_frame: str | None = None,
                      tool_frame: str | None = None) -> RobotModel:
    """Build the arm model from URDF text (or a path / ``package://`` URI).

    Args:
        urdf: URDF XML text (as ``robot_description`` holds it) or where to read it.
        arm: Arm YAML settings (tool mount, joints, frames, drive data); optional.
        joint_names: Arm joints by name (default: the arm's, else every non-mimic 1-DoF
            joint); any order.
        base_frame: Pose frame (default: the arm's, else the URDF root).
        tool_frame: Controlled frame (default: the arm's, else ``tool0``).

    Returns:
        The :class:`RobotModel`.

    Raises:
        ModelError: Unparsable URDF, unknown joints or frames, missing effort limits.
        ConfigError: A file or package that cannot be found.
    """
    text = load_urdf_text(urdf)
    if arm is not None and arm.tool_mount is not None:
        text = arm.tool_mount.attach(text)
    try:
        full = pin.buildModelFromXML(text)
    except (RuntimeError, ValueError) as exc:
        raise ModelError(f'URDF: expected a model Pinocchio can build, got: {exc}') from exc
    mimic = _mimic_joints(text)
    wanted = joint_names if joint_names is not None else (arm.joint_names if arm else None)
    arm_joints = _select_joints(full, wanted, mimic)
    require(bool(arm_joints), ModelError, 'joints: expected at least one arm joint, got none')
    locked_pos = dict(arm.locked_joints) if arm else {}
    unknown_locked = sorted(set(locked_pos) - set(full.names))
    require(not unknown_locked, ModelError,
            f'locked_joints: expected joints of the URDF, got {unknown_locked}')
    q_ref = pin.neutral(full)
    lock_ids = []
    for j in range(1, full.njoints):
        name = full.names[j]
        if name in arm_joints or full.joints[j].nq == 0:
            continue
        lock_ids.append(j)
        if name in locked_pos:
            require(full.joints[j].nq == 1, ModelError,
                    f'locked_joints.{name}: expected a 1-DoF joint, got nq={full.joints[j].nq}')
            q_ref[full.joints[j].idx_q] = locked_pos[name]
    model = pin.buildReducedModel(full, lock_ids, q_ref) if lock_ids else pin.Model(full)
    base = base_frame or (arm.base_frame if arm else None) or full.frames[1].name
    _rebase(model, base)
    tool = tool_frame or (arm.tool_frame if arm else 'tool0')
    require(model.existFrame(tool), ModelError,
            f'tool_frame: expected a frame of the URDF, got {tool!r}')
    ft = arm.ft_sensor_frame if arm else ('ft_sensor' if model.existFrame('ft_sensor') else None)
    require(ft is None or model.existFrame(ft), ModelError,
            f'ft_sensor_frame: expected a frame of the URDF or null, got {ft!r}')
    names = tuple(model.names[1:])
    drives = arm.drives if arm else DriveOverrides()
    if arm is not None and drives != DriveOverrides():
        drives = _reorder(drives, arm.joint_names, names)
    found = read_urdf_drive_data(text, names)
    ratio = _merge('reduction_ratio', drives.reduction_ratio, found.reduction_ratio, 1.0, names)
    rotor = _merge('motor_inertia_kg_m2', drives.motor_inertia_kg_m2, found.motor_inertia_kg_m2,
                   0.0, names)
    # URDF effort="0" is the common placeholder for "unknown": treated as absent.
    urdf_effort = np.where(found.effort_limit_nm > 0.0, found.effort_limit_nm, np.nan)
    effort = _merge('effort_limit_nm', drives.effort_limit_nm, urdf_effort, 0.0, names,
                    required=True)
    require(bool(np.all(effort > 0.0)), ModelError,
            f'effort_limit_nm: expected values > 0, got {effort.tolist()}')
    model.armature[:] = rotor * ratio * ratio
    model.effortLimit[:] = effort
    return RobotModel(
        model=model, urdf_xml=text, joint_names=names, base_frame=base, tool_frame=tool,
        ft_sensor_frame=ft, reduction_ratio=ratio, motor_inertia_kg_m2=rotor,
        effort_limit_nm=effort,
        coulomb_nm=_merge('coulomb_nm', drives.coulomb_nm, found.coulomb_nm, 0.0, names),
        viscous_nm_s_rad=_merge('viscous_nm_s_rad', drives.viscous_nm_s_rad,
                                found.viscous_nm_s_rad, 0.0, names),
        locked_joints={full.names[j]: float(q_ref[full.joints[j].idx_q])
                       for j in lock_ids if full.joints[j].nq == 1})


def _reorder(drives: DriveOverrides, yaml_order: Sequence[str],
             model_order: Sequence[str]) -> DriveOverrides:
    """Drive overrides given in the YAML's joint order, permuted to the model's."""
    perm = [list(yaml_order).index(n) for n in model_order]
    values = {}
    for key in ('reduction_ratio', 'motor_inertia_kg_m2', 'effort_limit_nm', 'coulomb_nm',
                'viscous_nm_s_rad'):
        vec = getattr(drives, key)
        values[key] = None if vec is None else tuple(vec[i] for i in perm)
    return DriveOverrides(**values)


def _mimic_joints(urdf_xml: str) -> set[str]:
    """Names of the joints that mimic another (never arm joints by default)."""
    try:
        root = ET.fromstring(urdf_xml)
    except ET.ParseError as exc:
        raise ModelError(f'URDF: expected well-formed XML, got {exc}') from exc
    return {str(j.get('name')) for j in root.findall('joint') if j.find('mimic') is not None}


def load_robot_model(arm: str | ArmConfig, urdf: str | None = None) -> RobotModel:
    """Build the model of a named arm (``config/arms/<name>.yaml``) or an :class:`ArmConfig`.

    Args:
        arm: Arm name, YAML path or config.
        urdf: URDF text or location overriding the arm's ``urdf`` (e.g. the
            ``robot_description`` string a node received).

    Raises:
        ModelError: When neither gives a URDF, or it does not fit the arm.
    """
    config = arm if isinstance(arm, ArmConfig) else ArmConfig.load(arm)
    source = urdf if urdf else config.urdf
    if source is None:
        raise ModelError(f'{config.name}: expected a URDF (robot_description or model.urdf), '
                         'got none')
    return build_robot_model(source, config)
