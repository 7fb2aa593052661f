"""Running planned motions on a JointRobot (dobhsmic.core.identification.execution)."""

from identification_fakes import FakeRobot
import numpy as np
import pytest

from dobhsmic.core.dynamics import RobotDynamics
from dobhsmic.core.identification.errors import PlanningError, ProcedureAbortedError
from dobhsmic.core.identification.execution import SafetySettings, run_trajectory
from dobhsmic.core.identification.limits import MotionLimits
from dobhsmic.core.identification.robot_interface import JointRobot
from dobhsmic.core.identification.trajectory import quintic_move

DT = 1e-3
Q0 = np.array([0.0, 0.4, 0.3, 0.0, 1.1, 0.0])


@pytest.fixture(scope='module')
def dyn():
    return RobotDynamics.from_urdf('description/rb03a1_like_nominal_paper_like.urdf')


def _plan():
    return quintic_move(Q0, Q0 + np.array([0.3, 0.0, 0.0, 0.0, 0.0, 0.0]), 1.0,
                        DT).with_label('probe')


def test_a_complete_run_records_every_cycle(dyn):
    robot = FakeRobot(dyn.joint_names, Q0)
    assert isinstance(robot, JointRobot)
    plan = _plan()
    rec = run_trajectory(robot, plan, dyn, MotionLimits())
    assert rec.completed and rec.size == plan.samples
    np.testing.assert_array_equal(rec.arrays()['q_command_rad'], plan.q_rad)
    np.testing.assert_array_equal(rec.plan_index[:rec.size], np.arange(plan.samples))


def test_an_effort_fault_stops_safely_and_keeps_the_data(dyn):
    limit = 0.95 * dyn.effort_limit_nm[0]
    # The effort of joint 1 exceeds its limit once the joint passed 0.1 rad.
    robot = FakeRobot(dyn.joint_names, Q0,
                      effort=lambda q, dq, t: np.where(np.arange(6) == 0,
                                                       (q[0] > 0.1) * 2 * limit, 0.0))
    plan = _plan()
    limits = MotionLimits(accel_rad_s2=5.0)
    with pytest.raises(ProcedureAbortedError, match='joint_1 effort') as info:
        run_trajectory(robot, plan, dyn, limits, SafetySettings(stop_hold_s=0.2))
    rec = info.value.recording
    assert not rec.completed and 'effort' in rec.stop_reason
    planned = rec.plan_index[:rec.size] >= 0
    stop = ~planned
    # Every planned cycle up to the fault is kept; the stop decelerates and then holds.
    assert planned.sum() >= 2 and stop.sum() >= 200
    cmd = rec.arrays()['q_command_rad'][:, 0]
    v = np.diff(cmd) / DT
    assert np.all(np.abs(np.diff(v[planned.sum():])) <= 5.0 * DT + 1e-9)
    assert v[-1] == 0.0 and cmd[-1] < Q0[0] + 0.3


def test_a_robot_away_from_the_start_is_refused_before_moving(dyn):
    robot = FakeRobot(dyn.joint_names, Q0 + 0.05)
    with pytest.raises(PlanningError, match='expected the robot at the start'):
        run_trajectory(robot, _plan(), dyn, MotionLimits())
    assert robot.commands == []


def test_a_tracking_error_stops_the_run(dyn):
    class Stuck(FakeRobot):
        def command(self, q_command_rad):
            self.commands.append(np.array(q_command_rad))
            self.t += DT
            return self.read()

    robot = Stuck(dyn.joint_names, Q0)
    with pytest.raises(ProcedureAbortedError, match='joint_1 tracking error'):
        run_trajectory(robot, _plan(), dyn, MotionLimits(),
                       SafetySettings(tracking_tolerance_rad=0.01))
