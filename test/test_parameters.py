"""Node parameter schemas: loading, coercion as rclpy delivers values, agreement with the core."""

from __future__ import annotations

import array
import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from dobhsmic.core.builder import ControllerSettings, ObserverSettings
from dobhsmic.core.errors import ConfigError, DobhsmicError
from dobhsmic.core.settings import defaults, parse
from dobhsmic.nodes.parameters import ParameterSpec, load_schema

ROOT = Path(__file__).resolve().parents[1]
SCHEMAS = {
    'hsmic_controller': (ROOT / 'dobhsmic/nodes/hsmic_controller_parameters.yaml',
                         ControllerSettings),
    'disturbance_observer': (ROOT / 'dobhsmic/nodes/disturbance_observer_parameters.yaml',
                             ObserverSettings),
}
NODE_ONLY = {'hsmic_controller': {'motion_start_s', 'wrench_topic', 'input_sync',
                                  'max_input_age_s', 'enabled', 'robot_description_timeout_s',
                                  'realtime.priority', 'realtime.cpus', 'realtime.lock_memory'},
             'disturbance_observer': {'publish_naive', 'robot_description_timeout_s',
                                      'input_sync'}}


def _schema(node: str) -> Any:
    path, settings = SCHEMAS[node]
    return load_schema(path, defaults(settings))


def test_coerce_follows_what_rclpy_delivers() -> None:
    spec = ParameterSpec('g', 'double_array', (), 'gain', validation=(('element_gt<>', 0.0),))
    assert spec.coerce([1, 2, 3]) == (1.0, 2.0, 3.0)                 # ints become floats
    assert spec.coerce(array.array('d', [1.5, 2.0])) == (1.5, 2.0)   # service messages
    assert spec.coerce(array.array('q', [2, 3])) == (2.0, 3.0)
    for empty in (None, [], (), b'', array.array('d')):               # how [] comes back
        assert spec.coerce(empty) == ()
    with pytest.raises(ValueError, match='every value > 0'):
        spec.coerce([1.0, 0.0])
    with pytest.raises(ValueError, match='finite'):
        spec.coerce([math.nan])
    with pytest.raises(ValueError, match='expected numbers'):
        spec.coerce([True, 1.0])
    with pytest.raises(ValueError, match='expected a list'):
        spec.coerce('null')
    scalar = ParameterSpec('f', 'double', 0.0, 'force', validation=(('bounds<>', (-2, 2)),))
    assert scalar.coerce(-2) == -2.0 and isinstance(scalar.coerce(-2), float)
    assert scalar.range() == (-2, 2)
    with pytest.raises(ValueError, match=r'expected a value in \[-2, 2\], got 3'):
        scalar.coerce(3)
    with pytest.raises(ValueError, match='expected a number'):
        scalar.coerce(True)
    fixed = ParameterSpec('d', 'double_array', (1.0, 0.0, 0.0), 'dir',
                          validation=(('fixed_size<>', 3),))
    assert not fixed.allows_empty
    with pytest.raises(ValueError, match='3 values'):
        fixed.coerce(None)
    names = ParameterSpec('n', 'string_array', ('a',), 'names',
                          validation=(('unique<>', ()),))
    with pytest.raises(ValueError, match='distinct'):
        names.coerce(['a', 'a'])


@pytest.mark.parametrize('node', sorted(SCHEMAS))
def test_every_setting_is_declared_and_takes_its_default_from_the_core(node: str) -> None:
    schema = _schema(node)
    settings = defaults(SCHEMAS[node][1])
    assert set(schema.names) == set(settings) | NODE_ONLY[node]
    for spec in schema:
        assert spec.description, spec.name
        assert spec.from_settings == (spec.name in settings), spec.name
        if spec.from_settings:
            expected = settings[spec.name]
            got = list(spec.default) if spec.is_array else spec.default
            assert got == expected and type(got) is type(expected), spec.name


def test_a_schema_repeating_a_core_default_is_rejected(tmp_path: Path) -> None:
    bad = tmp_path / 'x_parameters.yaml'
    bad.write_text('x:\n  dt_s:\n    type: double\n    default_value: 0.001\n'
                   '    description: period\n')
    with pytest.raises(ConfigError, match='default_value only for a parameter outside'):
        load_schema(bad, {'dt_s': 0.001})
    with pytest.raises(ConfigError, match='default_value only'):
        load_schema(_no_default(tmp_path), {})
    unknown = tmp_path / 'y_parameters.yaml'
    unknown.write_text('y:\n  a:\n    type: double\n    default_value: 1.0\n'
                       '    description: a\n    validation: {positive<>: []}\n')
    with pytest.raises(ConfigError, match='validators'):
        load_schema(unknown)


def _no_default(tmp_path: Path) -> Path:
    path = tmp_path / 'z_parameters.yaml'
    path.write_text('z:\n  a:\n    type: double\n    description: no default anywhere\n')
    return path


def _probes(spec: ParameterSpec) -> list[float]:
    points = [0.0, 1.0, -1.0]
    for _rule, arg in spec.validation:
        for bound in (arg if isinstance(arg, tuple) else (arg,)):
            if isinstance(bound, (int, float)) and not isinstance(bound, bool):
                points += [bound, bound - 1e-9, bound + 1e-9, bound - 1.0, bound + 1.0]
    return points


def _core_accepts(node: str, name: str, value: Any) -> bool:
    settings_cls = SCHEMAS[node][1]
    try:
        settings = parse(settings_cls, {name: value})
        if isinstance(settings, ControllerSettings):
            settings.controller_config()
        else:
            settings.observer_config()
    except DobhsmicError:
        return False
    return True


NUMERIC_RULES = {'bounds<>', 'gt<>', 'gt_eq<>', 'lt<>', 'lt_eq<>', 'element_bounds<>',
                 'lower_element_bounds<>', 'element_gt<>'}


@pytest.mark.parametrize('node', sorted(SCHEMAS))
def test_schema_bounds_are_the_core_bounds(node: str) -> None:
    """Around every declared bound a value passes the schema iff the core settings take it.

    (The element rules of the ``gains.*`` overrides are the gain set's own, reported with
    its reason; the schema declares only their size.)
    """
    checked = 0
    for spec in _schema(node):
        if not spec.from_settings or not NUMERIC_RULES & {r for r, _ in spec.validation}:
            continue
        for v in _probes(spec):
            value: Any = int(round(v)) if spec.type == 'int' else v
            if spec.type == 'double_array':
                value = [v] * max(len(spec.default), 6)
            try:
                spec.coerce(value)
                schema_ok = True
            except ValueError:
                schema_ok = False
            assert schema_ok == _core_accepts(node, spec.name, value), (spec.name, value)
            checked += 1
    assert checked > 40


def test_observer_gains_come_from_the_named_gain_set() -> None:
    from dobhsmic.core.gain_sets import load_gain_set

    assert ObserverSettings().gains() == load_gain_set('paper').observer_k_i
    assert ObserverSettings(gain_set='sim_tuned').gains() == (
        load_gain_set('sim_tuned').observer_k_i or load_gain_set('paper').observer_k_i)
    assert ObserverSettings(gains_per_s=(2.0,) * 6).gains() == (2.0,) * 6
    np.testing.assert_array_equal(ObserverSettings().observer_config().gains,
                                  load_gain_set('paper').observer_k_i)
