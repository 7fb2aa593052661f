"""RobotDynamics against MuJoCo and finite differences; friction models."""

from __future__ import annotations

from pathlib import Path

import mujoco
import numpy as np
from numpy.testing import assert_allclose, assert_array_equal
import pinocchio as pin
import pytest

from dobhsmic.core.dynamics import RobotDynamics
from dobhsmic.core.errors import ConfigError, InputError, ModelError
from dobhsmic.core.friction import FrictionModel, smooth_sign, stribeck_friction
from dobhsmic.core.urdf_drives import read_transmissions

ROOT = Path(__file__).resolve().parents[1]
URDF = ROOT / 'description' / 'rb03a1_like.urdf'
MJCF = ROOT / 'description' / 'rb03a1_like.xml'


@pytest.fixture(scope='module')
def dyn() -> RobotDynamics:
    return RobotDynamics.from_urdf(URDF)


def random_q(dyn: RobotDynamics, rng: np.random.Generator, margin: float = 0.1) -> np.ndarray:
    return rng.uniform(dyn.lower_rad + margin, dyn.upper_rad - margin)


def test_armature_from_transmissions(dyn: RobotDynamics) -> None:
    ratio, motor = read_transmissions(URDF, dyn.joint_names)
    assert_allclose(ratio, [81.075, 80.9656, 72.4678, 51.0363, 40.5047, 39.7193], rtol=0)
    assert_allclose(dyn.armature_kg_m2, motor * ratio**2, rtol=1e-15)
    bare = RobotDynamics(pin.buildModelFromUrdf(str(URDF)))        # no armature written
    q = np.array([0.1, 0.4, -0.6, 0.2, 0.9, 0.1])
    assert_allclose(dyn.mass_matrix(q) - bare.mass_matrix(q), np.diag(dyn.armature_kg_m2),
                    atol=1e-12)
    mj = mujoco.MjModel.from_xml_path(str(MJCF))
    assert_allclose(dyn.armature_kg_m2, mj.dof_armature, rtol=1e-12)
    assert np.all(dyn.armature_kg_m2 > 1e-3)


def test_mass_matrix_and_gravity_match_mujoco(dyn: RobotDynamics) -> None:
    mj = mujoco.MjModel.from_xml_path(str(MJCF))
    data = mujoco.MjData(mj)
    assert mj.nv == 6
    rng = np.random.default_rng(42)
    full = np.zeros((6, 6))
    for _ in range(20):
        q = random_q(dyn, rng, margin=0.0)
        data.qpos[:] = q
        data.qvel[:] = 0.0
        mujoco.mj_forward(mj, data)
        mujoco.mj_fullM(mj, data, full)
        assert_allclose(dyn.mass_matrix(q), full, rtol=0, atol=1e-9)
        # qfrc_bias at zero velocity is the gravity torque.
        assert_allclose(dyn.gravity(q), data.qfrc_bias, rtol=0, atol=1e-9)
        # Armature matters at the 1e-9 level: without it the check must fail.
        assert np.abs(np.diag(full) - np.diag(dyn.mass_matrix(q))
                      + dyn.armature_kg_m2).max() > 1e-3


def test_tool_pose_matches_mujoco_site(dyn: RobotDynamics) -> None:
    mj = mujoco.MjModel.from_xml_path(str(MJCF))
    data = mujoco.MjData(mj)
    rng = np.random.default_rng(3)
    for _ in range(5):
        q = random_q(dyn, rng)
        data.qpos[:] = q
        mujoco.mj_kinematics(mj, data)
        for site in ('tool0', 'ft_sensor'):
            sid = mujoco.mj_name2id(mj, mujoco.mjtObj.mjOBJ_SITE, site)
            pose = dyn.frame_pose(q, site)
            assert_allclose(pose[:3, 3], data.site_xpos[sid], atol=1e-12)
            assert_allclose(pose[:3, :3], data.site_xmat[sid].reshape(3, 3), atol=1e-12)


def test_mdot_minus_2c_skew_and_mdot_equals_c_plus_ct(dyn: RobotDynamics) -> None:
    rng = np.random.default_rng(7)
    h = 1e-6
    for _ in range(10):
        q0 = random_q(dyn, rng)
        dq0 = rng.uniform(-2.0, 2.0, 6)
        ddq0 = rng.uniform(-5.0, 5.0, 6)

        def q_of(t: float, q0: np.ndarray = q0, dq0: np.ndarray = dq0,
                 ddq0: np.ndarray = ddq0) -> np.ndarray:
            return q0 + dq0 * t + 0.5 * ddq0 * t * t
        m_dot = (dyn.mass_matrix(q_of(h)) - dyn.mass_matrix(q_of(-h))) / (2 * h)
        c_r = dyn.coriolis_matrix(q0, dq0)
        skew = m_dot - 2.0 * c_r
        assert np.abs(m_dot).max() > 1e-2              # the check is not vacuous
        assert_allclose(skew + skew.T, np.zeros((6, 6)), atol=1e-7)
        assert_allclose(m_dot, c_r + c_r.T, atol=1e-7)
        a = rng.normal(size=6)
        assert abs(a @ skew @ a) < 1e-7


def test_jacobian_matches_finite_differences_of_pose(dyn: RobotDynamics) -> None:
    rng = np.random.default_rng(11)
    h = 1e-6
    for _ in range(8):
        q = random_q(dyn, rng)
        pose = pin.SE3(dyn.frame_pose(q))
        fd = np.zeros((6, 6))
        for i in range(6):
            e = np.zeros(6)
            e[i] = h
            plus = pose.actInv(pin.SE3(dyn.frame_pose(q + e)))
            minus = pose.actInv(pin.SE3(dyn.frame_pose(q - e)))
            fd[:, i] = (pin.log6(plus).vector - pin.log6(minus).vector) / (2 * h)
        assert_allclose(dyn.jacobian(q), fd, atol=1e-8)
        # LOCAL: the linear part is the tool0 origin velocity in tool0 axes.
        dp = (dyn.frame_pose(q + 1e-6 * np.eye(6)[0])[:3, 3]
              - dyn.frame_pose(q - 1e-6 * np.eye(6)[0])[:3, 3]) / 2e-6
        assert_allclose(dyn.jacobian(q)[:3, 0], pose.rotation.T @ dp, atol=1e-8)


def test_jacobian_dot_matches_finite_differences(dyn: RobotDynamics) -> None:
    rng = np.random.default_rng(13)
    h = 1e-6
    for _ in range(8):
        q = random_q(dyn, rng)
        dq = rng.uniform(-2.0, 2.0, 6)
        fd = (dyn.jacobian(q + h * dq) - dyn.jacobian(q - h * dq)) / (2 * h)
        assert np.abs(fd).max() > 1e-2
        assert_allclose(dyn.jacobian_dot(q, dq), fd, atol=1e-7)


def test_terms_pass_matches_individual_methods(dyn: RobotDynamics) -> None:
    rng = np.random.default_rng(17)
    for _ in range(5):
        q = random_q(dyn, rng)
        dq = rng.uniform(-1.0, 1.0, 6)
        t = dyn.terms(q, dq)
        assert_allclose(t.M, dyn.mass_matrix(q), atol=1e-14)
        assert_allclose(t.C_r, dyn.coriolis_matrix(q, dq), atol=1e-14)
        assert_allclose(t.G, dyn.gravity(q), atol=1e-14)
        assert_allclose(t.J, dyn.jacobian(q), atol=1e-14)
        assert t.J_dot is not None
        assert_allclose(t.J_dot, dyn.jacobian_dot(q, dq), atol=1e-14)
        assert_allclose(t.pose, dyn.frame_pose(q), atol=1e-14)


def test_eq6_consistency(dyn: RobotDynamics) -> None:
    rng = np.random.default_rng(19)
    checked = 0
    while checked < 10:
        q = random_q(dyn, rng)
        dq = rng.uniform(-1.5, 1.5, 6)
        cart = dyn.cartesian(q, dq)
        if cart.sigma_min < 0.05:
            continue
        checked += 1
        assert cart.damping_applied == 0.0
        ddq = rng.uniform(-5.0, 5.0, 6)
        xd = cart.J @ dq
        xdd = cart.J @ ddq + cart.J_dot @ dq
        lhs = cart.M_x @ xdd + cart.C_x @ xd
        rhs = np.linalg.solve(cart.J.T, cart.M @ ddq + cart.C_r @ dq)
        assert_allclose(lhs, rhs, rtol=1e-9, atol=1e-9)
        assert_allclose(cart.G_x, np.linalg.solve(cart.J.T, dyn.gravity(q)), atol=1e-9)
        assert_allclose(cart.J_inv @ cart.J, np.eye(6), atol=1e-10)
        s = np.linalg.svd(cart.J, compute_uv=False)
        assert cart.condition_number == pytest.approx(s[0] / s[-1], rel=1e-8)
        # Cartesian analogue of eq. 3: xd^T (M_x_dot - 2 C_x) xd = 0 along the motion.
        h = 1e-6
        m_x_dot = (dyn.cartesian(q + h * dq, dq).M_x - dyn.cartesian(q - h * dq, dq).M_x) / (2 * h)
        scale = max(1.0, float(abs(xd @ m_x_dot @ xd)))
        assert abs(float(xd @ (m_x_dot - 2.0 * cart.C_x) @ xd)) < 1e-5 * scale


def test_damped_inverse_near_singularity(dyn: RobotDynamics) -> None:
    q = np.array([0.0, 0.3, -0.6, 0.0, 0.0, 0.0])          # wrist singular: q5 = 0
    cart = dyn.cartesian(q, np.zeros(6), damping=1e-4)
    assert cart.sigma_min < 1e-6            # resolution of sqrt(eig(J J^T)) is ~1e-8
    assert cart.condition_number > 1e6
    assert cart.damping_applied == pytest.approx(1e-4, rel=1e-6)
    assert np.all(np.isfinite(cart.J_inv)) and np.abs(cart.J_inv).max() < 1e3
    with pytest.raises(ModelError):
        dyn.cartesian(q, np.zeros(6), damping=0.0)
    # Just below the threshold the damping is partial, above it the inverse is exact.
    thr = dyn.singular_value_threshold
    for q5 in (0.002, 0.5):
        qq = q.copy()
        qq[4] = q5
        jac = dyn.jacobian(qq)
        s_min = float(np.linalg.svd(jac, compute_uv=False)[-1])
        inv_t = dyn.invert_jacobian(jac, 1e-4).J_inv_T
        lam_sq = 0.0 if s_min >= thr else 1e-4 * (1 - (s_min / thr) ** 2)
        expected = np.linalg.solve(jac @ jac.T + lam_sq * np.eye(6), jac)
        assert_allclose(inv_t, expected, rtol=1e-8, atol=1e-10)
        assert (lam_sq > 0.0) == (q5 < 0.1)


def test_friction_wrench_helper(dyn: RobotDynamics) -> None:
    friction = FrictionModel([2.0, 2.0, 1.2, 0.3, 0.25, 0.15], [1.2, 1.5, 0.8, 0.25, 0.2, 0.12])
    q = np.array([0.1, 0.3, -0.6, 0.2, 0.8, 0.1])
    dq = np.array([0.1, -0.2, 0.05, 0.3, -0.1, 0.0])
    expected = np.linalg.solve(dyn.jacobian(q).T, friction.torque(dq))
    assert_allclose(dyn.friction_wrench(q, dq, friction), expected, atol=1e-10)
    assert_allclose(dyn.cartesian(q, dq, friction=friction).F_f, expected, atol=1e-10)
    assert_allclose(dyn.cartesian(q, dq).wrench_from_joint_torque(friction.torque(dq)),
                    expected, atol=1e-10)


@pytest.mark.filterwarnings('ignore:overflow:RuntimeWarning')
def test_input_validation(dyn: RobotDynamics) -> None:
    good = np.zeros(6)
    with pytest.raises(InputError, match='expected shape'):
        dyn.mass_matrix(np.zeros(5))
    with pytest.raises(InputError, match='finite'):
        dyn.gravity(np.array([0, 0, np.nan, 0, 0, 0.0]))
    with pytest.raises(InputError, match='finite'):
        dyn.coriolis_matrix(good, np.array([0, 0, 0, np.inf, 0, 0.0]))
    with pytest.raises(InputError, match='finite'):
        dyn.cartesian(good, np.array([1e200, 0, 0, 0, -np.inf, 0.0]))
    with pytest.raises(InputError, match='expected 6 numbers'):
        dyn.jacobian('abc')
    with pytest.raises(InputError, match='frame'):
        dyn.frame_pose(good, 'no_such_frame')
    with pytest.raises(InputError, match='damping'):
        dyn.cartesian(good, good, damping=-1.0)
    # A large but finite value is accepted (the fast finiteness check falls back).
    dyn.frame_pose(np.array([1e200, 0, 0, 0, 0, 0.0]))
    assert_allclose(dyn.mass_matrix([0, 0, 0, 0, 0, 0]), dyn.mass_matrix(good))


def test_model_errors() -> None:
    with pytest.raises(ModelError, match='tool frame'):
        RobotDynamics.from_urdf(URDF, tool_frame='nowhere')
    with pytest.raises(ModelError, match='joints'):
        RobotDynamics.from_urdf(URDF, joint_names=('a', 'b'))


def test_stribeck_equals_friction_model_with_unit_peak() -> None:
    rng = np.random.default_rng(5)
    coulomb = np.array([1.2, 1.5, 0.8, 0.25, 0.2, 0.12])
    viscous = np.array([2.0, 2.0, 1.2, 0.3, 0.25, 0.15])
    model = FrictionModel(viscous, coulomb, sign_velocity_rad_s=2e-3)
    for _ in range(50):
        dq = rng.normal(scale=rng.choice([1e-4, 1e-2, 1.0]), size=6)
        assert_array_equal(stribeck_friction(dq, coulomb, viscous, 1.0, 0.01, 2e-3),
                           model.torque(dq))
    # With a peak the static level is higher near zero speed and equal far from it.
    v = np.full(6, 0.005)
    assert np.all(stribeck_friction(v, coulomb, viscous, 1.5, 0.01, 1e-4) > model.torque(v))
    v = np.full(6, 1.0)
    assert_allclose(stribeck_friction(v, coulomb, viscous, 1.5, 0.01, 2e-3), model.torque(v),
                    rtol=1e-12)


def test_friction_model_values_and_validation() -> None:
    model = FrictionModel([1.0] * 6, [0.5] * 6, sign_velocity_rad_s=1e-3)
    dq = np.array([1.0, -1.0, 0.0, 1e-3, -1e-3, 0.01])
    expected = dq + 0.5 * np.tanh(dq / 1e-3)
    assert_allclose(model.torque(dq), expected, rtol=1e-15)
    assert model.torque(np.zeros(6)).tolist() == [0.0] * 6
    assert_allclose(smooth_sign(np.array([-1.0, 0.0, 1.0]), 1e-3), [-1.0, 0.0, 1.0], atol=1e-12)
    # Continuity near zero: a 1e-5 rad/s change moves the estimate by ~f2 * 1e-5 / scale.
    assert abs(model.torque(np.full(6, 1e-5))[0] - model.torque(np.full(6, -1e-5))[0]) < 0.011
    with pytest.raises(ConfigError, match='coulomb_nm'):
        FrictionModel([1.0] * 6, [-0.5] * 6)
    with pytest.raises(ConfigError, match='viscous_nm_s_rad'):
        FrictionModel([1.0] * 5, [0.5] * 6)
    with pytest.raises(ConfigError, match='sign_velocity_rad_s'):
        FrictionModel([1.0] * 6, [0.5] * 6, sign_velocity_rad_s=0.0)
    with pytest.raises(ConfigError, match='friction.viscous: expected one of viscous_nm_s_rad'):
        FrictionModel.from_mapping({'viscous': [1.0] * 6})
    with pytest.raises(InputError):
        smooth_sign(1.0, -1.0)


def test_results_do_not_depend_on_the_call_order(dyn: RobotDynamics) -> None:
    """Every method computes from its own inputs: interleaving other calls changes no bit."""
    from dobhsmic.core.ik import IKSolver

    rng = np.random.default_rng(23)
    q1, q2 = random_q(dyn, rng), random_q(dyn, rng)
    dq1, dq2 = rng.uniform(-1.0, 1.0, 6), rng.uniform(-1.0, 1.0, 6)
    alone = dyn.cartesian(q1, dq1)
    fresh = RobotDynamics.from_urdf(URDF)
    ik = IKSolver(fresh)                     # its own workspace on the same model
    fresh.terms(q2, dq2)
    fresh.frame_pose(q2, 'ft_sensor')
    fresh.jacobian_dot(q2, dq2)
    ik.solve(fresh.frame_pose(q2), q1)
    fresh.inverse_dynamics(q2, dq2, dq1)
    after = fresh.cartesian(q1, dq1)
    for name in ('pose', 'J', 'J_dot', 'M', 'C_r', 'G', 'M_x', 'C_x', 'J_inv', 'G_x'):
        assert_array_equal(getattr(after, name), getattr(alone, name), err_msg=name)


def test_frame_poses_and_tool_kinematics_agree_with_frame_pose(dyn: RobotDynamics) -> None:
    rng = np.random.default_rng(29)
    kin = dyn.tool_kinematics()
    for _ in range(5):
        q = random_q(dyn, rng)
        tool, sensor = dyn.frame_poses(q, (None, 'ft_sensor'))
        assert_array_equal(tool, dyn.frame_pose(q))
        assert_array_equal(sensor, dyn.frame_pose(q, 'ft_sensor'))
        kin.update(q, q.tolist())
        assert kin.q_list == q.tolist()
        assert_allclose(kin.placement.homogeneous, tool, atol=1e-15)
        assert_allclose(kin.jacobian(), dyn.jacobian(q), atol=1e-15)
        assert_allclose(kin.jacobian_at(q), dyn.jacobian(q), atol=1e-15)
        assert kin.q_list is None            # jacobian_at leaves the workspace unknown


def test_inverse_dynamics_is_the_equation_of_motion(dyn: RobotDynamics) -> None:
    rng = np.random.default_rng(31)
    q, dq, ddq = random_q(dyn, rng), rng.uniform(-1, 1, 6), rng.uniform(-3, 3, 6)
    t = dyn.terms(q, dq, kinematics=False)
    assert t.J_dot is None and t.pose is None
    assert_allclose(dyn.inverse_dynamics(q, dq, ddq), t.M @ ddq + t.C_r @ dq + t.G,
                    rtol=1e-10, atol=1e-10)
