"""Friction from constant-velocity sweeps (friction_sweeps, friction_fit)."""

from dataclasses import replace

from identification_fakes import FakeRobot
import numpy as np
import pytest

from dobhsmic.core.dynamics import RobotDynamics
from dobhsmic.core.identification.errors import IdentificationError
from dobhsmic.core.identification.execution import run_trajectory
from dobhsmic.core.identification.friction_fit import (
    FrictionPoint,
    fit_friction_law,
    level_points,
)
from dobhsmic.core.identification.friction_law import FrictionLaw
from dobhsmic.core.identification.friction_sweeps import SweepSettings, plan_joint_sweep
from dobhsmic.core.identification.limits import MotionLimits, check_trajectory

DT = 1e-3
Q0 = np.array([0.0, 0.4, 0.33, 0.0, 1.13, 0.0])
TRUE = FrictionLaw(np.array([1.2, 1.5, 0.8, 0.25, 0.2, 0.12]),
                   1.5 * np.array([1.2, 1.5, 0.8, 0.25, 0.2, 0.12]), np.full(6, 0.01),
                   np.array([2.0, 2.0, 1.2, 0.3, 0.25, 0.15]), 1e-3)
SPEEDS = (0.002, 0.004, 0.007, 0.01, 0.015, 0.025, 0.05, 0.1)


def _points(law, speeds, noise, seed=0):
    rng = np.random.default_rng(seed)
    return [FrictionPoint(1, v, float(law.joint_torque(1, v)) + rng.normal(scale=noise),
                          noise, 0.0, 1000) for v in speeds]


def test_stribeck_parameters_are_recovered_from_points():
    fit = fit_friction_law(_points(TRUE, SPEEDS, 0.004), 1e-3)
    assert fit.law == 'stribeck' and fit.p_value < 1e-6
    for name, true, tol in (('coulomb_nm', 1.5, 0.03), ('static_nm', 2.25, 0.03),
                            ('stribeck_velocity_rad_s', 0.01, 0.001),
                            ('viscous_nm_s_rad', 2.0, 0.3)):
        value = getattr(fit, name)
        assert abs(value - true) < tol, name
        assert abs(value - true) < 4 * fit.std[name] + 1e-9, name
    assert fit.rms_residual_nm < 0.01 < fit.eq2_rms_residual_nm


def test_eq2_data_keep_eq2():
    law = FrictionLaw.eq2(TRUE.viscous_nm_s_rad, TRUE.coulomb_nm)
    fit = fit_friction_law(_points(law, SPEEDS, 0.004, seed=3), 1e-3)
    assert fit.law == 'eq2' and fit.static_nm == fit.coulomb_nm
    assert fit.coulomb_nm == pytest.approx(1.5, abs=0.01)
    assert fit.viscous_nm_s_rad == pytest.approx(2.0, abs=0.3)


def test_too_few_levels_are_refused():
    with pytest.raises(IdentificationError, match='two or more steady speed levels'):
        fit_friction_law(_points(TRUE, SPEEDS[:1], 0.01), 1e-3)
    unsteady = [replace(p, steady=k % 4 == 0)
                for k, p in enumerate(_points(TRUE, SPEEDS, 0.01))]
    # Two steady levels: eq. 2 only (no residual to test a Stribeck term against).
    assert fit_friction_law(unsteady, 1e-3).law == 'eq2'
    with pytest.raises(IdentificationError, match='got 1 of joints'):
        fit_friction_law(unsteady[:4], 1e-3)


def test_sweep_difference_cancels_gravity_and_ripple():
    """Effort = G(q) + f(v) + ripple(q) + noise: the level points are f(v) alone."""
    dyn = RobotDynamics.from_urdf('description/rb03a1_like_nominal_paper_like.urdf')
    rng = np.random.default_rng(0)
    w = 6 * 80.9656

    def effort(q, dq, t):
        tau = TRUE.torque(dq) + dyn.gravity(q)
        tau[1] += 0.4 * np.sin(w * q[1] + 1.0) + rng.normal(scale=0.4)
        return tau

    settings = SweepSettings(speeds_rad_s=SPEEDS, min_steady_s=1.0, max_steady_s=1.5,
                             target_distance_rad=0.02)
    limits = MotionLimits()
    plan = plan_joint_sweep(Q0, 1, settings, limits.speed(dyn), limits.accel(6), DT)
    check_trajectory(dyn, plan, limits)
    rec = run_trajectory(FakeRobot(dyn.joint_names, Q0, effort), plan, dyn, limits)
    points = level_points(rec, plan, settings.settle_s)
    assert [p.joint for p in points] == [1] * len(SPEEDS)
    for p, v in zip(points, SPEEDS):
        assert p.speed_rad_s == pytest.approx(v, rel=1e-3)
        assert abs(p.friction_nm - TRUE.joint_torque(1, v)) < 4 * p.std_nm + 0.003
    fit = fit_friction_law(points, 1e-3)
    assert fit.law == 'stribeck'
    assert fit.static_nm == pytest.approx(2.25, abs=0.05)


class _Chattering(FakeRobot):
    """At 6-8 mrad/s the joint chatters (alternating velocity, friction averaging out)."""

    def command(self, q_command_rad):
        sample = super().command(q_command_rad)
        if 0.006 < abs(self.dq[1]) < 0.008:
            flip = 0.02 * (-1) ** len(self.commands)
            dq = sample.dq_rad_s.copy()
            dq[1] += flip
            tau = sample.tau_nm.copy()
            tau[1] = 0.1 * flip
            return type(sample)(sample.t_s, sample.q_rad, dq, tau)
        return sample


def test_a_chattering_level_is_marked_unsteady_and_left_out():
    dyn = RobotDynamics.from_urdf('description/rb03a1_like_nominal_paper_like.urdf')
    settings = SweepSettings(speeds_rad_s=SPEEDS, min_steady_s=1.0, max_steady_s=1.0,
                             target_distance_rad=0.02)
    limits = MotionLimits()
    plan = plan_joint_sweep(Q0, 1, settings, limits.speed(dyn), limits.accel(6), DT)
    robot = _Chattering(dyn.joint_names, Q0, lambda q, dq, t: TRUE.torque(dq))
    points = level_points(run_trajectory(robot, plan, dyn, limits), plan, settings.settle_s)
    assert [p.steady for p in points] == [v != 0.007 for v in SPEEDS]
    fit = fit_friction_law(points, 1e-3)
    assert len(fit.points) == len(SPEEDS) and fit.law == 'stribeck'
    assert fit.static_nm == pytest.approx(2.25, abs=0.02)
