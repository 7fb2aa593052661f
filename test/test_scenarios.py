"""Scenario files, --set overrides and their validation (sim_bridge.experiment, cli)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import numpy.testing as npt
import pytest

from dobhsmic.core.errors import ConfigError
from sim_bridge import cli
from sim_bridge.experiment import (
    apply_overrides,
    build_world,
    load_scenario,
    parse_override,
    scenario_from_dict,
)

SCENARIOS = ('exp1', 'exp2', 'exp3', 'exp4')


@pytest.mark.parametrize('name', SCENARIOS)
def test_shipped_scenarios_load_with_the_contract_timing(name: str) -> None:
    scn = load_scenario(f'config/scenarios/{name}.yaml')
    assert scn.name == name
    assert scn.profile == 'paper_like'
    # DESIGN.md section 5 / section 8: never shortened in the shipped files.
    assert (scn.timing.engage_delay_s, scn.timing.ramp_s, scn.timing.window_start_s) == (
        2.0, 4.0, 6.0)
    npt.assert_allclose(scn.motion.length_m, 0.150, atol=1e-12)
    npt.assert_allclose(scn.motion.speed_m_s, 0.010, atol=1e-12)


def test_experiment_settings_follow_design_section_8() -> None:
    e1, e2, e3, e4 = (load_scenario(n) for n in SCENARIOS)
    assert e1.controller.type == 'none'
    assert (e2.controller.type, e2.controller.force_source) == ('hsmic', 'sensor')
    assert (e3.controller.type, e3.controller.force_source) == ('hsmic', 'observer')
    assert e2.report.desired_forces_n == (-30.0, -40.0, -60.0)
    assert e3.report.desired_forces_n == (-30.0, -40.0, -60.0)
    assert e4.workpiece.type == 'curved' and e4.controller.desired_force_n == -10.0
    assert e4.planning.enabled and e4.planning.desired_force_n == -15.0
    assert (e4.planning.controller, e4.planning.force_source) == ('proportional', 'sensor')
    assert e4.compensation.iterations == 8
    npt.assert_allclose(e1.motion.unit_direction, [1.0, 0.0, 0.0], atol=1e-12)


def test_overrides_are_deep_merged_and_typed() -> None:
    scn = load_scenario('exp2', ['controller.desired_force_n=-60', 'seed=3',
                                 'profile=ideal', 'motion.direction=[1, 1, 0]'])
    assert scn.controller.desired_force_n == -60.0
    assert isinstance(scn.controller.desired_force_n, float)
    assert scn.seed == 3 and scn.profile == 'ideal'
    assert scn.controller.force_source == 'sensor'      # sibling keys survive the merge
    npt.assert_allclose(scn.motion.unit_direction, [2 ** -0.5, 2 ** -0.5, 0.0], atol=1e-12)


@pytest.mark.parametrize(('override', 'message'), [
    ('controller.desired_forc_n=-60', 'expected one of type, force_source, desired_force_n'),
    ('bogus=1', 'expected one of name, description, profile'),
    ('controller.desired_force_n=abc', 'expected a finite number'),
    ('controller.desired_force_n=20', 'expected -200 <= value <= 0'),
    ('seed=1.5', 'expected an integer'),
    ('controller.type=pid', 'expected one of none, hsmic, impedance, proportional'),
    ('controller=3', 'expected a mapping'),
    ('motion.direction=[1, 0]', 'expected 3 numbers'),
    ('timing.window_start_s=20', 'expected < the motion duration'),
    ('planning.enabled=yes please', 'expected true or false'),
    ('observer.k_i=[1, 2]', 'expected 6 values > 0'),
    ('observer.k_i=[1, 1, 1, 1, 1, 0]', 'expected 6 values > 0'),
    ('observer.sign_velocity_rad_s=0', 'expected 0 < value <= 0.1'),
    ('observer.calibration_lift_m=0.5', 'expected 0.002 <= value <= 0.1'),
    ('report.observer_variants={a: 3}', 'expected a list of dotted.key=value'),
])
def test_invalid_overrides_are_rejected_with_a_reason(override: str, message: str) -> None:
    with pytest.raises(ConfigError, match=message):
        load_scenario('exp3', [override])


def test_override_syntax_errors() -> None:
    with pytest.raises(ConfigError, match='expected dotted.key=value'):
        parse_override('controller.desired_force_n')
    with pytest.raises(ConfigError, match='expected controller.type to be a section'):
        apply_overrides({'controller': {'type': 'hsmic'}}, ['controller.type.x=1'])
    assert parse_override('a.b=[1, 2]') == (['a', 'b'], [1, 2])


def test_missing_scenario_file_is_a_config_error(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match='expected an existing YAML file'):
        load_scenario(tmp_path / 'nope.yaml')
    with pytest.raises(ConfigError, match='expected keys name'):
        scenario_from_dict({'seed': 1})


def test_workpiece_params_are_checked_against_the_simulator_class() -> None:
    scn = load_scenario('exp1', ['workpiece.params.centre_xy_m=[0.4, 0.0]'])
    config, _ = build_world(scn)
    assert config.workpiece.centre_xy_m == (0.4, 0.0)
    bad = load_scenario('exp1', ['workpiece.params.radius_m=1.0'])
    with pytest.raises(ConfigError, match='expected one of centre_xy_m'):
        build_world(bad)


@pytest.mark.parametrize('name', ('exp1', 'exp4'))
def test_initial_pose_is_tool_down_in_contact(name: str) -> None:
    from dobhsmic.core.dynamics import RobotDynamics

    scn = load_scenario(name)
    config, q0 = build_world(scn)
    dyn = RobotDynamics.from_urdf('description/rb03a1_like.urdf')
    pose = dyn.frame_pose(q0)
    npt.assert_allclose(pose[:3, 2], [0.0, 0.0, -1.0], atol=1e-9)   # tool0 Z = -base Z
    npt.assert_allclose(pose[:2, 3], scn.start.tool_xy_m, atol=1e-9)
    surface = config.workpiece.surface_height(*scn.start.tool_xy_m)
    npt.assert_allclose(surface - pose[2, 3], scn.start.penetration_m, atol=1e-9)
    assert dyn.cartesian(q0, np.zeros(6)).condition_number < 20.0   # far from singular


def test_cli_errors_are_one_line_with_exit_code_2(capsys: pytest.CaptureFixture[str],
                                                  tmp_path: Path) -> None:
    code = cli.main(['experiment', str(tmp_path / 'missing.yaml'), '--out', str(tmp_path)])
    err = capsys.readouterr().err
    assert code == 2
    assert err.count('\n') == 1 and 'expected an existing YAML file' in err
    code = cli.main(['experiment', 'exp3', '--set', 'controller.desired_force_n=x',
                     '--out', str(tmp_path)])
    assert code == 2
    assert 'expected a finite number' in capsys.readouterr().err


def test_cli_describe_prints_the_model_summary(capsys: pytest.CaptureFixture[str]) -> None:
    assert cli.main(['describe']) == 0
    out = capsys.readouterr().out
    assert 'total mass' in out and 'joint_6' in out and 'reach' in out
    assert '562' in out   # wrist-centre reach of the RB03A1 (paper section 6.1)


def test_seed_ranges() -> None:
    assert cli._parse_seeds('0-4') == [0, 1, 2, 3, 4]
    assert cli._parse_seeds('0,2,3') == [0, 2, 3]
    with pytest.raises(Exception, match='expected e.g. 0-4'):
        cli._parse_seeds('')


def test_observer_overrides_and_report_variants() -> None:
    from sim_bridge.experiment import observer_gains
    from sim_bridge.report import exp1_variants

    scn = load_scenario('exp1', ['observer.k_i=[5, 10, 10, 5, 5, 5]',
                                 'observer.free_space_calibration=true'])
    npt.assert_allclose(observer_gains(scn), [5, 10, 10, 5, 5, 5], atol=1e-12)
    npt.assert_allclose(observer_gains(load_scenario('exp1')), [1, 10, 5, 0.5, 1, 0.01],
                        atol=1e-12)
    assert scn.observer.free_space_calibration
    with pytest.raises(ConfigError, match='expected free_space_calibration or '
                       'compensation_file, got both'):
        load_scenario('exp1', ['observer.free_space_calibration=true',
                               'observer.compensation_file=x.npz'])
    variants = exp1_variants(['paper'])
    assert list(variants)[0] == 'paper' and variants['paper'] == []
    assert variants['paper_calibrated'] == ['observer.free_space_calibration=true']
    for overrides in variants.values():
        load_scenario('exp1', overrides)          # every shipped variant is valid


def test_cli_calibrate_writes_a_loadable_table(tmp_path: Path,
                                               capsys: pytest.CaptureFixture[str]) -> None:
    from dobhsmic.core.observer import TorqueCompensation

    out = tmp_path / 'cal.npz'
    code = cli.main(['calibrate', 'exp1', '--set', 'motion.length_m=0.01', '--set',
                     'timing.window_start_s=0.5', '--out', str(out)])
    assert code == 0 and 'wrote' in capsys.readouterr().out
    table = TorqueCompensation.load(out)
    assert len(table) > 50
    # Joint 1 runs below the Stribeck velocity: the model lacks friction there (r < 0).
    assert float(np.mean(table.tau_nm[:, 0])) < -0.3


def test_workpiece_stiffness_override_changes_the_simulated_contact() -> None:
    from sim_bridge.experiment import build_world, scenario_profile
    from sim_bridge.simulator import SimulatedRobot

    forces = {}
    for k in (None, 10000.0):
        overrides = [] if k is None else [f'workpiece.stiffness_n_m={k}']
        scenario = load_scenario('exp1', overrides)
        profile = scenario_profile(scenario)
        assert profile.contact.normal_stiffness_n_m == (20000.0 if k is None else k)
        world, q0 = build_world(scenario, profile)
        sim = SimulatedRobot(world, profile, seed=0, q_initial=q0)
        forces[k] = float(sim.signals().contact_wrench_tool0[2])
    # 1.5 mm initial penetration: about -30 N at 20 kN/m, half of it at 10 kN/m.
    assert forces[None] == pytest.approx(-30.0, abs=1.5)
    assert forces[10000.0] == pytest.approx(0.5 * forces[None], rel=0.05)
    with pytest.raises(ConfigError, match='workpiece.stiffness_n_m: expected a positive'):
        load_scenario('exp1', ['workpiece.stiffness_n_m=-5'])


def test_ripple_fit_identifies_a_position_periodic_ripple() -> None:
    from sim_bridge.experiment import _observer_lowpass, ripple_fit, ripple_torque

    t = np.arange(0.0, 4.0, 0.001)
    w = np.array([0.0, 6 * 80.9656, 6 * 72.4678, 0.0, 0.0, 0.0])
    q = np.column_stack([0.3 + 0.05 * t] * 6)  # joints moving at 50 mrad/s (about 4 Hz ripple)
    true = np.zeros((6, 2))
    true[1] = (0.4, -0.1)
    true[2] = (-0.05, 0.2)
    slow = 0.3 * np.sin(0.5 * t)[:, None] * np.ones((1, 6))  # slow model error, not ripple
    r = _observer_lowpass(ripple_torque(q, true, w) + slow, 50.0)
    coef = ripple_fit(q, r, w, 50.0, n_avg=300, k_start=100)
    npt.assert_allclose(coef[1:3], true[1:3], atol=0.02)
    npt.assert_array_equal(coef[[0, 3, 4, 5]], 0.0)
    # A ripple too slow to be told from the model error is left alone (joint nearly still).
    q_slow = np.column_stack([0.3 + 1e-5 * t] * 6)
    r_slow = _observer_lowpass(ripple_torque(q_slow, true, w), 50.0)
    npt.assert_array_equal(ripple_fit(q_slow, r_slow, w, 50.0, n_avg=300, k_start=100), 0.0)
