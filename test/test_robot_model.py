"""dobhsmic.core.robot_model: URDF text or file + arm YAML -> the arm's Pinocchio model."""

from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from dobhsmic.core.arm_config import ArmConfig
from dobhsmic.core.dynamics import RobotDynamics
from dobhsmic.core.errors import ConfigError, ModelError
from dobhsmic.core.friction import FrictionModel
from dobhsmic.core.observer import naive_wrench
from dobhsmic.core.paths import share_file
from dobhsmic.core.robot_model import build_robot_model, load_robot_model
from dobhsmic.core.urdf_source import load_urdf_text

UR5_JOINTS = ('shoulder_pan_joint', 'shoulder_lift_joint', 'elbow_joint', 'wrist_1_joint',
              'wrist_2_joint', 'wrist_3_joint')
RB03_NOMINAL = 'description/rb03a1_like_nominal_paper_like.urdf'


def test_ur5_from_the_pip_package_with_drive_data_from_the_arm_yaml() -> None:
    model = load_robot_model('ur5')
    assert model.joint_names == UR5_JOINTS
    np.testing.assert_array_equal(model.effort_limit_nm, [150, 150, 150, 28, 28, 28])  # URDF
    np.testing.assert_array_equal(model.reduction_ratio, [101.0] * 6)                  # YAML
    np.testing.assert_allclose(model.model.armature,
                               model.motor_inertia_kg_m2 * 101.0 ** 2, rtol=1e-15)
    assert model.tool_frame == 'probe_tip' and model.model.existFrame('ft_sensor')
    dyn = model.dynamics()
    q = np.array([0.4, -1.7, 2.2, -2.0, -1.57, -1.2])
    # The armature is on the diagonal of M: the model without it differs by exactly that.
    bare = pin.Model(model.model)
    bare.armature[:] = 0.0
    np.testing.assert_allclose(dyn.mass_matrix(q) - pin.crba(bare, bare.createData(), q),
                               np.diag(model.model.armature), atol=1e-12)


def test_robot_description_string_equals_the_file() -> None:
    arm = ArmConfig.load('ur5')
    text = load_urdf_text(str(arm.urdf))
    from_text = build_robot_model(text, arm).dynamics()
    from_file = build_robot_model(str(arm.urdf), arm).dynamics()
    q = np.linspace(-1.0, 1.0, 6)
    np.testing.assert_array_equal(from_text.mass_matrix(q), from_file.mass_matrix(q))
    np.testing.assert_array_equal(from_text.frame_pose(q), from_file.frame_pose(q))


def test_transmission_form_gives_the_same_model_as_from_urdf() -> None:
    model = build_robot_model(RB03_NOMINAL, tool_frame='tool0')
    reference = RobotDynamics.from_urdf(RB03_NOMINAL)
    np.testing.assert_array_equal(model.reduction_ratio, reference.reduction_ratio)
    np.testing.assert_array_equal(model.model.armature, reference.armature_kg_m2)
    q = np.array([0.1, 0.4, 0.0, 0.2, 1.1, -0.3])
    dq = np.array([0.2, -0.1, 0.3, 0.0, 0.1, 0.5])
    dyn = model.dynamics()
    np.testing.assert_allclose(dyn.mass_matrix(q), reference.mass_matrix(q), atol=1e-14)
    np.testing.assert_allclose(dyn.coriolis_matrix(q, dq), reference.coriolis_matrix(q, dq),
                               atol=1e-14)
    np.testing.assert_allclose(dyn.frame_pose(q), reference.frame_pose(q), atol=1e-14)


def test_panda_fingers_are_locked_and_joint_order_is_the_urdf_tree() -> None:
    arm = ArmConfig.load('panda')
    shuffled = list(reversed(arm.joint_names))
    model = build_robot_model(str(arm.urdf), arm, joint_names=shuffled)
    assert model.joint_names == arm.joint_names and model.n == 7
    assert model.model.nq == 7
    assert set(model.locked_joints) == {'panda_finger_joint1', 'panda_finger_joint2'}
    # Drive overrides follow the joints they were written for, whatever the order.
    np.testing.assert_array_equal(model.effort_limit_nm, [87] * 4 + [12] * 3)


def test_base_frame_rebases_poses_and_gravity() -> None:
    """Re-rooting at a tilted base: poses are relative to it, torques do not change."""
    tilt = '<origin xyz="0.1 0.2 0.3" rpy="0.3 -0.2 0.5"/>'
    text = load_urdf_text(RB03_NOMINAL)
    text = text.replace('<link name="base_link">',
                        '<link name="world"/><link name="mount"/>'
                        f'<joint name="world_mount" type="fixed"><parent link="world"/>'
                        f'<child link="mount"/>{tilt}</joint>'
                        '<joint name="mount_base" type="fixed"><parent link="mount"/>'
                        '<child link="base_link"/></joint><link name="base_link">', 1)
    in_world = build_robot_model(text, base_frame='world').dynamics()
    in_mount = build_robot_model(text, base_frame='mount').dynamics()
    q = np.array([0.3, 0.2, -0.4, 0.5, 0.9, 0.1])
    world_mount = in_world.frame_pose(q, 'mount')
    np.testing.assert_allclose(in_mount.frame_pose(q), np.linalg.inv(world_mount)
                               @ in_world.frame_pose(q), atol=1e-12)
    np.testing.assert_allclose(in_mount.gravity(q), in_world.gravity(q), atol=1e-10)
    np.testing.assert_allclose(in_mount.frame_pose(q, 'mount'), np.eye(4), atol=1e-12)
    with pytest.raises(ModelError, match='fixed to the URDF root'):
        build_robot_model(text, base_frame='link_2')


def test_static_wrench_is_recovered_on_the_ur5() -> None:
    """At rest with effort G(q) - J^T F the naive estimate returns F exactly."""
    dyn = load_robot_model('ur5').dynamics()
    q = np.array([0.41, -1.73, 2.21, -2.05, -1.57, -1.16])
    wrench = np.array([1.0, -2.0, -30.0, 0.1, 0.2, -0.05])
    tau = dyn.gravity(q) - dyn.jacobian(q).T @ wrench
    estimate = naive_wrench(dyn, q, np.zeros(6), tau, FrictionModel())
    np.testing.assert_allclose(estimate, wrench, atol=1e-9)


def test_errors_name_what_is_wrong() -> None:
    arm = ArmConfig.load('ur5')
    with pytest.raises(ModelError, match=r"missing \['elbow'\]"):
        build_robot_model(str(arm.urdf), arm, joint_names=['shoulder_pan_joint', 'elbow'])
    with pytest.raises(ModelError, match='tool_frame'):
        build_robot_model(str(arm.urdf), arm, tool_frame='no_such_frame')
    no_effort = load_urdf_text(RB03_NOMINAL).replace('effort="180.0"', 'effort="0"')
    with pytest.raises(ModelError, match='effort_limit_nm'):
        build_robot_model(no_effort)
    with pytest.raises(ConfigError, match='package://no-such-package'):
        build_robot_model('package://no-such-package/robot.urdf')
    with pytest.raises(ConfigError, match='drives.reduction_ratio'):
        ArmConfig.from_mapping({'name': 'x', 'model': {'joints': ['a', 'b'],
                                                       'drives': {'reduction_ratio': [1.0]}}})


def test_every_shipped_arm_yaml_builds() -> None:
    for path in sorted(Path(share_file('config/arms/ur5.yaml')).parent.glob('*.yaml')):
        model = load_robot_model(str(path))
        assert model.n in (6, 7)
        assert np.all(model.effort_limit_nm > 0.0)
