"""Cascade servo drive: bandwidth, command delay, clamping; profile validation."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest

from dobhsmic.core.errors import ConfigError, InputError
from sim_bridge.profile import SimProfile
from sim_bridge.simulator import SimulatedRobot
from sim_bridge.world import WorldConfig

FREQS_HZ = (5.0, 10.0, 20.0, 25.0, 30.0, 40.0)


def _feedback_only_sim() -> tuple[SimulatedRobot, np.ndarray]:
    """Drive without feed-forward and without friction: the pure cascade feedback loop."""
    p = SimProfile.load('ideal')
    p = dataclasses.replace(
        p, servo=dataclasses.replace(p.servo, velocity_feedforward=False),
        friction=dataclasses.replace(p.friction, coulomb_nm=(0.0,) * 6,
                                     viscous_nm_s_rad=(0.0,) * 6))
    sim = SimulatedRobot(WorldConfig(None), p, seed=0, q_initial=np.zeros(6))
    q0 = sim.world.tool_down_pose(0.40, 0.0, 0.30)
    return sim, q0


def _theory_gain(f_hz: float, profile: SimProfile) -> float:
    """|q/q_c| of Kp w_v / (s^2 + w_v s + Kp w_v) (servo module docstring)."""
    kp = 2 * math.pi * profile.servo.position_bandwidth_hz
    wv = 2 * math.pi * profile.servo.velocity_bandwidth_hz
    w = 2 * math.pi * f_hz
    return abs(kp * wv / complex(kp * wv - w * w, wv * w))


@pytest.mark.parametrize('joint', [0, 2, 4])
def test_step_and_frequency_response_match_20_hz_design(joint: int) -> None:
    """Rise time and -3 dB bandwidth of the position loop agree with the ~20 Hz design.

    Tolerances: the 10-90 % rise time within 10-22 ms (a first-order 20 Hz loop: 17.5 ms,
    the documented cascade: ~13 ms); -3 dB between 18 and 32 Hz (cascade design: 24.6 Hz);
    the measured gain within 0.04 of the documented transfer function at every frequency.
    """
    sim, q0 = _feedback_only_sim()
    step = np.zeros(6)
    step[joint] = 1e-3
    sim.reset(q0)
    y = np.array([(sim.step(q0 + step).q_true[joint] - q0[joint]) / 1e-3
                  for _ in range(200)])
    rise_ms = int(np.argmax(y > 0.9)) - int(np.argmax(y > 0.1))
    assert 10 <= rise_ms <= 22
    np.testing.assert_allclose(y[-1], 1.0, atol=2e-3)
    gains = []
    for f in FREQS_HZ:
        sim.reset(q0)
        n = 500
        t = np.arange(1, n + 1) * 1e-3
        out = np.array([sim.step(q0 + step * math.sin(2 * math.pi * f * tk)).q_true[joint]
                        for tk in t]) - q0[joint]
        keep = t > 0.2
        gain = 2 * abs(np.mean(out[keep] * np.exp(-2j * math.pi * f * t[keep]))) / 1e-3
        gains.append(gain)
        assert abs(gain - _theory_gain(f, sim.profile)) < 0.04, (f, gain)
    f_3db = float(np.interp(-1 / math.sqrt(2), -np.array(gains), FREQS_HZ))
    assert 18.0 <= f_3db <= 32.0


def test_command_applied_one_cycle_later() -> None:
    sim, q0 = _feedback_only_sim()
    sim.reset(q0)
    target = q0.copy()
    target[1] += 1e-3
    first = sim.step(target)
    assert abs(first.q_true[1] - q0[1]) < 1e-9          # still the old command
    np.testing.assert_allclose(sim.servo.q_applied, q0, atol=0)
    second = sim.step(target)
    np.testing.assert_allclose(sim.servo.q_applied, target, atol=0)
    assert second.q_true[1] - q0[1] > 1e-6


def test_paper_like_step_settles_with_feedforward() -> None:
    sim = SimulatedRobot(WorldConfig(None), SimProfile.load('paper_like'), seed=1,
                         q_initial=np.zeros(6))
    q0 = sim.world.tool_down_pose(0.40, 0.0, 0.30)
    sim.reset(q0)
    target = q0 + np.array([2e-3, -2e-3, 2e-3, 0.0, 0.0, 0.0])
    for _ in range(150):
        s = sim.step(target)
    np.testing.assert_allclose(s.q_true[:3], target[:3], atol=5e-5)


def test_out_of_limit_commands_are_clamped_and_reported() -> None:
    sim = SimulatedRobot(WorldConfig(None), SimProfile.load('ideal'), seed=0,
                         q_initial=np.zeros(6))
    q0 = sim.world.tool_down_pose(0.40, 0.0, 0.30)
    sim.reset(q0)
    assert sim.step(q0).command_clamped is False
    bad = q0.copy()
    bad[4] = 10.0                                       # joint 5 limit is 2.094 rad
    s = sim.step(bad)
    assert s.command_clamped is True and s.clamp_count == 1
    s = sim.step(bad)
    assert s.clamp_count == 2
    np.testing.assert_allclose(sim.servo.q_applied[4], sim.world.upper_rad[4])
    assert sim.step(q0).clamp_count == 2
    with pytest.raises(InputError):
        sim.step(np.array([0.0, 0.0, math.nan, 0.0, 0.0, 0.0]))
    with pytest.raises(InputError):
        sim.step([0.0] * 5)


def test_torque_saturates_at_effort_limits() -> None:
    sim = SimulatedRobot(WorldConfig(None), SimProfile.load('ideal'), seed=0,
                         q_initial=np.zeros(6))
    q0 = sim.world.tool_down_pose(0.40, 0.0, 0.30)
    sim.reset(q0)
    s = sim.step(q0 + 0.5)
    s = sim.step(q0 + 0.5)
    assert np.all(np.abs(s.tau_drive_nm) <= sim.world.effort_limit_nm + 1e-9)
    np.testing.assert_allclose(np.abs(s.tau_drive_nm), sim.world.effort_limit_nm)


def test_profiles_load_and_validate(tmp_path: Path) -> None:
    p = SimProfile.load('paper_like')
    assert p.substeps == 2 and p.signals.encoder_bits_per_motor_rev == 17
    assert p.ft_sensor.force_noise_std_n == (0.15, 0.15, 0.3)
    assert SimProfile.load('ideal').friction.stribeck_peak_ratio == 1.0
    text = Path('config/profiles/paper_like.yaml').read_text(encoding='utf-8')
    bad = tmp_path / 'bad.yaml'
    bad.write_text(text.replace('velocity_noise_std_rad_s: 0.002',
                                'velocity_noise_std_rad_s: -1.0'), encoding='utf-8')
    with pytest.raises(ConfigError, match='expected'):
        SimProfile.load(bad)
    bad.write_text(text.replace('physics_dt_s: 0.0005', 'physics_dt_s: 0.0003'),
                   encoding='utf-8')
    with pytest.raises(ConfigError, match='divisor'):
        SimProfile.load(bad)
    bad.write_text(text.replace('  damping_ratio: 1.0', '  damping_ratoi: 1.0'),
                   encoding='utf-8')
    with pytest.raises(ConfigError, match='unknown'):
        SimProfile.load(bad)
    bad.write_text(text.replace('torque_noise_std_nm: [0.3, 0.4, 0.2, 0.05, 0.05, 0.03]',
                                'torque_noise_std_nm: [0.3, 0.4]'), encoding='utf-8')
    with pytest.raises(ConfigError, match='expected 6'):
        SimProfile.load(bad)
    with pytest.raises(ConfigError):
        SimProfile.load('no_such_profile')
