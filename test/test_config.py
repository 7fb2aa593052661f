"""Typed controller configuration and the paper gain set."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import numpy.testing as npt
import pytest
import yaml

from dobhsmic.core.builder import ControllerSettings
from dobhsmic.core.config import ControllerConfig, SafetyConfig, StartupConfig
from dobhsmic.core.errors import ConfigError
from dobhsmic.core.gain_sets import GainSet, load_gain_set
from dobhsmic.core.gains import HsmicGains, ImpedanceGains
from dobhsmic.core.settings import parse

ROOT = Path(__file__).resolve().parents[1]
PAPER = ROOT / 'config' / 'gain_sets' / 'paper.yaml'


def paper_mapping() -> dict:
    return yaml.safe_load(PAPER.read_text())


def test_paper_gain_set_matches_design_section_8() -> None:
    gs = load_gain_set('paper')
    assert gs.name == 'paper'
    assert gs.translation_unit == 'mm'
    assert gs.translation_scale == 1000.0
    npt.assert_array_equal(gs.unit_scale(), [1000, 1000, 1000, 1, 1, 1])
    h = gs.hsmic
    assert h.selection == (1, 1, 0, 1, 1, 1)
    assert h.m_d == (100, 100, 5, 100, 100, 100)
    assert h.c_d == (5,) * 6 and h.k_d == (5,) * 6
    assert h.c1 == (0.1, 0.1, 0.1, 0, 0, 0)
    assert h.c2 == (0.001, 0.001, 0.1, 0.001, 0.001, 0.001)
    assert h.a == (-0.1, -0.1, -0.2, 0, 0, 0)
    assert h.d == (0.5, 0.5, 1, 0.1, 0.1, 0.1)
    assert h.epsilon == 0.01
    assert gs.observer_k_i == (1, 10, 5, 0.5, 1, 0.01)
    assert gs.impedance_gains == h.impedance()


def test_paper_units_block_names_every_gain() -> None:
    units = paper_mapping()['units']
    for key in ('translation', 'rotation', 'force', 'moment', 'm_d', 'c_d', 'k_d', 'c1', 'c2',
                'a', 'd', 'epsilon', 'proportional_kp', 'observer_k_i'):
        assert key in units, key
    assert units['translation'] == 'mm'


def test_eq21_along_z_gives_the_worked_numbers() -> None:
    k_pz, k_vz, k_fz = load_gain_set('paper').hsmic.compensator_gains()
    npt.assert_allclose(k_vz[2], 8.0, rtol=1e-12)
    npt.assert_allclose(k_fz[2], 2.0, rtol=1e-12)
    npt.assert_allclose(k_pz[2], (5 / 5 + (-0.2) * 0.1) / 0.1, rtol=1e-12)
    npt.assert_allclose(k_vz[0], (5 / 100 - 0.1) / 0.001, rtol=1e-12)


def test_sim_tuned_or_other_sets_load_by_path() -> None:
    gs = load_gain_set(str(PAPER))
    assert gs.name == 'paper'


@pytest.mark.parametrize(('key', 'value', 'message'), [
    ('selection', [1, 1, 0.5, 1, 1, 1], 'selection: expected a diagonal of 0 and 1'),
    ('selection', [1, 1, 0, 1, 1], 'expected 6 numbers'),
    ('impedance.m_d', [100, 100, -5, 100, 100, 100], 'm_d: expected a positive definite'),
    ('impedance.c_d', 0, 'c_d: expected a positive definite'),
    ('impedance.k_d', [-1, 5, 5, 5, 5, 5], 'k_d: expected a positive semi-definite'),
    ('sliding_mode.c2', [0.001, 0, 0.1, 0.001, 0.001, 0.001], 'c2: expected a nonsingular'),
    ('sliding_mode.a', [0.1, -0.1, -0.2, 0, 0, 0], 'a: expected a semi-negative'),
    ('sliding_mode.d', [0.5, 0.5, 0, 0.1, 0.1, 0.1], 'd: expected a positive definite'),
    ('sliding_mode.epsilon', 0.0, 'epsilon: expected a number > 0'),
    ('sliding_mode.epsilon', 'big', 'epsilon: expected a number'),
    ('sliding_mode.c1', [np.nan, 0, 0, 0, 0, 0], 'expected finite numbers'),
    ('translation_unit', 'cm', "translation_unit: expected one of ['m', 'mm']"),
    ('units.translation', 'm', 'units.translation: expected'),
    ('observer.k_i', [1, 10, 5, 0.5, 1, 0], 'observer_k_i: expected a positive definite'),
])
def test_invalid_gain_sets_are_rejected_with_a_reason(key: str, value: object,
                                                      message: str) -> None:
    data = paper_mapping()
    node = data
    parts = key.split('.')
    for part in parts[:-1]:
        node = node[part]
    node[parts[-1]] = value
    with pytest.raises(ConfigError, match=message.replace('[', r'\[').replace(']', r'\]')):
        GainSet.from_mapping(data)


def test_unknown_and_missing_keys_are_rejected() -> None:
    data = paper_mapping()
    data['sliding_mode']['c3'] = 1.0
    with pytest.raises(ConfigError, match="unknown \\['c3'\\]"):
        GainSet.from_mapping(data)
    data = paper_mapping()
    del data['sliding_mode']
    with pytest.raises(ConfigError, match="expected key 'sliding_mode'"):
        GainSet.from_mapping(data)
    with pytest.raises(ConfigError, match='expected all of'):
        HsmicGains.from_mapping({'selection': 1, 'm_d': 1, 'c_d': 1, 'k_d': 1})
    with pytest.raises(ConfigError, match='expected an existing file'):
        load_gain_set('no_such_set')


def test_impedance_gains_from_mapping_broadcasts_scalars() -> None:
    g = ImpedanceGains.from_mapping({'selection': 1, 'm_d': 2.0, 'c_d': 3.0, 'k_d': 0.0})
    assert g.m_d == (2.0,) * 6


def test_startup_phases_and_ramp() -> None:
    st = StartupConfig(engage_delay_s=2.0, ramp_s=4.0)
    assert st.phase(-1.0) == ('waiting', 0.0)
    assert st.phase(1.999) == ('waiting', 0.0)
    assert st.phase(2.0) == ('ramp', 0.0)
    phase, ramp = st.phase(4.0)
    assert phase == 'ramp'
    npt.assert_allclose(ramp, 0.5)
    assert st.phase(6.0) == ('active', 1.0)
    assert StartupConfig(engage_delay_s=0.0, ramp_s=0.0).phase(0.0) == ('active', 1.0)
    npt.assert_allclose(st.speed_limit_si(), [0.01] * 3 + [0.1] * 3)
    with pytest.raises(ConfigError, match='ramp_s: expected a number >= 0'):
        StartupConfig(ramp_s=-1.0)
    with pytest.raises(ConfigError, match='max_adjust_speed_m_s: expected a number > 0'):
        StartupConfig(max_adjust_speed_m_s=0.0)


def test_safety_config_validation() -> None:
    with pytest.raises(ConfigError, match=r'joint_speed_scale: expected a number in \(0, 1\]'):
        SafetyConfig(joint_speed_scale=1.5)
    with pytest.raises(ConfigError, match='force_limit_n: expected a number > 0'):
        SafetyConfig(force_limit_n=-1.0)


def test_controller_settings_from_flat_dotted_parameters() -> None:
    settings = parse(ControllerSettings, {
        'controller_type': 'impedance', 'gain_set': 'paper', 'desired_force_n': -60,
        'startup.engage_delay_s': 1, 'startup.ramp_s': 2.0, 'safety.force_limit_n': 90.0,
        'dt_s': 0.002, 'force_dims_feedforward': False})
    cfg = settings.controller_config()
    assert cfg.type == 'impedance'
    assert cfg.desired_wrench_tool0 == (0, 0, -60.0, 0, 0, 0)
    assert isinstance(cfg.desired_force_n, float) and cfg.desired_force_n == -60.0
    assert cfg.startup.engage_delay_s == 1.0 and cfg.startup.ramp_s == 2.0
    assert cfg.safety.force_limit_n == 90.0
    assert cfg.dt_s == 0.002
    assert cfg.force_dims_feedforward is False
    default = ControllerConfig()
    assert default.type == 'hsmic' and default.gain_set.name == 'paper'
    assert default.desired_force_n == -40.0
    assert parse(ControllerSettings, {}).controller_config() == default


@pytest.mark.parametrize(('params', 'message'), [
    ({'controller_type': 'pid'}, "controller_type: expected one of \\['none', 'hsmic'"),
    ({'dt_s': 0.0}, 'dt_s: expected a number > 0'),
    ({'desired_force_n': -500.0}, 'desired_force_n: expected -200 <= value <= 0 N'),
    ({'desired_force_n': 20.0}, 'desired_force_n: expected -200 <= value <= 0 N'),
    ({'startup.ramp': 1.0}, 'startup.ramp: expected one of engage_delay_s, ramp_s'),
    ({'gain': 'paper'}, 'gain: expected one of joint_names'),
    ({'gain_set': 3}, 'gain_set: expected a string'),
    ({'force_dims_feedforward': 'yes'}, 'force_dims_feedforward: expected true or false'),
    ({'gains.m_d': [1.0, 2.0]}, 'gains.m_d: expected 6 values or none'),
    ({'gains.m_d': [-1.0, 1.0, 1.0, 1.0, 1.0, 1.0]}, 'm_d: expected a positive definite'),
])
def test_invalid_controller_settings_are_rejected(params: dict, message: str) -> None:
    with pytest.raises(ConfigError, match=message):
        parse(ControllerSettings, params).controller_config()


def test_gain_overrides_replace_entries_of_the_loaded_set() -> None:
    base = load_gain_set('paper')
    assert load_gain_set('paper') is base                        # each file is read once
    settings = parse(ControllerSettings, {'gains.m_d': [1, 2, 3, 4, 5, 6],
                                          'gains.epsilon': 0.05, 'gains.selection': [1] * 6})
    gs = settings.controller_config().gain_set
    assert gs.name == 'paper' and gs.hsmic.m_d == (1, 2, 3, 4, 5, 6)
    assert gs.hsmic.epsilon == 0.05 and gs.hsmic.selection == (1.0,) * 6
    assert gs.impedance_gains.m_d == (1, 2, 3, 4, 5, 6)       # the baseline follows the set's
    assert gs.hsmic.c1 == base.hsmic.c1 and base.hsmic.m_d[0] == 100.0
    assert parse(ControllerSettings, {}).controller_config().gain_set is base


def test_frozen() -> None:
    cfg = ControllerConfig()
    with pytest.raises(dataclasses.FrozenInstanceError):
        cfg.dt_s = 0.5  # type: ignore[misc]
