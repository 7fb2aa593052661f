"""The in-process runner on short experiments 1-3 (paper_like): outputs and claim directions.

These are NOT the contract runs: to keep the file short the motion is 30-50 mm instead of
150 mm, the controller engages after 1.0 s (not 2 s), is ramped for 1.5 s (not 4 s) and the
metrics window starts at 1.5-3 s (not 6 s). The profile, the filter and the metric definitions
are the contract's. The numbers of the issue's targets come from ``dobhsmic report``.
"""

from __future__ import annotations

import json
from typing import Any

import numpy as np
import pytest

from dobhsmic.core.builder import build_dynamics
from sim_experiments.loading import load_scenario
from sim_experiments.models import observer_friction, observer_settings, observer_variant
from sim_experiments.result import RunResult
from sim_experiments.runner import run_experiment

SHORT_CONTROL = ('motion.length_m=0.05', 'timing.engage_delay_s=1.0', 'timing.ramp_s=1.5',
                 'timing.window_start_s=3.0')
SHORT_OBSERVER = ('motion.length_m=0.03', 'timing.window_start_s=1.5')


@pytest.fixture(scope='module')
def exp1_run(tmp_path_factory: pytest.TempPathFactory) -> RunResult:
    scn = load_scenario('exp1', SHORT_OBSERVER)
    return run_experiment(scn, tmp_path_factory.mktemp('exp1'), progress=False)


@pytest.fixture(scope='module')
def exp3_runs() -> dict[str, RunResult]:
    out = {}
    for kind in ('hsmic', 'impedance'):
        scn = load_scenario('exp3', SHORT_CONTROL + ('controller.desired_force_n=-40',
                                                     f'controller.type={kind}'))
        out[kind] = run_experiment(scn, None, progress=False)
    return out


@pytest.fixture(scope='module')
def exp1_calibrated() -> RunResult:
    scn = load_scenario('exp1', SHORT_OBSERVER + ('observer.free_space_calibration=true',))
    return run_experiment(scn, None, progress=False)


def _pair(run: RunResult, name: str) -> dict[str, float]:
    pair = run.metrics['pairs'][name]
    assert pair is not None, name
    return pair


def test_exp1_writes_the_contract_outputs(exp1_run: RunResult) -> None:
    out = exp1_run.out_dir
    assert out is not None
    metrics = json.loads((out / 'metrics.json').read_text())
    for key in ('scenario', 'profile', 'gain_set', 'controller', 'force_source',
                'desired_force_n', 'seed', 'window_s', 'compensation_iterations', 'pairs',
                'axes', 'observer_settle_time_s', 'sim_time_s', 'wall_time_s',
                'realtime_factor'):
        assert key in metrics, key
    assert set(metrics['pairs']) == {'sensor_filtered_vs_desired', 'observer_vs_desired',
                                     'observer_vs_sensor_filtered', 'truth_vs_desired',
                                     'naive_vs_sensor_filtered'}
    assert metrics['pairs']['sensor_filtered_vs_desired'] is None   # no controller
    assert metrics['controller'] == 'none' and metrics['profile'] == 'paper_like'
    assert metrics['window_s'][0] == 1.5
    np.testing.assert_allclose(metrics['window_s'][1], exp1_run.motion_end_s, atol=1e-9)
    assert metrics['realtime_factor'] > 0.0
    assert (out / 'wrench_axes.png').stat().st_size > 10_000
    assert (out / 'force_z.png').stat().st_size > 10_000


def test_exp1_bag_has_the_ros_topics(exp1_run: RunResult) -> None:
    from rosbags.rosbag2 import Reader
    from rosbags.typesys import Stores, get_typestore

    assert exp1_run.out_dir is not None
    n = len(exp1_run.series['t_s'])
    store = get_typestore(Stores.ROS2_JAZZY)
    with Reader(exp1_run.out_dir / 'run.mcap') as reader:
        topics = {c.topic: c.msgtype for c in reader.connections}
        assert topics == {
            '/joint_states': 'sensor_msgs/msg/JointState',
            '/disturbance_observer/wrench': 'geometry_msgs/msg/WrenchStamped',
            '/ft_sensor/wrench': 'geometry_msgs/msg/WrenchStamped',
            '/servo_bridge/contact_wrench': 'geometry_msgs/msg/WrenchStamped',
            '/forward_position_controller/commands': 'std_msgs/msg/Float64MultiArray',
            '/hsmic_controller/state': 'std_msgs/msg/Float64MultiArray'}
        counts = {c.topic: c.msgcount for c in reader.connections}
        assert set(counts.values()) == {n}
        conn = [c for c in reader.connections if c.topic == '/disturbance_observer/wrench']
        for k, (_, stamp, raw) in enumerate(reader.messages(connections=conn)):
            if k == 1000:
                msg: Any = store.deserialize_cdr(raw, conn[0].msgtype)
                assert stamp == 1_000_000_000
                assert msg.header.frame_id == 'tool0'
                np.testing.assert_allclose(msg.wrench.force.z,
                                           exp1_run.series['observer_wrench'][k, 2], atol=1e-12)
                break


def test_exp1_starts_near_minus_30_n(exp1_run: RunResult) -> None:
    # 1.5 mm initial penetration at 20 kN/m: about -30 N (within 10 %).
    np.testing.assert_allclose(exp1_run.metrics['initial_contact_force_n'], -30.0, atol=3.0)


def test_exp1_observer_beats_the_naive_estimate(exp1_run: RunResult) -> None:
    axes = exp1_run.metrics['axes']
    naive = exp1_run.metrics['naive_axes']
    for axis in ('fx', 'fy', 'fz'):
        # Claim: the observer is better than J^-T tau; required margin 10 %.
        assert axes[axis]['rmse'] < 0.9 * naive[axis]['rmse'], axis
        assert axes[axis]['max_dev'] < naive[axis]['max_dev'], axis
    assert _pair(exp1_run, 'observer_vs_sensor_filtered')['rmse_n'] < 0.9 * _pair(
        exp1_run, 'naive_vs_sensor_filtered')['rmse_n']
    settle = exp1_run.metrics['observer_settle_time_s']
    assert settle is not None and settle < 1.5     # fz within 3 N of the filtered sensor


def test_exp2_sensor_fed_hsmic_moves_the_force_to_the_desired_value() -> None:
    scn = load_scenario('exp2', SHORT_CONTROL + ('controller.desired_force_n=-40',))
    run = run_experiment(scn, None, progress=False)
    fz = run.series['sensor_filtered_tool0'][:, 2]
    t = run.series['t_s']
    start_error = abs(float(np.mean(fz[t < 0.5])) + 40.0)
    end_error = abs(float(np.mean(fz[t > run.motion_end_s - 1.0])) + 40.0)
    assert start_error > 8.0                    # it starts near -30 N
    assert end_error < 0.5 * start_error       # and closes at least half the gap
    assert run.metrics['force_source'] == 'sensor'


def test_exp3_hsmic_at_least_as_good_as_impedance(exp3_runs: dict[str, RunResult]) -> None:
    hsmic = _pair(exp3_runs['hsmic'], 'sensor_filtered_vs_desired')['rmse_n']
    imp = _pair(exp3_runs['impedance'], 'sensor_filtered_vs_desired')['rmse_n']
    # Claim direction with a 10 % + 0.1 N tolerance (the short run has not settled).
    assert hsmic <= 1.1 * imp + 0.1
    for run in exp3_runs.values():
        assert run.metrics['force_source'] == 'observer'
        assert run.metrics['controller'] in ('hsmic', 'impedance')


def test_exp1_naive_series_is_the_observers_contract_sign_estimate(exp1_run: RunResult) -> None:
    from dobhsmic.core.observer import naive_wrench
    from sim_bridge.profile import SimProfile

    scn = exp1_run.scenario
    dyn = build_dynamics(observer_settings(scn))
    friction = observer_friction(scn, SimProfile.load(scn.profile))
    s = exp1_run.series
    for k in (10, 1000, 2500):
        expected = naive_wrench(dyn, s['q'][k], s['dq'][k], s['tau'][k], friction)
        np.testing.assert_allclose(s['naive_wrench'][k], expected, atol=1e-9)
    # Contract sign: pressing on the plate is Fz < 0 on the robot, for the naive estimate too.
    assert float(np.mean(s['naive_wrench'][1500:, 2])) < -20.0


def test_exp1_variants_are_labelled(exp1_run: RunResult, exp1_calibrated: RunResult) -> None:
    plain = exp1_run.metrics['observer_variant']
    assert plain['gain_set'] == 'paper' and plain['compensation'] == 'none'
    np.testing.assert_allclose(plain['k_i_per_s'], [1, 10, 5, 0.5, 1, 0.01], atol=1e-12)
    assert 'K_I paper' in plain['label'] and 'no compensation' in plain['label']
    cal = exp1_calibrated.metrics
    assert cal['observer_compensation'] == 'free_space_calibration'
    assert 'free-space calibration' in cal['observer_variant']['label']
    assert cal['calibration']['max_contact_force_n'] == 0.0      # the lifted run never touches
    assert cal['calibration']['noise_seed'] != cal['seed']       # independent noise
    custom = load_scenario('exp1', ['observer.k_i=[5, 10, 10, 5, 5, 5]'])
    assert observer_variant(custom, 'none')['gain_set'] == 'custom'


def test_free_space_calibration_improves_the_observer(exp1_run: RunResult,
                                                      exp1_calibrated: RunResult) -> None:
    before = exp1_run.metrics['axes']
    after = exp1_calibrated.metrics['axes']
    # Joint-1 Stribeck friction makes Fy wrong by ~2 N without it; at least halved with it.
    assert after['fy']['rmse'] < 0.5 * before['fy']['rmse']
    assert after['fx']['rmse'] < 0.6 * before['fx']['rmse']
    assert after['fz']['rmse'] < before['fz']['rmse']
    assert np.abs(exp1_calibrated.series['tau_compensation']).max() > 0.1
    assert np.abs(exp1_run.series['tau_compensation']).max() == 0.0


def test_one_shared_pinocchio_pass_gives_the_results_of_separate_passes(
        monkeypatch: pytest.MonkeyPatch) -> None:
    """One pass per cycle for observer, controller and sensor frame = separate passes.

    The runner's default when both use one model; every series to 1e-12.
    """
    from sim_experiments import runner

    scn = load_scenario('exp3', ('profile=ideal', 'motion.length_m=0.005',
                                 'timing.engage_delay_s=0.2', 'timing.ramp_s=0.3',
                                 'timing.window_start_s=0.4', 'controller.desired_force_n=-40'))
    obs = observer_settings(scn, runner.scenario_profile(scn))
    ctrl = runner.controller_settings(scn)
    assert runner.same_model(obs, ctrl)
    shared = run_experiment(scn, None, progress=False)
    monkeypatch.setattr(runner, 'same_model', lambda a, b: False)
    separate = run_experiment(scn, None, progress=False)
    assert shared.series.keys() == separate.series.keys()
    for key, values in separate.series.items():
        np.testing.assert_allclose(shared.series[key], values, rtol=0.0, atol=1e-12,
                                   err_msg=key)
    assert shared.series['observer_wrench'][-1, 2] < -20.0  # the tool presses
