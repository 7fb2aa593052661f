"""Workpiece contact of the simulator: stiffness, friction coefficient, curved surface."""

from __future__ import annotations

import numpy as np
import pytest

from sim_bridge.profile import SimProfile
from sim_bridge.simulator import SimulatedRobot
from sim_bridge.world import CurvedWorkpiece, PlanarWorkpiece, WorldConfig

SURFACE_M = 0.25


@pytest.fixture(scope='module')
def planar_sim() -> SimulatedRobot:
    world = WorldConfig(PlanarWorkpiece(surface_height_m=SURFACE_M))
    return SimulatedRobot(world, SimProfile.load('paper_like'), seed=3, q_initial=np.zeros(6))


def _tip_lowest_z(sim: SimulatedRobot) -> float:
    """Lowest point of the tip sphere, from the same forward pass as the contact force."""
    g = sim.world.tool_tip_geom
    return float(sim.data.geom_xpos[g][2] - sim.model.geom_size[g][0])


def test_contact_stiffness_paper_like(planar_sim: SimulatedRobot) -> None:
    """Force over honest penetration: 20 kN/m +- 10 % at several depths (DESIGN.md section 7)."""
    sim = planar_sim
    k_nominal = sim.profile.contact.normal_stiffness_n_m
    for depth_m in (0.0005, 0.001, 0.002, 0.003):
        q0 = sim.world.contact_pose(0.40, 0.0, depth_m)
        sim.reset(q0)
        sim.settle(500)
        forces, pens = [], []
        for _ in range(100):
            s = sim.step(q0)
            assert s.in_contact
            forces.append(-s.contact_wrench_tool0[2])      # pressing: fz < 0 on the robot
            pens.append(SURFACE_M - _tip_lowest_z(sim))
        pen = float(np.mean(pens))
        force = float(np.mean(forces))
        assert pen > 0.5 * depth_m
        np.testing.assert_allclose(force / pen, k_nominal, rtol=0.10)
        # The force follows the penetration the drives hold (the integrators remove sag).
        np.testing.assert_allclose(pen, depth_m, rtol=0.05)


def test_contact_force_sign_and_frames(planar_sim: SimulatedRobot) -> None:
    """Pressing down gives fz < 0 in tool0 and in the compensated sensor reading."""
    sim = planar_sim
    sim.reset(sim.world.contact_pose(0.40, 0.0, 0.002))
    s = sim.settle(300)
    assert s.contact_wrench_tool0[2] < -30.0
    assert s.ft_wrench_sensor_compensated[2] < -30.0
    # Raw reading includes the shaft weight (pulls along +Z of the sensor = down).
    shaft_weight_n = sim.model.body_mass[sim.world.sensor_body] * 9.81
    np.testing.assert_allclose(s.ft_wrench_sensor_true[2] - s.contact_wrench_tool0[2],
                               shaft_weight_n, rtol=0.02)


def test_sliding_friction_coefficient() -> None:
    """While the tool slides along X, |F_t| / F_n equals mu = 0.15 (elliptic cone)."""
    profile = SimProfile.load('ideal')
    world = WorldConfig(PlanarWorkpiece(surface_height_m=SURFACE_M))
    sim = SimulatedRobot(world, profile, seed=0, q_initial=np.zeros(6))
    q_start = sim.world.contact_pose(0.38, 0.0, 0.0015)
    q_end = sim.world.contact_pose(0.42, 0.0, 0.0015, q_seed=q_start)
    sim.reset(q_start)
    sim.settle(300)
    n = 2000                                   # 40 mm in 2 s: 20 mm/s
    ratios = []
    for k in range(n):
        s = sim.step(q_start + (q_end - q_start) * (k + 1) / n)
        if k > 300:
            w = s.contact_wrench_tool0
            ratios.append(np.hypot(w[0], w[1]) / -w[2])
    np.testing.assert_allclose(np.mean(ratios), profile.contact.friction_coefficient,
                               rtol=0.05)
    # Friction opposes the motion: the tool moves +X, the force on the robot points -X.
    assert s.contact_wrench_tool0[0] < 0.0


def test_curved_workpiece_surface_and_contact() -> None:
    """The sphere-cap workpiece: z(x, y) is curved and the contact force follows it."""
    piece = CurvedWorkpiece(apex_height_m=SURFACE_M, apex_xy_m=(0.40, 0.0), radius_m=1.0)
    z_apex = piece.surface_height(0.40, 0.0)
    z_side = piece.surface_height(0.475, 0.0)
    assert z_apex == pytest.approx(SURFACE_M)
    np.testing.assert_allclose(z_apex - z_side, 0.075 ** 2 / 2.0, rtol=0.01)
    # Linear in X -> nonlinear in Z: the midpoint is above the chord.
    z_mid = piece.surface_height(0.4375, 0.0)
    assert z_mid > 0.5 * (z_apex + z_side) + 1e-4
    sim = SimulatedRobot(WorldConfig(piece), SimProfile.load('ideal'), seed=0,
                         q_initial=np.zeros(6))
    x_m = 0.45
    sim.reset(sim.world.contact_pose(x_m, 0.0, 0.001))
    s = sim.settle(500)
    normal = piece.surface_normal(x_m, 0.0)
    # Normal force ~ k * depth along the local normal (the tool is vertical, the surface
    # is tilted by 2.9 deg, so the depth along the normal is ~1 mm).
    pose = sim.world.tool_pose(s.q_true)
    force_base = pose[:3, :3] @ s.contact_wrench_tool0[:3]
    np.testing.assert_allclose(force_base @ normal, 20.0, rtol=0.10)


def test_tool_down_pose_helper() -> None:
    """The documented working pose: tool0 at (0.40, 0, 0.25) m, Z pointing down."""
    from sim_bridge.world import REFERENCE_TOOL_DOWN_Q, tool_down_pose
    q = tool_down_pose(0.40, 0.0, 0.25)
    np.testing.assert_allclose(q, REFERENCE_TOOL_DOWN_Q, atol=1e-9)
    sim = SimulatedRobot(WorldConfig(None), SimProfile.load('ideal'), seed=0, q_initial=q)
    pose = sim.world.tool_pose(q)
    np.testing.assert_allclose(pose[:3, 3], [0.40, 0.0, 0.25], atol=1e-9)
    np.testing.assert_allclose(pose[:3, 2], [0.0, 0.0, -1.0], atol=1e-9)
