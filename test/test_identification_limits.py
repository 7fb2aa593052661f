"""Plan checks of the identification motions (dobhsmic.core.identification.limits)."""

import numpy as np
import pytest

from dobhsmic.core.dynamics import RobotDynamics
from dobhsmic.core.errors import ConfigError
from dobhsmic.core.identification.errors import PlanningError
from dobhsmic.core.identification.limits import MotionLimits, WorkspaceBox, check_trajectory
from dobhsmic.core.identification.trajectory import quintic_move

DT = 1e-3
Q0 = np.array([0.0, 0.4057, 0.3329, 0.0, 1.1322, 0.0])


@pytest.fixture(scope='module')
def dyn():
    return RobotDynamics.from_urdf('description/rb03a1_like_nominal_paper_like.urdf')


def _move(dq, duration=2.0):
    return quintic_move(Q0, Q0 + np.asarray(dq), duration, DT).with_label('probe')


def test_a_move_inside_every_limit_passes(dyn):
    check_trajectory(dyn, _move([0.2, 0.1, -0.1, 0.3, 0.2, 0.5]), MotionLimits(
        workspace=WorkspaceBox((-1.0, -1.0, 0.1), (1.0, 1.0, 1.5))))


def test_joint_range_is_refused_with_joint_value_and_time(dyn):
    high = dyn.upper_rad[1] - Q0[1]
    with pytest.raises(PlanningError, match=r'probe: joint_2 position: expected \[.*\] rad '
                       r'\(joint range minus 0.05 rad\), got .* at t = .* s; the motion is '
                       'refused'):
        check_trajectory(dyn, _move([0, high - 0.01, 0, 0, 0, 0], 10.0), MotionLimits())


def test_speed_and_acceleration_are_refused(dyn):
    limits = MotionLimits(speed_fraction=0.05)
    speed = limits.speed(dyn)[3]
    with pytest.raises(PlanningError, match='joint_4 speed'):
        check_trajectory(dyn, _move([0, 0, 0, 2.0 * speed, 0, 0], 1.0), limits)
    with pytest.raises(PlanningError, match='joint_1 acceleration'):
        check_trajectory(dyn, _move([0.5, 0, 0, 0, 0, 0], 0.5), MotionLimits(accel_rad_s2=1.0))


def test_workspace_box_is_refused(dyn):
    z0 = dyn.frame_pose(Q0)[2, 3]
    box = WorkspaceBox((-1.0, -1.0, z0 - 0.01), (1.0, 1.0, 1.5))
    with pytest.raises(PlanningError, match="frame 'tool0' z position"):
        check_trajectory(dyn, _move([0, 0.1, 0, 0, 0, 0]), MotionLimits(workspace=box))


def test_predicted_torque_is_refused(dyn):
    # A fast joint-2 move needs more than 5 % of the effort limit.
    with pytest.raises(PlanningError, match='joint_2 predicted torque'):
        check_trajectory(dyn, _move([0, 0.3, 0, 0, 0, 0], 1.0),
                         MotionLimits(effort_fraction=0.05))


def test_invalid_limits_are_config_errors():
    with pytest.raises(ConfigError, match='speed_fraction'):
        MotionLimits(speed_fraction=1.5)
    with pytest.raises(ConfigError, match='lower_m < upper_m'):
        WorkspaceBox((0.0, 0.0, 1.0), (1.0, 1.0, 0.5))
