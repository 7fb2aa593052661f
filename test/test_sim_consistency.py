"""The bridge's signals mean what DESIGN.md says (``ideal`` profile).

* The effort is the torque the drive applied: a momentum observer on the TRUE model with the
  TRUE friction sees (almost) no disturbance in free space.
* The compensated F/T reading, mapped by eq. 12, is the exact contact wrench in tool0.
"""

from __future__ import annotations

import numpy as np
import pytest

from dobhsmic.core.dynamics import RobotDynamics
from dobhsmic.core.friction import FrictionModel
from dobhsmic.core.observer import MomentumObserver, ObserverConfig
from dobhsmic.core.wrench import eq12_matrix
from sim_bridge.profile import SimProfile
from sim_bridge.simulator import SimulatedRobot
from sim_bridge.world import CurvedWorkpiece, PlanarWorkpiece, WorldConfig


def _min_jerk(x: float) -> float:
    return 10 * x ** 3 - 15 * x ** 4 + 6 * x ** 5



def _ideal_free_space_observer() -> tuple[SimulatedRobot, np.ndarray, MomentumObserver]:
    """`ideal` arm in free space at a tool-down pose and an observer on the TRUE model.

    Observer gains 20 1/s on every joint, friction = the profile's true friction; the
    observer is reset on the first signals.
    """
    profile = SimProfile.load('ideal')
    sim = SimulatedRobot(WorldConfig(None), profile, seed=0, q_initial=np.zeros(6))
    q0 = sim.world.tool_down_pose(0.40, 0.0, 0.30)
    sim.reset(q0)
    dyn = RobotDynamics.from_urdf('description/rb03a1_like.urdf')
    fr = profile.friction
    friction = FrictionModel(np.array(fr.viscous_nm_s_rad), np.array(fr.coulomb_nm),
                             fr.sign_velocity_rad_s)
    obs = MomentumObserver(dyn, ObserverConfig(gains_per_s=np.full(6, 20.0), dt_s=0.001,
                                               friction=friction))
    s = sim.signals()
    obs.reset(s.q_rad, s.dq_rad_s, s.tau_nm)
    return sim, q0, obs

def test_observer_on_true_model_stays_small_in_free_space() -> None:
    """|r| < 1e-2 N m over a 5 s motion of all six joints (peak speeds ~0.2-0.5 rad/s).

    The motion is out and back with rest-to-rest minimum-jerk profiles. (A velocity reversal
    at high acceleration, as in a sine, makes *any* 1 kHz observer mis-sample the steep
    smooth-sign friction for a cycle or two: that limits the observer, not the bridge.)
    Observer gains 20 1/s on every joint: faster, hence stricter, than the paper's set.
    """
    sim, q0, obs = _ideal_free_space_observer()
    delta = np.array([0.4, -0.3, 0.35, 0.5, -0.4, 0.6])
    r_max = np.zeros(6)
    speed_max = np.zeros(6)
    for k in range(1, 5001):
        t = k * 1e-3
        x = _min_jerk(t / 2.5) if t < 2.5 else 1.0 - _min_jerk((t - 2.5) / 2.5)
        s = sim.step(q0 + delta * x)
        r_max = np.maximum(r_max, np.abs(obs.update(s.q_rad, s.dq_rad_s, s.tau_nm).r_nm))
        speed_max = np.maximum(speed_max, np.abs(s.dq_true))
    assert np.all(speed_max > 0.2)                 # the motion is real
    assert r_max.max() < 1e-2, r_max


def test_observer_detects_a_wrong_effort() -> None:
    """Control: the same check fails if the effort were the drive torque minus friction."""
    sim, q0, obs = _ideal_free_space_observer()
    r_max = 0.0
    for k in range(1, 1001):
        s = sim.step(q0 + 0.3 * _min_jerk(k / 1000.0))
        wrong = s.tau_nm - obs.config.friction.torque(s.dq_true)
        r_max = max(r_max, float(np.abs(obs.update(s.q_rad, s.dq_rad_s, wrong).r_nm).max()))
    assert r_max > 0.5


@pytest.mark.parametrize('workpiece', [PlanarWorkpiece(surface_height_m=0.25),
                                       CurvedWorkpiece(apex_height_m=0.25, radius_m=1.0)])
def test_eq12_of_compensated_sensor_equals_exact_contact_wrench(
        workpiece: PlanarWorkpiece | CurvedWorkpiece) -> None:
    """Static contact in ``ideal``: eq. 12 (compensated F/T) = contact wrench in tool0."""
    sim = SimulatedRobot(WorldConfig(workpiece), SimProfile.load('ideal'), seed=0,
                         q_initial=np.zeros(6))
    for x_m, depth_m in ((0.40, 0.002), (0.45, 0.001)):
        sim.reset(sim.world.contact_pose(x_m, 0.02, depth_m))
        s = sim.settle(1000)
        exact = s.contact_wrench_tool0
        assert exact[2] < -15.0
        mapped = eq12_matrix() @ s.ft_wrench_sensor_compensated
        np.testing.assert_allclose(mapped, exact, atol=1e-3)
        # Without the shaft-weight compensation it would be off by ~1.5 N.
        raw_mapped = eq12_matrix() @ s.ft_wrench_sensor
        assert abs(raw_mapped[2] - exact[2]) > 1.0
