"""The one builder: observer, controller pipeline (controller + IK + trajectory) from settings.

Two settings classes hold everything a user configures, with every default in one place:
:class:`ObserverSettings` (the ``disturbance_observer`` node's parameters) and
:class:`ControllerSettings` (the ``hsmic_controller`` node's). Their fields are the node
parameter names (nested sections give the dotted names, ``startup.ramp_s``; the sections
are the classes of the modules they configure, e.g. ``trajectory.*``
:class:`~dobhsmic.core.trajectory.TrajectorySettings`, ``gains.*``
:class:`~dobhsmic.core.gain_sets.GainOverrides`), so a node and the in-process runner build
the same objects from the same flat values:

* :func:`build_dynamics` - the nominal :class:`~dobhsmic.core.dynamics.RobotDynamics`;
* :func:`build_observer` - :class:`~dobhsmic.core.observer.MomentumObserver` with K_I from
  ``gains_per_s`` or the named gain set, friction and the compensation table;
* :func:`build_trajectory` - the planned straight line from a start pose;
* :func:`build_pipeline` - :class:`~dobhsmic.core.pipeline.ForceControlPipeline`: the
  controller ``controller_type`` names (gain set loaded once, ``gains.*`` overrides applied),
  the IK and the trajectory, reset to the start joints.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike

from dobhsmic.core.config import (
    CONTROL_DT_S,
    CONTROLLER_TYPES,
    DEFAULT_DESIRED_FORCE_N,
    ControllerConfig,
    SafetyConfig,
    StartupConfig,
)
from dobhsmic.core.contact_wrench import PointContact, observer_residual_std
from dobhsmic.core.description import JOINT_NAMES
from dobhsmic.core.dynamics import DEFAULT_JACOBIAN_DAMPING, RobotDynamics
from dobhsmic.core.errors import ConfigError, require
from dobhsmic.core.friction import FrictionModel
from dobhsmic.core.ft_sensor import FtSensorAdapter
from dobhsmic.core.gain_sets import DEFAULT_GAIN_SET, GainOverrides, GainSet, load_gain_set
from dobhsmic.core.identification.model_file import IdentifiedModel
from dobhsmic.core.ik import IKConfig, IKSolver
from dobhsmic.core.observer import MomentumObserver, ObserverConfig, TorqueCompensation
from dobhsmic.core.path_settings import PathInputSettings
from dobhsmic.core.paths import share_file
from dobhsmic.core.pipeline import ForceControlPipeline, make_controller
from dobhsmic.core.sample_timing import InputChecks
from dobhsmic.core.supervision import SupervisionConfig
from dobhsmic.core.trajectory import LinearSegment, Trajectory, TrajectorySettings

DEFAULT_MODEL_FILE = 'description/rb03a1_like_nominal_paper_like.urdf'
"""The nominal model of the shipped arm under the ``paper_like`` profile."""
DEFAULT_TOOL_FRAME = 'tool0'
WRENCH_SOURCES = ('observer', 'sensor')
NOMINAL_FRICTION = FrictionModel(viscous_nm_s_rad=(2.4, 2.4, 1.44, 0.36, 0.3, 0.18),
                                 coulomb_nm=(0.96, 1.2, 0.64, 0.2, 0.16, 0.096))
"""Eq. 2 friction of the default model: ``paper_like``'s f1 = 1.2 f_v, f2 = 0.8 f_c."""
DESIRED_FORCE_LIMIT_N = 200.0


def _distinct(names: tuple[str, ...]) -> None:
    require(len(set(names)) == len(names) and bool(names), ConfigError,
            f'joint_names: expected distinct names, got {list(names)}')



@dataclass(frozen=True)
class ObserverSettings:
    """Everything the momentum observer is built from (the observer node's parameters).

    Attributes:
        joint_names: Joint order of every vector (with ``arm``: the default means the arm's).
        model_file: Nominal URDF (share-relative or absolute; with ``arm``: the default means
            the arm YAML's ``model.urdf``).
        tool_frame: Frame of the estimated wrench (with ``arm``: the default means the arm's).
        arm: Arm YAML (``config/arms/<name>.yaml`` or a path; '' = none): joints by name,
            frames, drive data and tool mount for any URDF (:mod:`dobhsmic.core.robot_model`).
        robot_description: URDF text (robot_state_publisher's parameter); '' = ``model_file``.
        gain_set: Gain set whose ``observer.k_i`` is K_I when ``gains_per_s`` is empty (a set
            without one falls back to :data:`DEFAULT_GAIN_SET`).
        gains_per_s: K_I (eq. 9) per joint, 1/s (> 0), or empty for the gain set's.
        dt_s: Sample period, s.
        friction: Nominal eq. 2 friction.
        jacobian_damping: Maximum ``lambda^2`` of the damped ``J^-T``.
        compensation_file: Torque compensation table (.npz / .yaml), '' for none.
        inputs: Joint-state checks (stamps, gaps, effort limits).
        identified_model_file: Identified-model file of ``dobhsmic identify`` ('' for none):
            its inertial parameters replace the nominal ones, its friction law replaces
            ``friction`` and its effort ripple is removed from the measured torque.
        identified_friction_law: ``selected`` (the law the identification chose per joint)
            or ``eq2`` (its eq. 2 fit of the same sweeps).
        friction_velocity_window: Velocity the friction is evaluated at: 0 the velocity
            signal; ``m >= 1`` the encoder difference over ``m`` samples.
        contact_point_tool0_m: Estimate the wrench as a force through this point of tool0
            (the tool tip), m; empty for the full ``J^-T r`` of eq. 11.
        effort_noise_std_nm: Effort-signal noise per joint weighting the point-contact
            estimate, N m; empty: the identified model's, else equal weights.
    """

    joint_names: tuple[str, ...] = JOINT_NAMES
    model_file: str = DEFAULT_MODEL_FILE
    tool_frame: str = DEFAULT_TOOL_FRAME
    arm: str = ''
    robot_description: str = ''
    gain_set: str = DEFAULT_GAIN_SET
    gains_per_s: tuple[float, ...] = ()
    dt_s: float = CONTROL_DT_S
    friction: FrictionModel = NOMINAL_FRICTION
    jacobian_damping: float = DEFAULT_JACOBIAN_DAMPING
    compensation_file: str = ''
    inputs: InputChecks = field(default_factory=InputChecks)
    identified_model_file: str = ''
    identified_friction_law: str = 'selected'
    friction_velocity_window: int = 0
    contact_point_tool0_m: tuple[float, ...] = ()
    effort_noise_std_nm: tuple[float, ...] = ()

    def __post_init__(self) -> None:
        _distinct(self.joint_names)
        require(len(self.contact_point_tool0_m) in (0, 3), ConfigError,
                f'contact_point_tool0_m: expected 3 values or none, got '
                f'{list(self.contact_point_tool0_m)}')
        require(all(v > 0.0 for v in self.effort_noise_std_nm), ConfigError,
                f'effort_noise_std_nm: expected values > 0, got {list(self.effort_noise_std_nm)}')
        require(self.identified_friction_law in ('selected', 'eq2'), ConfigError,
                "identified_friction_law: expected 'selected' or 'eq2', got "
                f'{self.identified_friction_law!r}')
        require(self.friction_velocity_window >= 0, ConfigError,
                f'friction_velocity_window: expected an integer >= 0, got '
                f'{self.friction_velocity_window}')

    def gains(self) -> tuple[float, ...]:
        """K_I: ``gains_per_s``, else the gain set's ``observer.k_i``."""
        if self.gains_per_s:
            return self.gains_per_s
        gains = load_gain_set(self.gain_set)
        if gains.observer_k_i is None:
            gains = load_gain_set(DEFAULT_GAIN_SET)
        require(gains.observer_k_i is not None, ConfigError,
                f'observer gain set: expected observer.k_i in {gains.name!r}, got none')
        return tuple(gains.observer_k_i or ())

    def observer_config(self, n_joints: int | None = None) -> ObserverConfig:
        """The core :class:`ObserverConfig` (validated; for ``n_joints`` joints when given).

        Raises:
            ConfigError: Invalid values, or K_I / friction not of one value per joint.
        """
        identified = identified_model(self)
        config = ObserverConfig(
            gains_per_s=self.gains(), dt_s=self.dt_s,
            friction=(self.friction if identified is None else identified.friction_eq2
                      if self.identified_friction_law == 'eq2' else identified.friction),
            jacobian_damping=self.jacobian_damping,
            friction_velocity_window=self.friction_velocity_window,
            effort_ripple=None if identified is None else identified.ripple,
            point_contact=self.point_contact(identified))
        if n_joints is not None:
            size = config.gains.size
            require(size in (1, n_joints), ConfigError,
                    f'gains_per_s: expected {n_joints} values (one per joint of the model), '
                    f'got {size}')
            if not (self.arm and self.default_friction()):   # an arm's default: its own
                config.friction.for_joints(n_joints)
        return config

    def default_friction(self) -> bool:
        """``friction`` is :data:`NOMINAL_FRICTION` (the RB03A1-like arm's default)."""
        f, d = self.friction, NOMINAL_FRICTION
        return (f.n == d.n and bool(np.array_equal(f.viscous, d.viscous))
                and bool(np.array_equal(f.coulomb, d.coulomb))
                and f.sign_velocity_rad_s == d.sign_velocity_rad_s)

    def compensation_path(self) -> Path | None:
        """The resolved compensation file, or None."""
        return share_file(self.compensation_file) if self.compensation_file else None

    def point_contact(self, identified: IdentifiedModel | None) -> PointContact | None:
        """The point-contact estimate of ``contact_point_tool0_m``, or None."""
        if not self.contact_point_tool0_m:
            return None
        noise = self.effort_noise_std_nm or (
            identified.effort_noise_std_nm if identified is not None else ())
        std = observer_residual_std(noise, self.gains(), self.dt_s) if noise else ()
        return PointContact(self.contact_point_tool0_m, std)


@dataclass(frozen=True)
class ControllerSettings:
    """Everything the control pipeline is built from (the controller node's parameters).

    Attributes:
        joint_names: Joint order of states and commands (with ``arm``: the default means the
            arm's).
        model_file: Nominal URDF (share-relative or absolute; with ``arm``: the default means
            the arm YAML's ``model.urdf``).
        tool_frame: Controlled frame (with ``arm``: the default means the arm's).
        arm: Arm YAML ('' = none), see :class:`ObserverSettings`.
        robot_description: URDF text; '' = ``model_file``.
        controller_type: One of :data:`dobhsmic.core.config.CONTROLLER_TYPES`.
        q_start: Joints whose tool pose starts the trajectory and whose command is held
            first, rad (empty: the caller's, e.g. the first joint state).
        gain_set: Gain set name (``config/gain_sets/NAME.yaml``) or file.
        gains: Overrides of gain-set entries.
        desired_force_n: Desired tool0 fz ON the robot (pressing < 0), N.
        dt_s: Control cycle, s.
        force_dims_feedforward: See :class:`dobhsmic.core.config.ControllerConfig`.
        trajectory: The planned straight line.
        startup: Start-up phases and adjustment limits.
        safety: Force limit, back-off and joint limits.
        ik: Inverse kinematics.
        wrench_source: ``'observer'`` (tool0 estimate) or ``'sensor'`` (raw F/T, eq. 12).
        ft_sensor: Raw F/T reading -> tool0 (used with ``wrench_source: sensor``).
        supervision: Holds, resumes, estimate checks and command bounds.
        inputs: Joint-state checks (stamps, effort limits).
        identified_model_file: Identified-model file of ``dobhsmic identify`` ('' for none):
            its inertial parameters replace the nominal ones in the controller's model.
        path: Paths from topics (``~/path``, ``~/setpoint``): checks and playing.
    """

    joint_names: tuple[str, ...] = JOINT_NAMES
    model_file: str = DEFAULT_MODEL_FILE
    tool_frame: str = DEFAULT_TOOL_FRAME
    arm: str = ''
    robot_description: str = ''
    controller_type: str = 'hsmic'
    q_start: tuple[float, ...] = ()
    gain_set: str = DEFAULT_GAIN_SET
    gains: GainOverrides = field(default_factory=GainOverrides)
    desired_force_n: float = DEFAULT_DESIRED_FORCE_N
    dt_s: float = CONTROL_DT_S
    force_dims_feedforward: bool = True
    trajectory: TrajectorySettings = field(default_factory=TrajectorySettings)
    startup: StartupConfig = field(default_factory=StartupConfig)
    safety: SafetyConfig = field(default_factory=SafetyConfig)
    ik: IKConfig = field(default_factory=IKConfig)
    wrench_source: str = 'observer'
    ft_sensor: FtSensorAdapter = field(default_factory=FtSensorAdapter)
    supervision: SupervisionConfig = field(default_factory=SupervisionConfig)
    inputs: InputChecks = field(default_factory=InputChecks)
    identified_model_file: str = ''
    path: PathInputSettings = field(default_factory=PathInputSettings)

    def __post_init__(self) -> None:
        _distinct(self.joint_names)
        require(self.controller_type in CONTROLLER_TYPES, ConfigError,
                f'controller_type: expected one of {list(CONTROLLER_TYPES)}, got '
                f'{self.controller_type!r}')
        require(self.wrench_source in WRENCH_SOURCES, ConfigError,
                f'wrench_source: expected one of {list(WRENCH_SOURCES)}, got '
                f'{self.wrench_source!r}')
        require(len(self.q_start) in (0, len(self.joint_names)) or bool(self.arm), ConfigError,
                f'q_start: expected {len(self.joint_names)} values or none, got '
                f'{len(self.q_start)}')
        require(-DESIRED_FORCE_LIMIT_N <= self.desired_force_n <= 0.0, ConfigError,
                f'desired_force_n: expected -{DESIRED_FORCE_LIMIT_N:g} <= value <= 0 N '
                f'(pressing; a contact cannot pull), got {self.desired_force_n}')

    def gain_set_with_overrides(self) -> GainSet:
        """The named gain set (loaded once per file version) with ``gains`` applied."""
        return load_gain_set(self.gain_set).with_overrides(self.gains.layout_overrides())

    def controller_config(self) -> ControllerConfig:
        """The core :class:`ControllerConfig` (validated)."""
        return ControllerConfig(
            type=self.controller_type, gain_set=self.gain_set_with_overrides(),
            desired_wrench_tool0=(0.0, 0.0, self.desired_force_n, 0.0, 0.0, 0.0),
            dt_s=self.dt_s, startup=self.startup, safety=self.safety,
            force_dims_feedforward=self.force_dims_feedforward)

    def ft_adapter(self) -> FtSensorAdapter | None:
        """The F/T conversion when the wrench comes from the sensor, else None."""
        return self.ft_sensor if self.wrench_source == 'sensor' else None


def identified_model(settings: ObserverSettings | ControllerSettings,
                     ) -> IdentifiedModel | None:
    """The identified model of ``identified_model_file``, or None when it is empty."""
    if not settings.identified_model_file:
        return None
    return IdentifiedModel.load(share_file(settings.identified_model_file))


def build_dynamics(settings: ObserverSettings | ControllerSettings,
                   robot_description: str = '') -> RobotDynamics:
    """The model of either settings (nominal, or with the identified inertial parameters).

    With an ``identified_model_file`` its inertial parameters replace the model's.

    Without ``arm`` and URDF text: :meth:`RobotDynamics.from_urdf` of ``model_file``,
    ``tool_frame``, ``joint_names`` (as always). Otherwise
    :func:`dobhsmic.core.robot_model.build_robot_model` of the URDF text
    (``robot_description`` given here, e.g. from the latched topic, else the setting), else
    ``model_file`` (the arm's ``model.urdf`` when it is the default), with the arm YAML; a
    default ``joint_names`` / ``tool_frame`` then means the arm's (or every 1-DoF joint and
    ``tool0`` without an arm).
    """
    dynamics = _nominal_dynamics(settings, robot_description)
    identified = identified_model(settings)
    return dynamics if identified is None else identified.dynamics(dynamics)


def _nominal_dynamics(settings: ObserverSettings | ControllerSettings,
                      robot_description: str) -> RobotDynamics:
    text = robot_description or settings.robot_description
    if not settings.arm and not text:
        return RobotDynamics.from_urdf(settings.model_file, tool_frame=settings.tool_frame,
                                       joint_names=settings.joint_names)
    from dobhsmic.core.arm_config import ArmConfig
    from dobhsmic.core.robot_model import build_robot_model

    arm = ArmConfig.load(settings.arm) if settings.arm else None
    source = text or settings.model_file
    if arm is not None and not text and settings.model_file == DEFAULT_MODEL_FILE and arm.urdf:
        source = arm.urdf
    joints = None if settings.joint_names == JOINT_NAMES and arm is not None else \
        settings.joint_names
    tool = None if settings.tool_frame == DEFAULT_TOOL_FRAME and arm is not None else \
        settings.tool_frame
    return build_robot_model(source, arm, joint_names=joints, tool_frame=tool).dynamics()


def build_observer(settings: ObserverSettings, dynamics: RobotDynamics | None = None,
                   compensation: TorqueCompensation | None = None) -> MomentumObserver:
    """The momentum observer of ``settings``.

    Args:
        settings: Observer settings.
        dynamics: Its nominal model (None: :func:`build_dynamics`).
        compensation: A table given in code; None loads ``compensation_file`` (if any).

    Returns:
        The observer (initialised by its first update).
    """
    dyn = build_dynamics(settings) if dynamics is None else dynamics
    if compensation is None:
        path = settings.compensation_path()
        compensation = TorqueCompensation.load(path) if path is not None else None
    config = settings.observer_config()
    if settings.arm and dyn.nominal_friction is not None and settings.default_friction():
        # An arm's observer with the default friction: the arm's own nominal friction.
        config = replace(config, friction=dyn.nominal_friction)
    return MomentumObserver(dyn, config, compensation)


def build_trajectory(settings: TrajectorySettings, start_pose: ArrayLike) -> LinearSegment:
    """The planned straight line from ``start_pose`` (``base_T_tool0``, 4 x 4)."""
    start = np.array(start_pose, dtype=float)
    end = start.copy()
    if settings.length_m > 0.0:
        end[:3, 3] += settings.unit_direction * settings.length_m
        return LinearSegment(start, end, speed_m_s=settings.speed_m_s, profile=settings.profile,
                             blend_s=settings.blend_s)
    return LinearSegment(start, end, duration_s=settings.duration_s, profile=settings.profile,
                         blend_s=settings.blend_s)


def build_pipeline(settings: ControllerSettings, dynamics: RobotDynamics,
                   q_start: ArrayLike | None = None, *, trajectory: Trajectory | None = None,
                   config: ControllerConfig | None = None) -> ForceControlPipeline:
    """The control pipeline of ``settings``, reset to hold ``q_start``.

    Args:
        settings: Controller settings.
        dynamics: The controller's nominal model.
        q_start: Start joints, rad (None: ``settings.q_start``).
        trajectory: A reference given in code (a recorded path); None builds the straight
            line of ``settings.trajectory`` from the tool pose at ``q_start``.
        config: ``settings.controller_config()`` when the caller has it already.

    Returns:
        The reset pipeline.

    Raises:
        ConfigError: Without start joints.
    """
    q0 = np.array(settings.q_start if q_start is None else q_start, dtype=float)
    require(q0.shape == (dynamics.n,), ConfigError,
            f'q_start: expected {dynamics.n} joint positions, got {q0.tolist()}')
    cfg = settings.controller_config() if config is None else config
    traj = (build_trajectory(settings.trajectory, dynamics.frame_pose(q0))
            if trajectory is None else trajectory)
    ik = IKSolver(dynamics, settings.ik)
    if dynamics.n > 6:
        ik.set_posture(q0)            # a redundant arm keeps its start posture (null space)
    pipeline = ForceControlPipeline(dynamics, ik, make_controller(cfg), traj, cfg,
                                    settings.supervision)
    pipeline.reset(q0)
    return pipeline
