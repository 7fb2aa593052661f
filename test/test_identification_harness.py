"""The identified model in the experiment harness (identification_run, identify_cli, rows)."""

import numpy as np
import pytest

from dobhsmic.core.identification.base_parameters import base_parameters, full_parameters
from dobhsmic.core.identification.model_file import IdentifiedModel
from dobhsmic.core.identification.settings import IdentificationSettings
from sim_experiments.cli import build_parser
from sim_experiments.identification_run import cache_path, identification_settings
from sim_experiments.identification_truth import scenario_truth, true_dynamics
from sim_experiments.identify_cli import SHORT, procedure_settings
from sim_experiments.loading import load_scenario
from sim_experiments.models import model_dynamics
from sim_experiments.report.jobs import QUICK_OVERRIDES
from sim_experiments.report.rows import FAST_SUFFIX, IDENTIFIED_SUFFIX, report_rows
from sim_experiments.runner import run_experiment


def _true_model_file(tmp_path, seed):
    """An identified-model file holding the simulator's truth (what a perfect run finds)."""
    scenario = load_scenario('exp1', [f'seed={seed}'])
    nominal = model_dynamics(scenario)
    friction, ripple = scenario_truth(scenario)
    base = base_parameters(nominal)
    theta = full_parameters(true_dynamics())
    model = IdentifiedModel(
        nominal.model_name, tuple(nominal.joint_names), friction, ('stribeck',) * 6, {},
        type(friction).eq2(friction.viscous_nm_s_rad, friction.coulomb_nm),
        ripple, (6,) * 6, (0.0,) * 6, base.base_names(), base.project(theta),
        np.zeros(base.rank), theta, {}, (0.3, 0.4, 0.2, 0.05, 0.05, 0.03))
    return str(model.save(tmp_path / 'true_model.yaml'))


SHORT_EXP1 = list(QUICK_OVERRIDES) + ['motion.length_m=0.04', 'timing.window_start_s=2.5',
                                      'seed=0']


def _exp1(overrides):
    scenario = load_scenario('exp1', SHORT_EXP1 + overrides)
    return run_experiment(scenario, None, progress=False, plots=False, bag=False).metrics


def test_the_observer_with_the_true_model_beats_the_nominal_one(tmp_path):
    path = _true_model_file(tmp_path, 0)
    nominal = _exp1([])
    ident = _exp1([f'observer.identified_model={path}', 'observer.friction_velocity_window=10'])
    for axis in ('fy', 'fz'):
        assert ident['axes'][axis]['rmse'] < 0.5 * nominal['axes'][axis]['rmse'], axis
    label = ident['observer_variant']['label']
    assert 'identified model' in label and 'encoder velocity' in label
    assert set(ident['observer_noise_above_10hz']) == {'fx', 'fy', 'fz', 'mx', 'my', 'mz'}


def test_report_rows_and_settings():
    rows = report_rows(['paper', 'sim_tuned'], 'exp4')
    assert 'sim_tuned' + IDENTIFIED_SUFFIX in rows and 'sim_tuned' + FAST_SUFFIX in rows
    assert 'paper' + IDENTIFIED_SUFFIX not in rows
    assert 'compensation.iterations=0' in rows['sim_tuned' + IDENTIFIED_SUFFIX]['overrides']
    exp3 = report_rows(['sim_tuned'], 'exp3')['sim_tuned' + FAST_SUFFIX]['overrides']
    assert 'observer.identified_model=auto' in exp3
    short = procedure_settings(['sweep.pause_s=0.5', 'joints=[0, 1]'], short=True)
    assert short.sweep.pause_s == 0.5 and short.joints == (0, 1)
    assert short.sweep.speeds_rad_s == tuple(SHORT['sweep']['speeds_rad_s'])
    assert procedure_settings([], short=False) == IdentificationSettings()
    box = identification_settings(0.25, (0.4, 0.0)).limits.workspace
    assert box is not None and box.lower_m[2] == pytest.approx(0.27)
    scenario = load_scenario('exp1', ['seed=3'])
    assert cache_path(scenario, None).name == 'rb03a1_like_paper_like_s3.yaml'
    assert cache_path(scenario, short) != cache_path(scenario, None)


def test_identify_ros_options_parse_into_the_ros_tool_arguments():

    args = build_parser().parse_args(
        ['identify', '--ros', '--arm', 'ur5', '--workspace', '0', '-1', '0.1', '1', '1', '1',
         '--set', 'joints=[0]', '--short', '--out', 'x.yaml'])
    assert args.ros and args.arm == 'ur5' and args.workspace == [0, -1, 0.1, 1, 1, 1]
    assert args.clearance > 0 and args.command_topic.endswith('/commands')
    assert procedure_settings(args.overrides, args.short).joints == (0,)
