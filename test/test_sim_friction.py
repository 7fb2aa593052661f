"""True joint friction in the simulator: measured torque minus rigid-body dynamics."""

from __future__ import annotations

import numpy as np
import pytest

from dobhsmic.core.dynamics import RobotDynamics
from dobhsmic.core.friction import stribeck_friction
from sim_bridge.profile import SimProfile
from sim_bridge.simulator import SimulatedRobot
from sim_bridge.world import WorldConfig

Setup = tuple[SimulatedRobot, RobotDynamics, np.ndarray]


@pytest.fixture(scope='module')
def setup() -> Setup:
    profile = SimProfile.load('paper_like')
    sim = SimulatedRobot(WorldConfig(None), profile, seed=11, q_initial=np.zeros(6))
    q0 = sim.world.tool_down_pose(0.40, 0.0, 0.35)
    dyn = RobotDynamics.from_urdf('description/rb03a1_like.urdf')   # TRUE model, armature
    return sim, dyn, q0


def _mean_friction(sim: SimulatedRobot, dyn: RobotDynamics, q0: np.ndarray, joint: int,
                   speed_rad_s: float, duration_s: float, remove_ripple: bool = False) -> float:
    """Ramp one joint at constant speed; mean of tau_measured - (M qdd + C qd + G).

    With ``remove_ripple`` the known ripple ``a sin(6 N q + phi)`` is subtracted (at very low
    speed it does not average out within the window).
    """
    sim.reset(q0)
    sim.settle(100)
    n_settle = 300
    n = n_settle + int(duration_s * 1000)
    residuals = []
    prev_dq = sim.signals().dq_true
    direction = np.zeros(6)
    direction[joint] = speed_rad_s * 1e-3
    for k in range(1, n + 1):
        s = sim.step(q0 + direction * k)
        qdd = (s.dq_true - prev_dq) / 1e-3
        prev_dq = s.dq_true
        if k > n_settle:
            model = dyn.inverse_dynamics(s.q_true, s.dq_true, qdd)
            tau = s.tau_nm[joint]
            if remove_ripple:
                tau -= sim.signal_model.ripple(s.q_true.tolist())[joint]
            residuals.append(tau - model[joint])
    return float(np.mean(residuals))


@pytest.mark.parametrize('joint', range(6))
def test_friction_matches_profile_at_constant_speed(setup: Setup, joint: int) -> None:
    """Mean (effort - rigid-body dynamics) equals the configured friction within 5 %."""
    sim, dyn, q0 = setup
    fr = sim.profile.friction
    for speed in (0.05, -0.2):
        measured = _mean_friction(sim, dyn, q0, joint, speed, 0.6)
        truth = stribeck_friction(np.array([speed]), fr.coulomb_nm[joint],
                                  fr.viscous_nm_s_rad[joint], fr.stribeck_peak_ratio,
                                  fr.stribeck_velocity_rad_s, fr.sign_velocity_rad_s)[0]
        np.testing.assert_allclose(measured, truth, rtol=0.05)


@pytest.mark.parametrize('joint', [0, 1])
def test_stribeck_rise_below_vs(setup: Setup, joint: int) -> None:
    """Below v_s the friction rises towards the static peak 1.5 f_c (paper_like)."""
    sim, dyn, q0 = setup
    fr = sim.profile.friction
    f_c = fr.coulomb_nm[joint]
    slow = _mean_friction(sim, dyn, q0, joint, 0.003, 1.0, remove_ripple=True)   # 0.3 v_s
    fast = _mean_friction(sim, dyn, q0, joint, 0.03, 0.6, remove_ripple=True)    # 3 v_s
    viscous = fr.viscous_nm_s_rad[joint]
    # Coulomb level without the viscous part: ~1.46 f_c at 0.3 v_s, ~1.0 f_c at 3 v_s.
    assert slow - viscous * 0.003 > 1.3 * f_c
    assert fast - viscous * 0.03 < 1.1 * f_c
    truth = stribeck_friction(np.array([0.003]), f_c, viscous, fr.stribeck_peak_ratio,
                              fr.stribeck_velocity_rad_s, fr.sign_velocity_rad_s)[0]
    np.testing.assert_allclose(slow, truth, rtol=0.05)


def test_simulator_friction_is_the_core_function(setup: Setup) -> None:
    """The simulator's fast friction equals dobhsmic.core.friction.stribeck_friction."""
    sim, _, _ = setup
    rng = np.random.default_rng(0)
    for _ in range(20):
        dq = rng.normal(0.0, 0.02, 6) * rng.choice([0.1, 1.0, 10.0])
        tau, slope = sim.friction(dq)
        np.testing.assert_allclose(tau, sim.true_friction(dq), rtol=1e-12, atol=1e-12)
        eps = 1e-8
        numeric = (sim.true_friction(dq + eps) - sim.true_friction(dq - eps)) / (2 * eps)
        np.testing.assert_allclose(slope, np.maximum(numeric, 0.0), rtol=1e-4, atol=1e-3)
