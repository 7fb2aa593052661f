"""The identification procedure on the simulated arm recovers the simulator's truth.

A short procedure (seven speed levels per joint, one excitation period; about 190 s of
simulated time) on ``paper_like``, seed 0, through the in-process adapter. Stated
tolerances (the full procedure of the report is tighter):

* friction, joints 1-5: f_c and f_s within 3 %, v_s within 10 %, f_v within 15 % of the
  profile; eq. 2 + Stribeck selected. Joint 6: the simulated joint-6 drive falls into a
  2 ms limit cycle at most speeds below about 0.02 rad/s (its effective friction there is
  not the profile's); those levels are detected as unsteady and left out, and the steady
  levels' friction is checked against the profile (4 standard errors + 5 mN m);
* ripple: order 6 on every joint, amplitude within 10 % + 3 mN m, phase within 0.1 rad;
* inertial: the identified gravity within 0.05 N m of the truth near the base
  configuration (the nominal model is 0.2-0.35 N m off).
"""

import numpy as np
import pytest

from dobhsmic.core.dynamics import RobotDynamics
from dobhsmic.core.identification.errors import PlanningError, ProcedureAbortedError
from dobhsmic.core.identification.excitation import ExcitationSettings
from dobhsmic.core.identification.execution import SafetySettings
from dobhsmic.core.identification.friction_fit import level_points
from dobhsmic.core.identification.friction_sweeps import SweepSettings
from dobhsmic.core.identification.limits import MotionLimits, WorkspaceBox
from dobhsmic.core.identification.model_file import IdentifiedModel
from dobhsmic.core.identification.procedure import identify, run_identification
from dobhsmic.core.identification.settings import IdentificationSettings
from sim_bridge.profile import SimProfile
from sim_bridge.world import REFERENCE_TOOL_DOWN_Q
from sim_experiments.identification_robot import free_space_robot
from sim_experiments.identification_truth import true_dynamics, true_friction, true_ripple

Q0 = np.array(REFERENCE_TOOL_DOWN_Q) + np.array([0.0, 0.0, 0.3, 0.0, 0.0, 0.0])
LIMITS = MotionLimits(workspace=WorkspaceBox((-1.0, -1.0, 0.1), (1.0, 1.0, 1.5)))
SHORT = IdentificationSettings(
    limits=LIMITS,
    sweep=SweepSettings(speeds_rad_s=(0.002, 0.005, 0.01, 0.02, 0.035, 0.06, 0.12),
                        min_steady_s=1.0, max_steady_s=1.0),
    excitation=ExcitationSettings(periods=1, ramp_s=2.0, candidates=10))
NOMINAL = 'description/rb03a1_like_nominal_paper_like.urdf'


@pytest.fixture(scope='module')
def result(tmp_path_factory):
    profile = SimProfile.load('paper_like')
    nominal = RobotDynamics.from_urdf(NOMINAL)
    robot = free_space_robot(profile, 0, Q0)
    run = run_identification(robot, nominal, SHORT)
    model = identify(nominal, run, SHORT)
    path = model.save(tmp_path_factory.mktemp('ident') / 'identified.yaml')
    return profile, nominal, robot, run, IdentifiedModel.load(path)


def test_friction_law_is_recovered(result):
    profile, _, _, _, model = result
    truth = true_friction(profile)
    law = model.friction
    for j in range(5):
        assert model.friction_laws[j] == 'stribeck'
        assert law.coulomb_nm[j] == pytest.approx(truth.coulomb_nm[j], rel=0.03)
        assert law.static_nm[j] == pytest.approx(truth.static_nm[j], rel=0.03)
        assert law.stribeck_velocity_rad_s[j] == pytest.approx(0.01, rel=0.10)
        assert law.viscous_nm_s_rad[j] == pytest.approx(truth.viscous_nm_s_rad[j], rel=0.15)


def test_joint_6_steady_levels_match_the_truth_and_unsteady_ones_are_left_out(result):
    profile, _, _, run, _ = result
    truth = true_friction(profile)
    (traj, rec), = run.pairs('friction_sweep_6')
    points = level_points(rec, traj, SHORT.sweep.settle_s)
    steady = {round(p.speed_rad_s, 3): p.steady for p in points}
    assert steady[0.005] is False and steady[0.01] is False
    assert steady[0.035] and steady[0.06] and steady[0.12]
    for p in points:
        if p.steady:
            err = abs(p.friction_nm - truth.joint_torque(5, p.speed_rad_s))
            assert err < 4 * p.std_nm + 0.005


def test_ripple_is_recovered(result):
    _, _, robot, _, model = result
    truth = true_ripple(robot.sim)
    assert model.ripple_order == (6,) * 6
    np.testing.assert_allclose(model.ripple.cycles_per_rad, truth.cycles_per_rad, rtol=1e-12)
    amp, amp_true = model.ripple.amplitude_nm, truth.amplitude_nm
    assert np.all(np.abs(amp - amp_true) < 0.1 * amp_true + 0.003)
    phase = np.arctan2(model.ripple.cos_nm, model.ripple.sin_nm)
    phase_true = np.arctan2(truth.cos_nm, truth.sin_nm)
    assert np.all(np.abs(np.angle(np.exp(1j * (phase - phase_true)))) < 0.1)


def test_inertial_parameters_correct_the_gravity(result):
    _, nominal, _, _, model = result
    ident = model.dynamics(nominal)
    truth = true_dynamics()
    rng = np.random.default_rng(1)
    q = Q0 + rng.uniform(-0.4, 0.4, (200, 6))
    err_id = max(np.abs(ident.gravity(x) - truth.gravity(x)).max() for x in q)
    err_nom = max(np.abs(nominal.gravity(x) - truth.gravity(x)).max() for x in q)
    assert err_id < 0.05 and err_nom > 0.2
    assert model.info['inertial_residual_std_nm'][1] < 0.1


def test_inertial_parameters_lower_the_inverse_dynamics_error(result):
    """Random states near the base configuration (|dq| <= 0.5 rad/s, |ddq| <= 2 rad/s^2).

    The identified model's joint torques are within 0.15 N m of the truth (measured 0.10;
    the nominal model is 0.26 N m off). Not claimed: the wrist's inertia (joints 4-6, whose
    diagonal of M stays 28-43 % off with the short excitation: their inertial torques are
    a few mN m, below the effort noise).
    """
    _, nominal, _, _, model = result
    ident = model.dynamics(nominal)
    truth = true_dynamics()
    rng = np.random.default_rng(1)
    q = Q0 + rng.uniform(-0.4, 0.4, (200, 6))
    dq = rng.uniform(-0.5, 0.5, (200, 6))
    ddq = rng.uniform(-2.0, 2.0, (200, 6))

    def worst(dyn):
        return max(np.abs(dyn.inverse_dynamics(x, v, a) - truth.inverse_dynamics(x, v, a)).max()
                   for x, v, a in zip(q, dq, ddq))

    assert worst(ident) < 0.15 and worst(nominal) > 0.2


def test_a_plan_outside_the_workspace_is_refused_before_moving():
    robot = free_space_robot('paper_like', 0, Q0, settle_cycles=10)
    t0 = robot.sim.t_s
    z0 = RobotDynamics.from_urdf(NOMINAL).frame_pose(Q0)[2, 3]
    tight = SHORT.replace(limits=MotionLimits(
        workspace=WorkspaceBox((-1.0, -1.0, z0 - 0.02), (1.0, 1.0, 1.5))))
    with pytest.raises(PlanningError, match='workspace'):
        run_identification(robot, RobotDynamics.from_urdf(NOMINAL), tight)
    assert robot.sim.t_s == t0


def test_a_run_time_fault_stops_the_arm_and_keeps_the_recording():
    robot = free_space_robot('paper_like', 0, Q0, settle_cycles=10)
    strict = SHORT.replace(safety=SafetySettings(tracking_tolerance_rad=1e-7))
    with pytest.raises(ProcedureAbortedError, match='tracking error') as info:
        run_identification(robot, RobotDynamics.from_urdf(NOMINAL), strict)
    rec = info.value.recording
    assert rec.size > 0 and not rec.completed
    assert np.abs(robot.sim.signals().dq_true).max() < 1e-3
