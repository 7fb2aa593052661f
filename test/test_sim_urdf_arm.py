"""sim_bridge.urdf_world / arm / urdf_nominal: the simulator built from any arm's URDF."""

import mujoco
import numpy as np
import pytest

from dobhsmic.core.description import COM_SHIFT_DIRECTIONS
from dobhsmic.core.errors import ConfigError
from sim_bridge.arm import load_sim_arm
from sim_bridge.profile import SimProfile
from sim_bridge.simulator import SimulatedRobot
from sim_bridge.urdf_nominal import nominal_robot_model, nominal_urdf, true_robot_model
from sim_bridge.world import PlanarWorkpiece, WorldConfig, build_world

URDF_ARMS = ('ur5', 'panda')


@pytest.mark.parametrize('arm', URDF_ARMS)
def test_mujoco_world_equals_the_pinocchio_model(arm: str) -> None:
    """M(q), G(q) and the tool pose of the compiled world match Pinocchio's true model."""
    world = build_world(WorldConfig(None, arm=arm), SimProfile.load('ideal'))
    dyn = true_robot_model(world.arm).dynamics()
    m, d = world.model, mujoco.MjData(world.model)
    rng = np.random.default_rng(3)
    n = world.n
    for _ in range(4):
        q = rng.uniform(0.8 * world.lower_rad, 0.8 * world.upper_rad)
        d.qpos[:] = world.hold_qpos(q)
        d.qvel[:] = 0.0
        mujoco.mj_forward(m, d)
        mass = np.zeros((m.nv, m.nv))
        mujoco.mj_fullM(m, d, mass)
        np.testing.assert_allclose(mass[:n, :n], dyn.mass_matrix(q), atol=1e-12)
        np.testing.assert_allclose(d.qfrc_bias[:n], dyn.gravity(q), atol=1e-11)
        np.testing.assert_allclose(world.tool_pose(q), dyn.frame_pose(q), atol=1e-12)


@pytest.mark.parametrize('arm', URDF_ARMS)
def test_contact_is_20_kn_per_m_in_the_arms_reach(arm: str) -> None:
    sim_arm = load_sim_arm(arm)
    dx, dy, dz = sim_arm.cell_offset_m             # exp3's cell moved into the arm's reach
    x, y = 0.30 + dx, -0.05 + dy
    config = WorldConfig(PlanarWorkpiece(surface_height_m=0.25 + dz,
                                         centre_xy_m=(0.40 + dx, dy)), arm=arm)
    profile = SimProfile.load('ideal')
    world = build_world(config, profile)
    q0 = world.contact_pose(x, y, 0.002)
    sim = SimulatedRobot(world, profile, seed=0, q_initial=q0)
    signals = sim.settle(800)
    assert signals.in_contact
    # 2 mm below the surface at 20 kN/m: 40 N, less the servo's small static error.
    assert signals.contact_wrench_tool0[2] == pytest.approx(-40.0, abs=0.5)
    np.testing.assert_allclose(signals.ft_wrench_sensor_compensated[2],
                               signals.contact_wrench_tool0[2], atol=0.05)
    assert np.abs(signals.dq_true).max() < 1e-3
    assert signals.q_rad.shape == (sim_arm.n,)


def test_panda_fingers_are_simulated_and_held() -> None:
    profile = SimProfile.load('paper_like')
    world = build_world(WorldConfig(None, arm='panda'), profile)
    sim = SimulatedRobot(world, profile, seed=0, q_initial=world.arm.reference_q_rad)
    assert sim.extra_joint_names == ('panda_finger_joint1', 'panda_finger_joint2')
    q = world.arm.reference_q_rad.copy()
    for k in range(300):
        q[0] = world.arm.reference_q_rad[0] + 0.2 * np.sin(k * 0.01)
        sim.step(q)
    np.testing.assert_allclose(sim.extra_joint_positions(), [0.0, 0.0], atol=1e-4)
    assert sim.signals().tau_nm.shape == (7,)


def test_profile_numbers_scale_with_the_effort_limit() -> None:
    paper = SimProfile.load('paper_like')
    rb03 = load_sim_arm('rb03a1_like')
    assert rb03.scale_profile(paper) is paper
    panda = load_sim_arm('panda')
    scaled = panda.scale_profile(paper)
    rb03_effort = rb03.effort_limit_nm
    for j, ref in enumerate(panda.reference_joint):
        k = panda.effort_limit_nm[j] / rb03_effort[ref]
        assert scaled.friction.coulomb_nm[j] == pytest.approx(paper.friction.coulomb_nm[ref] * k)
        assert scaled.signals.torque_noise_std_nm[j] == pytest.approx(
            paper.signals.torque_noise_std_nm[ref] * k)
        assert scaled.nominal_model.link_mass_scale[j] == paper.nominal_model.link_mass_scale[ref]
    assert scaled.ft_sensor == paper.ft_sensor and scaled.contact == paper.contact
    assert panda.scale_profile(scaled) is scaled           # idempotent
    with pytest.raises(ConfigError, match="already scaled to 'panda'"):
        load_sim_arm('ur5').scale_profile(scaled)


def test_nominal_urdf_applies_the_profiles_perturbation() -> None:
    arm = load_sim_arm('ur5')
    nominal = arm.scale_profile(SimProfile.load('paper_like')).nominal_model
    true_model = true_robot_model(arm).model
    nom_model = nominal_robot_model(arm, nominal).model
    for j in range(1, true_model.njoints - 1):     # the last body carries the tool as well
        true_i, nom_i = true_model.inertias[j], nom_model.inertias[j]
        assert nom_i.mass == pytest.approx(true_i.mass * nominal.link_mass_scale[j - 1])
        direction = np.array(COM_SHIFT_DIRECTIONS[j - 1]) / np.sqrt(3.0)
        np.testing.assert_allclose(nom_i.lever - true_i.lever, nominal.com_shift_m * direction,
                                   atol=1e-12)
    text = nominal_urdf(arm, nominal)
    assert text.count('<link name="ft_sensor">') == 1
    # Last body: wrist 3 (scaled) plus the tool, whose nominal mass is the profile's 0.42 kg.
    mount = arm.config.tool_mount
    assert mount is not None and mount.mass_kg == pytest.approx(0.45)
    wrist = true_model.inertias[6].mass - mount.mass_kg
    assert nom_model.inertias[6].mass == pytest.approx(
        wrist * nominal.link_mass_scale[5] + nominal.tool_mass_kg, rel=1e-12)
    assert nominal.tool_mass_kg == pytest.approx(0.42)


def test_a_scenario_on_another_arm_is_placed_in_its_reach() -> None:
    """``arm: ur5`` moves exp3's cell by the arm's cell_offset_m; RB03A1 stays as written."""
    from sim_bridge.scene import initial_world, load_scene, scene_profile

    scene = load_scene('exp3')
    assert scene.arm == 'rb03a1_like'
    for arm, expected_xyz in (('rb03a1_like', (0.30, -0.05, 0.25 - 0.0015)),
                              ('ur5', (0.30, 0.25, 0.10 - 0.0015))):
        profile = scene_profile(scene.profile, scene.workpiece, arm)
        assert profile.arm == ('' if arm == 'rb03a1_like' else arm)
        config, q0 = initial_world(scene.workpiece, scene.start, profile, arm)
        world = build_world(config, profile)
        np.testing.assert_allclose(world.tool_pose(q0)[:3, 3], expected_xyz, atol=1e-9)
        assert config.workpiece.surface_height_m == pytest.approx(expected_xyz[2] + 0.0015)
