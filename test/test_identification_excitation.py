"""Excitation trajectories (excitation) and the inertial fit on them (inertial_fit)."""

import numpy as np
import pytest

from dobhsmic.core.dynamics import RobotDynamics
from dobhsmic.core.identification.base_parameters import (
    base_parameters,
    full_parameters,
    with_full_parameters,
)
from dobhsmic.core.identification.errors import IdentificationError, PlanningError
from dobhsmic.core.identification.excitation import ExcitationSettings, plan_excitation
from dobhsmic.core.identification.friction_law import FrictionLaw
from dobhsmic.core.identification.inertial_fit import (
    InertialFitSettings,
    excitation_signals,
    fit_base_parameters,
)
from dobhsmic.core.identification.limits import MotionLimits, WorkspaceBox, check_trajectory
from dobhsmic.core.identification.ripple import RippleModel
from dobhsmic.core.identification.robot_interface import JointSample, Recording

DT = 1e-3
Q0 = np.array([0.0, 0.4057, 0.3329, 0.0, 1.1322, 0.0])
LIMITS = MotionLimits(workspace=WorkspaceBox((-1.0, -1.0, 0.1), (1.0, 1.0, 1.5)))
SETTINGS = ExcitationSettings(periods=1, ramp_s=2.0, candidates=8)
FRICTION = FrictionLaw(np.array([1.2, 1.5, 0.8, 0.25, 0.2, 0.12]),
                       1.5 * np.array([1.2, 1.5, 0.8, 0.25, 0.2, 0.12]), np.full(6, 0.01),
                       np.array([2.0, 2.0, 1.2, 0.3, 0.25, 0.15]), 1e-3)


@pytest.fixture(scope='module')
def setup():
    true = RobotDynamics.from_urdf('description/rb03a1_like.urdf')
    nominal = RobotDynamics.from_urdf('description/rb03a1_like_nominal_paper_like.urdf')
    base = base_parameters(nominal)
    plan, cond = plan_excitation(nominal, base, Q0, SETTINGS, LIMITS, DT)
    return true, nominal, base, plan, cond


def test_excitation_starts_and_ends_at_rest_within_limits(setup):
    _, nominal, _, plan, cond = setup
    assert 1.0 < cond < 200.0
    np.testing.assert_allclose(plan.q_rad[[0, -1]], np.tile(Q0, (2, 1)), atol=1e-12)
    assert np.abs(plan.dq_rad_s[[0, -1]]).max() < 1e-12
    check_trajectory(nominal, plan, LIMITS)
    v_fd = (plan.q_rad[2:] - plan.q_rad[:-2]) / (2 * DT)
    a_fd = (plan.dq_rad_s[2:] - plan.dq_rad_s[:-2]) / (2 * DT)
    assert np.abs(v_fd - plan.dq_rad_s[1:-1]).max() < 1e-5
    assert np.abs(a_fd - plan.ddq_rad_s2[1:-1]).max() < 1e-3
    # Every joint moves by a good part of its budget.
    assert np.all(np.abs(plan.q_rad - Q0).max(0) > 0.2)


def test_an_unreachable_workspace_is_refused(setup):
    _, nominal, base, _, _ = setup
    z0 = nominal.frame_pose(Q0)[2, 3]
    tight = MotionLimits(workspace=WorkspaceBox((-1.0, -1.0, z0 - 0.001), (1.0, 1.0, 1.5)))
    with pytest.raises(PlanningError, match='expected a candidate inside the workspace'):
        plan_excitation(nominal, base, Q0, SETTINGS, tight, DT)


def _recording(true, plan, noise_nm, seed):
    """The true robot tracking the plan exactly, its effort with friction, ripple, noise."""
    rng = np.random.default_rng(seed)
    ripple = RippleModel(6 * true.reduction_ratio, np.full(6, 0.05), np.full(6, -0.02))
    rec = Recording('excitation', true.joint_names, plan.samples)
    for k in range(plan.samples):
        q, dq, ddq = plan.q_rad[k], plan.dq_rad_s[k], plan.ddq_rad_s2[k]
        tau = (true.inverse_dynamics(q, dq, ddq) + FRICTION.torque(dq)
               + ripple.torque(q) + rng.normal(scale=noise_nm, size=6))
        rec.append(k, q, JointSample(k * DT, q, dq, tau))
    return rec, ripple


def test_base_parameters_are_recovered_from_the_true_robots_effort(setup):
    true, nominal, base, plan, _ = setup
    rec, ripple = _recording(true, plan, 0.3, 0)
    signals = excitation_signals(rec, InertialFitSettings(), FRICTION.torque, ripple.torque)
    fit = fit_base_parameters(nominal, base, [signals])
    truth = base.project(full_parameters(true))
    err = (fit.beta - truth) / fit.std
    # Noise only: the errors are standard-normal-like (a few sigma at worst).
    assert np.sqrt(np.mean(err ** 2)) < 3.0 and np.abs(err).max() < 8.0
    # The gravity of the identified parameters is close to the truth near the centre.
    theta = base.full_from_base(fit.beta, full_parameters(nominal),
                                np.maximum(np.abs(full_parameters(nominal)), 1e-3))
    ident = with_full_parameters(nominal, theta)
    rng = np.random.default_rng(5)
    worst = max(np.abs(ident.gravity(q) - true.gravity(q)).max()
                for q in Q0 + rng.uniform(-0.4, 0.4, (100, 6)))
    nominal_worst = max(np.abs(nominal.gravity(q) - true.gravity(q)).max()
                        for q in Q0 + rng.uniform(-0.4, 0.4, (100, 6)))
    assert worst < 0.03 < 0.2 < nominal_worst


def test_a_motionless_recording_cannot_identify(setup):
    true, nominal, base, _, _ = setup
    rec = Recording('still', true.joint_names, 4000)
    for k in range(4000):
        rec.append(k, Q0, JointSample(k * DT, Q0, np.zeros(6), true.gravity(Q0)))
    signals = excitation_signals(rec, InertialFitSettings(), FRICTION.torque,
                                 RippleModel.none(6).torque)
    with pytest.raises(IdentificationError, match='expected an excitation that moves every'):
        fit_base_parameters(nominal, base, [signals])
