"""Scenario files, --set overrides and their validation (sim_experiments.loading)."""

from __future__ import annotations

from pathlib import Path

import numpy.testing as npt
import pytest

from dobhsmic.core.errors import ConfigError
from sim_experiments.loading import (
    apply_overrides,
    load_scenario,
    parse_override,
    scenario_from_dict,
)
from sim_experiments.models import observer_gains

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
    ('bogus=1', 'expected one of name, description, arm, profile'),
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


def test_observer_overrides() -> None:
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
