"""The MuJoCo world: the true robot, its tool and the workpieces, with the contact model.

The robot is the arm of :attr:`WorldConfig.arm` (:mod:`sim_bridge.arm`): the RB03A1-like arm
from :func:`dobhsmic.core.description.generate_mjcf` (the *true* model, the single source of
truth shared with its URDF), or any serial arm compiled from its URDF
(:mod:`sim_bridge.urdf_world`). Both carry the same names: sites ``tool0`` (the tool tip
frame) and ``ft_sensor``, sensors ``ft_force``/``ft_torque``, one ``<joint>_motor`` per arm
joint first. The only robot geom that collides is the tool tip sphere ``tool_tip``
(``contype=2``), whose lowest point is the ``tool0`` origin. Arm joint vectors have the arm's
``n`` entries (6 or 7); extra joints (a gripper's fingers) follow the arm's in ``qpos`` and
are held by their own actuators.

Workpieces
    * :class:`PlanarWorkpiece` (experiments 1-3): a box whose top face is the horizontal plane
      ``z = surface_height_m`` (``base_link`` frame). Sphere-box contact on a face is analytic
      and smooth.
    * :class:`CurvedWorkpiece` (experiment 4): a large sphere (default radius 1 m) whose apex
      is at ``apex_xy_m`` / ``apex_height_m``: ``z(x, y) = z_c + sqrt(R^2 - dx^2 - dy^2)`` with
      ``z_c = apex_height_m - R``, i.e. ``z ~ h0 - (dx^2 + dy^2) / (2 R)`` near the apex. A
      path linear in X and Y is then nonlinear in Z with a small, smooth curvature change
      (``1 / R``); a 150 mm path across the apex drops 2.8 mm at its ends and tilts the normal
      by at most 4.3 deg. Sphere-sphere contact is analytic (no mesh, no height-field
      facets), so the contact force is smooth along the path.

Contact model (one explicit ``<pair>`` tool_tip/workpiece; the workpiece also has
``conaffinity=2`` but MuJoCo skips dynamic contacts that duplicate an explicit pair)
    MuJoCo's soft contact with the direct form ``solref = (-k_s, -b_s)`` and a flat impedance
    ``solimp = (d, d, ...)`` produces, in the normal direction,

        f_n = (k_s * pen - b_s * v_n) / ((1 - d) * A0) - d / ((1 - d) * A0) * a_n

    where ``A0`` is MuJoCo's constant approximation of the contact's inverse inertia
    (``body_invweight0`` of the tool body, computed once at compile time at ``qpos0``), ``pen``
    the penetration and ``v_n``, ``a_n`` the normal velocity and acceleration. We therefore set

        k_s = k * (1 - d) * A0,    b_s = c * (1 - d) * A0,    c = 2 * zeta * sqrt(k * m_eff)

    which gives exactly ``f_n = k * pen - c * v_n`` (force over penetration = ``k``, constant
    over depth because ``d`` is flat) up to the small added-mass term ``d / ((1 - d) A0)``;
    ``d = CONTACT_IMPEDANCE = 0.01`` keeps that term at about 1 % of the tool-tip mass.
    ``m_eff = 1 / (n^T J M^-1 J^T n)`` is the true effective mass of the tool tip along the
    vertical at the arm's reference working pose (``reference_q_rad`` of the arm YAML; for
    the RB03A1-like arm :data:`REFERENCE_TOOL_POSITION_M`, 3.6 kg), and
    ``zeta`` is the profile's damping ratio (1 = critical).

    Friction: elliptic cone, ``condim=3``, ``mu`` from the profile. With the small impedance
    the friction rows would be very soft (viscous-like) by default, so ``opt.impratio`` is
    raised (:data:`IMPRATIO`) to make them almost rigid (stick until ``|f_t| = mu f_n``, then
    slide on the cone) and ``solreffriction`` sets the stick-velocity decay rate to
    :data:`FRICTION_STICK_RATE_1_S` (below the explicit stability limit ``2 / dt``).

The private inverse kinematics (:func:`tool_down_pose`) is a damped-least-squares solve on
MuJoCo's site Jacobian, so this module does not depend on the controller's IK.
"""

from __future__ import annotations

from dataclasses import dataclass, field
import math

import mujoco
import numpy as np
from numpy.typing import ArrayLike, NDArray

from dobhsmic.core.description import RobotSpec, generate_mjcf, load_spec
from dobhsmic.core.errors import ConfigError, IKError, as_vector, require
from sim_bridge.arm import DEFAULT_ARM, SimArm, load_sim_arm
from sim_bridge.profile import SimProfile

Array = NDArray[np.float64]

WORKPIECE_GEOM = 'workpiece'
TOOL_TIP_GEOM = 'tool_tip'
TOOL_SITE = 'tool0'
SENSOR_SITE = 'ft_sensor'
CONTACT_SENSOR = 'tool_tip_contact'
CONTACT_IMPEDANCE = 0.01
"""Flat MuJoCo impedance ``d`` of the tool/workpiece contact (see module docstring)."""
IMPRATIO = 1.0e4
"""``opt.impratio``: friction-row regularisation = normal-row regularisation / IMPRATIO."""
FRICTION_STICK_RATE_1_S = 500.0
"""Decay rate (1/s) of the sticking slip velocity in the friction rows."""
REFERENCE_TOOL_POSITION_M = (0.40, 0.0, 0.25)
"""Reference working position of ``tool0`` (tool pointing down) used for m_eff and the servo
reference inertia."""
TOOL_DOWN_ROTATION = np.diag([1.0, -1.0, -1.0])
"""``base_R_tool0`` with the tool pointing straight down: X = base X, Z = -base Z."""
REFERENCE_TOOL_DOWN_Q = (0.0, 0.405688623745745, 0.0328761305715929, 0.0,
                         1.1322315724775585, 0.0)
"""Joint configuration (rad) that puts ``tool0`` at (0.40, 0.0, 0.25) m pointing down."""


@dataclass(frozen=True)
class PlanarWorkpiece:
    """A box whose top face is the horizontal plane ``z = surface_height_m``.

    Attributes:
        surface_height_m: Height of the top face in ``base_link``.
        centre_xy_m: Centre of the face in ``base_link``.
        size_xy_m: Face size along X and Y.
        thickness_m: Box thickness below the face.
    """

    surface_height_m: float = 0.25
    centre_xy_m: tuple[float, float] = (0.40, 0.0)
    size_xy_m: tuple[float, float] = (0.40, 0.30)
    thickness_m: float = 0.05

    def __post_init__(self) -> None:
        as_vector('centre_xy_m', self.centre_xy_m, 2)
        size = as_vector('size_xy_m', self.size_xy_m, 2)
        require(bool(np.all(size > 0.0)), ConfigError,
                f'size_xy_m: expected 2 numbers > 0, got {size.tolist()}')
        require(math.isfinite(self.surface_height_m), ConfigError,
                f'surface_height_m: expected a finite number, got {self.surface_height_m!r}')
        require(math.isfinite(self.thickness_m) and self.thickness_m > 0.0, ConfigError,
                f'thickness_m: expected a number > 0, got {self.thickness_m!r}')

    def mjcf(self) -> str:
        """The workpiece geom as MJCF."""
        cx, cy = self.centre_xy_m
        sx, sy = self.size_xy_m
        cz = self.surface_height_m - self.thickness_m / 2.0
        return (f'<geom name="{WORKPIECE_GEOM}" type="box" size="{sx / 2!r} {sy / 2!r} '
                f'{self.thickness_m / 2!r}" pos="{cx!r} {cy!r} {cz!r}" contype="0" '
                'conaffinity="2" condim="3" rgba="0.4 0.5 0.7 1"/>')

    def surface_height(self, x_m: float, y_m: float) -> float:
        """Height of the surface above ``(x_m, y_m)`` in ``base_link``."""
        return float(self.surface_height_m)

    def surface_normal(self, x_m: float, y_m: float) -> Array:
        """Outward unit normal of the surface at ``(x_m, y_m)``."""
        return np.array([0.0, 0.0, 1.0])


@dataclass(frozen=True)
class CurvedWorkpiece:
    """A large sphere cap: smooth surface, small constant curvature ``1 / radius_m``.

    Attributes:
        apex_height_m: Height of the highest point (the apex) in ``base_link``.
        apex_xy_m: X, Y of the apex in ``base_link``.
        radius_m: Sphere radius (curvature radius of the surface).
    """

    apex_height_m: float = 0.25
    apex_xy_m: tuple[float, float] = (0.40, 0.0)
    radius_m: float = 1.0

    def __post_init__(self) -> None:
        as_vector('apex_xy_m', self.apex_xy_m, 2)
        require(math.isfinite(self.apex_height_m), ConfigError,
                f'apex_height_m: expected a finite number, got {self.apex_height_m!r}')
        require(math.isfinite(self.radius_m) and self.radius_m >= 0.1, ConfigError,
                f'radius_m: expected a number >= 0.1, got {self.radius_m!r}')

    def mjcf(self) -> str:
        """The workpiece geom as MJCF."""
        cx, cy = self.apex_xy_m
        cz = self.apex_height_m - self.radius_m
        return (f'<geom name="{WORKPIECE_GEOM}" type="sphere" size="{self.radius_m!r}" '
                f'pos="{cx!r} {cy!r} {cz!r}" contype="0" conaffinity="2" condim="3" '
                'rgba="0.4 0.5 0.7 1"/>')

    def surface_height(self, x_m: float, y_m: float) -> float:
        """Height of the sphere's upper surface above ``(x_m, y_m)``.

        Raises:
            ConfigError: Outside the sphere's footprint.
        """
        dx = x_m - self.apex_xy_m[0]
        dy = y_m - self.apex_xy_m[1]
        r2 = self.radius_m ** 2 - dx * dx - dy * dy
        require(r2 > 0.0, ConfigError,
                f'(x, y): expected a point above the sphere, got ({x_m}, {y_m})')
        return float(self.apex_height_m - self.radius_m + math.sqrt(r2))

    def surface_normal(self, x_m: float, y_m: float) -> Array:
        """Outward unit normal of the surface at ``(x_m, y_m)``."""
        z = self.surface_height(x_m, y_m)
        centre = np.array([self.apex_xy_m[0], self.apex_xy_m[1],
                           self.apex_height_m - self.radius_m])
        n = np.array([x_m, y_m, z]) - centre
        return np.asarray(n / np.linalg.norm(n), dtype=np.float64)


Workpiece = PlanarWorkpiece | CurvedWorkpiece


@dataclass(frozen=True)
class WorldConfig:
    """What the simulated world contains.

    Attributes:
        workpiece: The workpiece, or ``None`` for free space.
        robot_spec_file: Robot description source of the ``spec`` builder (relative to the
            share directory; the RB03A1-like arm's by default).
        arm: The arm (``config/arms/<name>.yaml`` name or path).
        visuals: Keep a URDF arm's visual meshes (viewing only; they never collide).
    """

    workpiece: Workpiece | None = None
    robot_spec_file: str = 'config/robot/rb03a1_like.yaml'
    arm: str = DEFAULT_ARM
    visuals: bool = False

    def __post_init__(self) -> None:
        require(self.workpiece is None
                or isinstance(self.workpiece, (PlanarWorkpiece, CurvedWorkpiece)),
                ConfigError, 'workpiece: expected PlanarWorkpiece, CurvedWorkpiece or None, '
                f'got {type(self.workpiece).__name__}')


@dataclass
class ContactParameters:
    """The MuJoCo contact parameters derived from the profile (documentation and tests).

    Attributes:
        stiffness_n_m: Physical normal stiffness k.
        damping_n_s_m: Physical normal damping c.
        effective_mass_kg: m_eff used for the critical damping.
        inverse_weight: MuJoCo's A0 (1/kg) of the contact.
        solref: The direct solref pair written into the model.
        solimp: The impedance parameters.
    """

    stiffness_n_m: float
    damping_n_s_m: float
    effective_mass_kg: float
    inverse_weight: float
    solref: tuple[float, float]
    solimp: tuple[float, float, float, float, float]


@dataclass
class SimWorld:
    """A compiled MuJoCo world and the ids the simulator needs.

    Attributes:
        model: The MuJoCo model.
        spec: The true robot spec it was generated from (``None`` for a URDF arm).
        config: The world configuration.
        contact: The contact parameters (``None`` without a workpiece).
        arm: The simulated arm (joint names, limits, drive data, reference pose).
    """

    model: mujoco.MjModel
    spec: RobotSpec | None
    config: WorldConfig
    contact: ContactParameters | None
    arm: SimArm
    tool_site: int = field(init=False)
    sensor_site: int = field(init=False)
    sensor_body: int = field(init=False)
    tool_tip_geom: int = field(init=False)
    workpiece_geom: int = field(init=False)
    force_adr: int = field(init=False)
    torque_adr: int = field(init=False)
    contact_adr: int = field(init=False)
    sensor_com_m: Array = field(init=False)

    def __post_init__(self) -> None:
        m = self.model
        obj = mujoco.mjtObj
        self.tool_site = mujoco.mj_name2id(m, obj.mjOBJ_SITE, TOOL_SITE)
        self.sensor_site = mujoco.mj_name2id(m, obj.mjOBJ_SITE, SENSOR_SITE)
        self.sensor_body = int(m.site_bodyid[self.sensor_site])
        self.tool_tip_geom = mujoco.mj_name2id(m, obj.mjOBJ_GEOM, TOOL_TIP_GEOM)
        self.workpiece_geom = mujoco.mj_name2id(m, obj.mjOBJ_GEOM, WORKPIECE_GEOM)
        force = mujoco.mj_name2id(m, obj.mjOBJ_SENSOR, 'ft_force')
        torque = mujoco.mj_name2id(m, obj.mjOBJ_SENSOR, 'ft_torque')
        require(min(self.tool_site, self.sensor_site, self.tool_tip_geom, force, torque) >= 0,
                ConfigError, 'MJCF: expected sites tool0/ft_sensor, geom tool_tip and sensors '
                'ft_force/ft_torque, got a model without some of them')
        self.force_adr = int(m.sensor_adr[force])
        self.torque_adr = int(m.sensor_adr[torque])
        require(self.torque_adr == self.force_adr + 3, ConfigError,
                f'MJCF: expected ft_torque right after ft_force in sensordata, got addresses '
                f'{self.force_adr} and {self.torque_adr}')
        contact = mujoco.mj_name2id(m, obj.mjOBJ_SENSOR, CONTACT_SENSOR)
        self.contact_adr = int(m.sensor_adr[contact]) if contact >= 0 else -1
        # Shaft centre of mass in the ft_sensor site frame (rigidly attached).
        data = mujoco.MjData(m)
        mujoco.mj_kinematics(m, data)
        rot = data.site_xmat[self.sensor_site].reshape(3, 3)
        self.sensor_com_m = rot.T @ (data.xipos[self.sensor_body]
                                     - data.site_xpos[self.sensor_site])
        n = self.arm.n
        names = tuple(mujoco.mj_id2name(m, obj.mjOBJ_JOINT, i) for i in range(m.njnt))
        require(names[:n] == self.arm.joint_names and m.nq == m.nv == m.njnt, ConfigError,
                f'MJCF joints: expected {list(self.arm.joint_names)} first (1-DoF joints), '
                f'got {list(names)}')
        self.n = n

    @property
    def lower_rad(self) -> Array:
        """Joint lower limits."""
        return self.arm.lower_rad.copy()

    @property
    def upper_rad(self) -> Array:
        """Joint upper limits."""
        return self.arm.upper_rad.copy()

    @property
    def effort_limit_nm(self) -> Array:
        """Drive torque saturation (URDF effort limits)."""
        return self.arm.effort_limit_nm.copy()

    def hold_qpos(self, q_rad: ArrayLike) -> Array:
        """Full ``qpos`` of an arm configuration with the extra joints at their hold."""
        qpos = np.array(self.model.qpos0, dtype=np.float64)
        qpos[:self.n] = as_vector('q_rad', q_rad, self.n)
        qpos[self.n:] = self.arm.extra_hold_q
        return qpos

    def tool_pose(self, q_rad: ArrayLike) -> Array:
        """``base_T_tool0`` (4x4) of a joint configuration (true kinematics)."""
        data = mujoco.MjData(self.model)
        data.qpos[:] = self.hold_qpos(q_rad)
        mujoco.mj_kinematics(self.model, data)
        pose = np.eye(4)
        pose[:3, :3] = data.site_xmat[self.tool_site].reshape(3, 3)
        pose[:3, 3] = data.site_xpos[self.tool_site]
        return pose

    def tool_down_pose(self, x_m: float, y_m: float, z_m: float,
                       q_seed: ArrayLike | None = None) -> Array:
        """Joint configuration placing ``tool0`` at ``(x, y, z)`` pointing straight down.

        Args:
            x_m: X of the ``tool0`` origin in ``base_link``.
            y_m: Y of the ``tool0`` origin in ``base_link``.
            z_m: Z of the ``tool0`` origin in ``base_link``.
            q_seed: Start of the iteration (default: the arm's reference configuration,
                :data:`REFERENCE_TOOL_DOWN_Q` for the RB03A1-like arm).

        Returns:
            Joint positions (n,), rad, within the joint limits.

        Raises:
            IKError: When the solve does not converge to 1e-9 m / 1e-9 rad.
        """
        target = np.eye(4)
        target[:3, :3] = TOOL_DOWN_ROTATION
        target[:3, 3] = (x_m, y_m, z_m)
        seed = self.arm.reference_q_rad if q_seed is None else q_seed
        return solve_ik(self.model, self.tool_site, target,
                        self.hold_qpos(as_vector('q_seed', seed, self.n)), n=self.n)

    def contact_pose(self, x_m: float, y_m: float, penetration_m: float,
                     q_seed: ArrayLike | None = None) -> Array:
        """Tool-down configuration with the tool tip ``penetration_m`` into the workpiece.

        Args:
            x_m: Tool X in ``base_link``.
            y_m: Tool Y in ``base_link``.
            penetration_m: Depth of the tool0 origin below the surface (>= 0 presses).
            q_seed: Optional IK seed.

        Returns:
            Joint positions (n,), rad.

        Raises:
            ConfigError: Without a workpiece.
        """
        workpiece = self.config.workpiece
        require(workpiece is not None, ConfigError,
                'contact_pose: expected a world with a workpiece, got none')
        assert workpiece is not None
        z = workpiece.surface_height(x_m, y_m) - penetration_m
        return self.tool_down_pose(x_m, y_m, z, q_seed)


def solve_ik(model: mujoco.MjModel, site: int, target: Array, q_seed: Array, *,
             tolerance: float = 1e-10, max_iterations: int = 200,
             damping: float = 1e-8, n: int | None = None) -> Array:
    """Damped least squares on the site Jacobian (position and orientation).

    Only the first ``n`` joints (the arm's) move; with 7 of them the minimum-norm step keeps
    the solution near the seed in the null space.

    Args:
        model: MuJoCo model.
        site: Site id whose pose is driven to ``target``.
        target: Desired ``base_T_site`` (4x4).
        q_seed: Start configuration (``model.nq``,), extra joints included.
        tolerance: Stop when the stacked position/rotation error norm is below this.
        max_iterations: Iteration limit.
        damping: Levenberg damping added to ``J J^T``.
        n: Number of arm joints (default: every joint).

    Returns:
        Arm joint positions (n,), rad.

    Raises:
        IKError: When it does not converge or the solution leaves the joint limits.
    """
    n = model.nv if n is None else n
    data = mujoco.MjData(model)
    q = np.array(q_seed, dtype=np.float64)
    jp = np.zeros((3, model.nv))
    jr = np.zeros((3, model.nv))
    err = np.inf
    for _ in range(max_iterations):
        data.qpos[:] = q
        mujoco.mj_kinematics(model, data)
        mujoco.mj_comPos(model, data)
        rot = data.site_xmat[site].reshape(3, 3)
        e_rot = target[:3, :3] @ rot.T
        e = np.concatenate([target[:3, 3] - data.site_xpos[site],
                            0.5 * np.array([e_rot[2, 1] - e_rot[1, 2], e_rot[0, 2] - e_rot[2, 0],
                                            e_rot[1, 0] - e_rot[0, 1]])])
        err = float(np.linalg.norm(e))
        if err < tolerance:
            break
        mujoco.mj_jacSite(model, data, jp, jr, site)
        jac = np.vstack([jp, jr])[:, :n]
        q[:n] = q[:n] + jac.T @ np.linalg.solve(jac @ jac.T + damping * np.eye(6), e)
    lower = model.jnt_range[:n, 0]
    upper = model.jnt_range[:n, 1]
    if not err < 1e-9:
        raise IKError(f'IK: expected convergence to 1e-9, got error {err:.3g}')
    if np.any(q[:n] < lower) or np.any(q[:n] > upper):
        raise IKError(f'IK: expected a solution inside the joint limits, got {q[:n].tolist()}')
    return q[:n].copy()


def build_world(config: WorldConfig, profile: SimProfile) -> SimWorld:
    """Generate and compile the MuJoCo world for a profile.

    Args:
        config: Workpiece and robot description.
        profile: Supplies the physics step and the contact parameters.

    Returns:
        The compiled world.
    """
    arm = load_sim_arm(config.arm)
    extra = '' if config.workpiece is None else config.workpiece.mjcf()
    sensors = '' if config.workpiece is None else (
        f'    <contact name="{CONTACT_SENSOR}" geom1="{TOOL_TIP_GEOM}" geom2="{WORKPIECE_GEOM}" '
        'num="1" reduce="netforce" data="found force torque pos"/>')
    spec: RobotSpec | None = None
    if arm.builder == 'spec':
        spec = load_spec(config.robot_spec_file)
        xml = generate_mjcf(spec, world_extra=extra, sensors_extra=sensors,
                            timestep_s=profile.physics_dt_s)
        if config.workpiece is not None:
            mu = profile.contact.friction_coefficient
            pair = (f'  <contact><pair geom1="{TOOL_TIP_GEOM}" geom2="{WORKPIECE_GEOM}" '
                    f'condim="3" friction="{mu!r} {mu!r} 0.0 0.0 0.0" solref="-1 -1" '
                    'solreffriction="-1 -1"/></contact>\n')
            xml = xml.replace('</mujoco>', pair + '</mujoco>')
        model = mujoco.MjModel.from_xml_string(xml)
    else:
        model = _compile_urdf_arm(arm, config, profile)
    model.opt.impratio = IMPRATIO
    # Semi-implicit Euler: joint damping (the friction slope, see simulator) is implicit,
    # actuator forces are explicit, so the drive torque applied is exactly actuator_force.
    model.opt.integrator = mujoco.mjtIntegrator.mjINT_EULER
    model.opt.cone = mujoco.mjtCone.mjCONE_ELLIPTIC
    contact = None
    if config.workpiece is not None:
        contact = _set_contact(model, arm, profile)
    return SimWorld(model, spec, config, contact, arm)


def _compile_urdf_arm(arm: SimArm, config: WorldConfig, profile: SimProfile) -> mujoco.MjModel:
    """Compile a URDF arm's world (:mod:`sim_bridge.urdf_world`) with the workpiece."""
    from sim_bridge.urdf_world import add_workpiece, urdf_robot_spec
    robot = urdf_robot_spec(arm, timestep_s=profile.physics_dt_s, visuals=config.visuals)
    if config.workpiece is not None:
        add_workpiece(robot, config.workpiece.mjcf(), tool_tip=TOOL_TIP_GEOM,
                      workpiece=WORKPIECE_GEOM, sensor=CONTACT_SENSOR,
                      friction_coefficient=profile.contact.friction_coefficient)
    return robot.compile()


def _set_contact(model: mujoco.MjModel, arm: SimArm,
                 profile: SimProfile) -> ContactParameters:
    """Write the direct solref/solimp of the tool/workpiece pair (module docstring)."""
    site = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, TOOL_SITE)
    # A0 of the contact is that of the body carrying the tip geom (for the RB03A1-like arm
    # also the tool0 site's body; a URDF arm keeps the tip frame as a welded body of its own).
    tip = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, TOOL_TIP_GEOM)
    body = int(model.geom_bodyid[tip])
    inverse_weight = float(model.body_invweight0[body, 0])
    data = mujoco.MjData(model)
    data.qpos[:arm.n] = arm.reference_q_rad
    data.qpos[arm.n:] = arm.extra_hold_q
    mujoco.mj_forward(model, data)
    jp = np.zeros((3, model.nv))
    mujoco.mj_jacSite(model, data, jp, None, site)
    mass = np.zeros((model.nv, model.nv))
    mujoco.mj_fullM(model, data, mass)
    a_zz = float(jp[2] @ np.linalg.solve(mass, jp[2]))
    m_eff = 1.0 / a_zz
    k = profile.contact.normal_stiffness_n_m
    c = 2.0 * profile.contact.damping_ratio * math.sqrt(k * m_eff)
    d = CONTACT_IMPEDANCE
    k_s = k * (1.0 - d) * inverse_weight
    b_s = c * (1.0 - d) * inverse_weight
    solimp = (d, d, 0.001, 0.5, 2.0)
    model.pair_solref[0] = (-k_s, -b_s)
    model.pair_solimp[0] = solimp
    # Friction rows: aref = -B v_t with B = -solreffriction[1] / dmax.
    model.pair_solreffriction[0] = (-1.0, -FRICTION_STICK_RATE_1_S * d)
    return ContactParameters(k, c, m_eff, inverse_weight, (-k_s, -b_s), solimp)


_FREE_WORLD: SimWorld | None = None


def tool_down_pose(x_m: float, y_m: float, z_m: float,
                   q_seed: ArrayLike | None = None) -> Array:
    """Joint configuration with ``tool0`` at ``(x, y, z)`` (base_link) pointing straight down.

    ``tool0`` Z = -base Z, X = base X (:data:`TOOL_DOWN_ROTATION`), solved on the true
    kinematics (a cached free-space world). At (0.40, 0.0, 0.25) m the solution from the
    default seed is :data:`REFERENCE_TOOL_DOWN_Q` = (0, 0.40569, 0.03288, 0, 1.13223, 0) rad.

    Args:
        x_m: X of the ``tool0`` origin.
        y_m: Y of the ``tool0`` origin.
        z_m: Z of the ``tool0`` origin.
        q_seed: IK seed (default :data:`REFERENCE_TOOL_DOWN_Q`).

    Returns:
        Joint positions (6,), rad.

    Raises:
        IKError: When the solve does not converge inside the joint limits.
    """
    global _FREE_WORLD
    if _FREE_WORLD is None:
        _FREE_WORLD = build_world(WorldConfig(None), SimProfile.load('ideal'))
    return _FREE_WORLD.tool_down_pose(x_m, y_m, z_m, q_seed)
