"""Measurement models: noise levels, encoder quantization, ripple, seeding, determinism."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from sim_bridge.profile import SimProfile
from sim_bridge.simulator import SimulatedRobot
from sim_bridge.world import PlanarWorkpiece, WorldConfig


def _run(sim: SimulatedRobot, n: int) -> dict[str, np.ndarray]:
    q0 = sim.q_hold
    rows: dict[str, list[np.ndarray]] = {k: [] for k in (
        'q_rad', 'dq_rad_s', 'tau_nm', 'ft_wrench_sensor', 'q_true', 'dq_true',
        'tau_drive_nm', 'ft_wrench_sensor_true', 'ripple', 'contact_wrench_tool0')}
    for _ in range(n):
        s = sim.step(q0)
        for key in rows:
            if key == 'ripple':
                rows[key].append(np.array(sim.signal_model.ripple(s.q_true.tolist())))
            else:
                rows[key].append(getattr(s, key))
    return {k: np.array(v) for k, v in rows.items()}


Run = tuple[SimulatedRobot, dict[str, np.ndarray]]


@pytest.fixture(scope='module')
def paper_run() -> Run:
    world = WorldConfig(PlanarWorkpiece(surface_height_m=0.25))
    sim = SimulatedRobot(world, SimProfile.load('paper_like'), seed=5, q_initial=np.zeros(6))
    sim.reset(sim.world.contact_pose(0.40, 0.0, 0.0015))
    sim.settle(200)
    return sim, _run(sim, 5000)


def test_noise_levels_match_profile(paper_run: Run) -> None:
    """Std of torque, velocity and F/T noise (signal - noise-free truth) within 10 %."""
    sim, r = paper_run
    sig, ft = sim.profile.signals, sim.profile.ft_sensor
    torque_noise = r['tau_nm'] - r['tau_drive_nm'] - r['ripple']
    np.testing.assert_allclose(torque_noise.std(axis=0), sig.torque_noise_std_nm, rtol=0.10)
    np.testing.assert_allclose(np.abs(torque_noise.mean(axis=0)),
                               0.0, atol=0.1 * max(sig.torque_noise_std_nm))
    vel_noise = r['dq_rad_s'] - r['dq_true']
    np.testing.assert_allclose(vel_noise.std(axis=0), sig.velocity_noise_std_rad_s, rtol=0.10)
    ft_noise = r['ft_wrench_sensor'] - r['ft_wrench_sensor_true']
    np.testing.assert_allclose(ft_noise.std(axis=0),
                               ft.force_noise_std_n + ft.torque_noise_std_nm, rtol=0.10)
    # The noise is white: lag-1 autocorrelation near zero.
    x = torque_noise[:, 0] - torque_noise[:, 0].mean()
    assert abs(np.dot(x[1:], x[:-1]) / np.dot(x, x)) < 0.05
    assert r['contact_wrench_tool0'][:, 2].max() < -20.0     # in contact throughout


def test_encoder_quantization(paper_run: Run) -> None:
    """17 bits per motor revolution: resolution 2 pi / (2^17 N), nearest-grid rounding."""
    sim, r = paper_run
    ratio = np.array(sim.world.spec.reduction_ratio)
    res = 2.0 * math.pi / (2.0 ** 17 * ratio)
    np.testing.assert_allclose(sim.signal_model.encoder_resolution_rad, res, rtol=1e-12)
    steps = r['q_rad'] / res
    np.testing.assert_allclose(steps, np.rint(steps), atol=1e-6)
    assert np.all(np.abs(r['q_rad'] - r['q_true']) <= res / 2 + 1e-15)


def test_ripple_formula(paper_run: Run) -> None:
    """Ripple a*sin(6 N q + phi) with a from the profile and phi in [0, 2 pi)."""
    sim, _ = paper_run
    sm = sim.signal_model
    q = np.linspace(-0.5, 0.5, 6)
    ratio = np.array(sim.world.spec.reduction_ratio)
    expected = (np.array(sim.profile.signals.torque_ripple_amplitude_nm)
                * np.sin(6 * ratio * q + sm.ripple_phase_rad))
    np.testing.assert_allclose(sm.ripple(q.tolist()), expected, rtol=1e-12, atol=1e-15)
    assert np.all((sm.ripple_phase_rad >= 0.0) & (sm.ripple_phase_rad < 2 * math.pi))


def _sequence(profile: SimProfile, seed: int, n: int = 300) -> np.ndarray:
    world = WorldConfig(PlanarWorkpiece(surface_height_m=0.25))
    sim = SimulatedRobot(world, profile, seed=seed, q_initial=np.zeros(6))
    q0 = sim.world.contact_pose(0.40, 0.0, 0.001)
    sim.reset(q0)
    out = []
    for k in range(n):
        s = sim.step(q0 + 1e-5 * k)
        out.append(np.concatenate([s.q_rad, s.dq_rad_s, s.tau_nm, s.ft_wrench_sensor,
                                   s.contact_wrench_tool0]))
    return np.array(out)


def test_same_seed_bit_identical_other_seed_differs() -> None:
    profile = SimProfile.load('paper_like')
    a = _sequence(profile, 7)
    b = _sequence(profile, 7)
    c = _sequence(profile, 8)
    assert np.array_equal(a, b)
    diff = np.abs(a - c)
    # Velocity (cols 6-11), torque (12-17) and F/T (18-23) noise all differ.
    for cols in (slice(6, 12), slice(12, 18), slice(18, 24)):
        assert diff[:, cols].mean() > 1e-4


def test_reset_restarts_the_streams() -> None:
    profile = SimProfile.load('paper_like')
    sim = SimulatedRobot(WorldConfig(None), profile, seed=2, q_initial=np.zeros(6))
    q0 = sim.world.tool_down_pose(0.4, 0.0, 0.3)
    sim.reset(q0)
    first = [sim.step(q0).tau_nm for _ in range(50)]
    sim.reset(q0)
    second = [sim.step(q0).tau_nm for _ in range(50)]
    assert np.array_equal(np.array(first), np.array(second))


def test_streams_are_independent() -> None:
    """Changing one signal's noise leaves the other signals' draws unchanged."""
    profile = SimProfile.load('paper_like')
    louder = dataclasses.replace(profile, ft_sensor=dataclasses.replace(
        profile.ft_sensor, force_noise_std_n=(1.0, 1.0, 1.0)))
    a = _sequence(profile, 4, 100)
    b = _sequence(louder, 4, 100)
    assert np.array_equal(a[:, :18], b[:, :18])          # q, dq, tau untouched
    assert not np.array_equal(a[:, 18:21], b[:, 18:21])  # forces differ


def test_ideal_profile_is_noise_free() -> None:
    sim = SimulatedRobot(WorldConfig(None), SimProfile.load('ideal'), seed=0,
                         q_initial=np.zeros(6))
    sim.reset(sim.world.tool_down_pose(0.4, 0.0, 0.3))
    r = _run(sim, 50)
    assert np.array_equal(r['q_rad'], r['q_true'])
    assert np.array_equal(r['dq_rad_s'], r['dq_true'])
    assert np.array_equal(r['tau_nm'], r['tau_drive_nm'])
    assert np.array_equal(r['ft_wrench_sensor'], r['ft_wrench_sensor_true'])


def test_reseeding_noise_keeps_the_ripple_phase() -> None:
    """reset(seed, keep_ripple_phase=True): the motors' phases stay, the noise is seed's."""
    from sim_bridge.signals import SignalModel

    p = SimProfile.load('paper_like')
    ratio = np.array([100.0, 100.0, 100.0, 80.0, 80.0, 50.0])
    model = SignalModel(p.signals, p.ft_sensor, ratio, seed=1)
    fresh = SignalModel(p.signals, p.ft_sensor, ratio, seed=9)
    phase = model.ripple_phase_rad
    model.reset(9, keep_ripple_phase=True)
    np.testing.assert_array_equal(model.ripple_phase_rad, phase)
    assert not np.array_equal(fresh.ripple_phase_rad, phase)
    for name in ('noise_torque', 'noise_velocity', 'noise_ft'):
        np.testing.assert_array_equal(getattr(model, name), getattr(fresh, name))
