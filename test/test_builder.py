"""The one builder: what it builds from settings equals the objects wired by hand."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import numpy.testing as npt
import pytest

from dobhsmic.core.baselines import NoController
from dobhsmic.core.builder import (
    ControllerSettings,
    ObserverSettings,
    build_dynamics,
    build_observer,
    build_pipeline,
    build_trajectory,
)
from dobhsmic.core.config import ControllerConfig, StartupConfig
from dobhsmic.core.errors import ConfigError
from dobhsmic.core.friction import FrictionModel
from dobhsmic.core.gain_sets import load_gain_set
from dobhsmic.core.ik import IKConfig, IKSolver
from dobhsmic.core.observer import MomentumObserver, ObserverConfig, TorqueCompensation
from dobhsmic.core.pipeline import ForceControlPipeline, make_controller
from dobhsmic.core.settings import parse
from dobhsmic.core.trajectory import LinearSegment, TrajectorySettings

Q0 = np.deg2rad([0.0, 30.0, -30.0, 0.0, 90.0, 0.0])


def _closed_loop(pipe: ForceControlPipeline, observer: MomentumObserver,
                 n: int = 400) -> np.ndarray:
    dyn = pipe.dynamics
    q, dq, out = Q0.copy(), np.zeros(6), []
    rng = np.random.default_rng(8)
    for k in range(n):
        tau = dyn.gravity(q) + rng.normal(scale=0.2, size=6)
        est = observer.update(q, dq, tau)
        w = est.wrench_tool0 + np.array([0.0, 0.0, -30.0, 0.0, 0.0, 0.0])
        cmd = pipe.step(k * 1e-3, q, dq, w).q_command
        q_new = q + 0.5 * (cmd - q)
        dq, q = (q_new - q) / 1e-3, q_new
        out.append(np.r_[cmd, est.wrench_tool0])
    return np.array(out)


def test_pipeline_and_observer_equal_the_hand_wired_ones() -> None:
    settings = parse(ControllerSettings, {
        'controller_type': 'hsmic', 'gain_set': 'sim_tuned', 'desired_force_n': -35.0,
        'startup.engage_delay_s': 0.05, 'startup.ramp_s': 0.1, 'trajectory.length_m': 0.01,
        'trajectory.direction': [0.0, 2.0, 0.0], 'ik.max_step_rad': 0.04})
    obs_settings = parse(ObserverSettings, {'gain_set': 'sim_tuned', 'dt_s': 0.001})
    dyn = build_dynamics(settings)
    built = _closed_loop(build_pipeline(settings, dyn, Q0), build_observer(obs_settings))

    dyn2 = build_dynamics(settings)
    gains = load_gain_set('sim_tuned')
    cfg = ControllerConfig(type='hsmic', gain_set=gains,
                           desired_wrench_tool0=(0, 0, -35.0, 0, 0, 0),
                           startup=StartupConfig(engage_delay_s=0.05, ramp_s=0.1))
    start = dyn2.frame_pose(Q0)
    end = start.copy()
    end[1, 3] += 0.01
    pipe = ForceControlPipeline(dyn2, IKSolver(dyn2, IKConfig(max_step_rad=0.04)),
                                make_controller(cfg), LinearSegment(start, end, speed_m_s=0.01),
                                cfg)
    pipe.reset(Q0)
    k_i = gains.observer_k_i or load_gain_set('paper').observer_k_i
    observer = MomentumObserver(build_dynamics(obs_settings), ObserverConfig(
        gains_per_s=k_i, friction=FrictionModel((2.4, 2.4, 1.44, 0.36, 0.3, 0.18),
                                                (0.96, 1.2, 0.64, 0.2, 0.16, 0.096))))
    by_hand = _closed_loop(pipe, observer)
    assert np.abs(by_hand[:, :6] - Q0).max() > 1e-4          # it moved
    npt.assert_array_equal(built, by_hand)


def test_controller_type_none_follows_the_plan() -> None:
    settings = parse(ControllerSettings, {'controller_type': 'none'})
    pipe = build_pipeline(settings, build_dynamics(settings), Q0)
    assert isinstance(pipe.controller, NoController) and pipe.config.type == 'none'


def test_trajectory_settings() -> None:
    start = np.eye(4)
    line = build_trajectory(TrajectorySettings(direction=(0.0, 0.0, -3.0), length_m=0.02,
                                               speed_m_s=0.01, blend_s=0.4), start)
    npt.assert_allclose(line.sample(100.0).pose[:3, 3], [0.0, 0.0, -0.02], atol=1e-15)
    assert line.duration_s == pytest.approx(0.02 / 0.01 + 0.4)
    hold = build_trajectory(TrajectorySettings(length_m=0.0, duration_s=3.0), start)
    assert hold.duration_s == 3.0
    npt.assert_array_equal(hold.sample(1.0).pose, start)
    with pytest.raises(ConfigError, match='non-zero'):
        TrajectorySettings(direction=(0.0, 0.0, 0.0))
    with pytest.raises(ConfigError, match='profile'):
        TrajectorySettings(profile='cubic')


def test_observer_compensation_file_and_start_joints(tmp_path: Path) -> None:
    table = TorqueCompensation.constant([0.1, 0.2, 0.3, 0.0, 0.0, 0.0])
    path = table.save(tmp_path / 'comp.npz')
    observer = build_observer(ObserverSettings(compensation_file=str(path)))
    assert observer.compensation is not None
    npt.assert_array_equal(observer.compensation.torque(Q0), table.torque(Q0))
    settings = ControllerSettings(q_start=tuple(Q0))
    pipe = build_pipeline(settings, build_dynamics(settings))
    npt.assert_array_equal(pipe.last_q_command, Q0)
    with pytest.raises(ConfigError, match='q_start'):
        build_pipeline(ControllerSettings(), build_dynamics(settings))
    with pytest.raises(ConfigError, match='q_start: expected 6 values or none'):
        ControllerSettings(q_start=(0.0, 1.0))


def test_defaults_that_describe_the_shipped_hardware_match_it() -> None:
    """The nominal friction and the F/T payload defaults are facts of the simulated cell."""
    from dobhsmic.core.builder import NOMINAL_FRICTION
    from dobhsmic.core.description import load_spec
    from dobhsmic.core.ft_sensor import FtSensorAdapter
    from sim_bridge.profile import SimProfile

    profile = SimProfile.load('paper_like')
    nominal = profile.nominal_model
    npt.assert_allclose(NOMINAL_FRICTION.coulomb,
                        nominal.coulomb_scale * np.array(profile.friction.coulomb_nm),
                        rtol=1e-12)
    npt.assert_allclose(NOMINAL_FRICTION.viscous,
                        nominal.viscous_scale * np.array(profile.friction.viscous_nm_s_rad),
                        rtol=1e-12)
    tool = load_spec().tool
    ft = FtSensorAdapter()
    assert ft.payload_mass_kg == tool.shaft_mass_kg
    assert ft.distance_m == tool.shaft_length_m
    assert ft.payload_com_sensor_m == (0.0, 0.0, tool.shaft_length_m / 2.0)
