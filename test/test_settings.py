"""The one configuration parser: types from hints, dotted keys, unknown keys, round trip."""

from __future__ import annotations

import array
from dataclasses import dataclass, field

import numpy as np
import pytest

from dobhsmic.core.builder import ControllerSettings, ObserverSettings
from dobhsmic.core.errors import ConfigError
from dobhsmic.core.settings import defaults, flatten, parse, unflatten


@dataclass(frozen=True)
class Inner:
    rate_hz: float = 1.0
    count: int = 2


@dataclass(frozen=True)
class Outer:
    name: str
    inner: Inner = field(default_factory=Inner)
    flags: tuple[bool, ...] = ()
    xyz: tuple[float, float, float] = (0.0, 0.0, 0.0)
    limit: float | None = None


def test_types_follow_the_hints() -> None:
    out = parse(Outer, {'name': 'a', 'inner.rate_hz': 3, 'inner': {'count': 4},
                        'xyz': array.array('d', [1, 2, 3]), 'flags': [True], 'limit': None})
    assert out == Outer('a', Inner(3.0, 4), (True,), (1.0, 2.0, 3.0), None)
    assert isinstance(out.inner.rate_hz, float)
    assert parse(Outer, {'name': 'b', 'xyz': np.arange(3.0)}).xyz == (0.0, 1.0, 2.0)


@pytest.mark.parametrize(('raw', 'message'), [
    ({'name': 'a', 'inner.rate': 1.0}, "inner.rate: expected one of rate_hz, count, got 'rate'"),
    ({}, 'Outer: expected keys name, got none'),
    ({'name': 'a', 'inner.count': 1.5}, 'inner.count: expected an integer'),
    ({'name': 'a', 'inner.rate_hz': True}, 'inner.rate_hz: expected a finite number'),
    ({'name': 'a', 'inner.rate_hz': float('nan')}, 'expected a finite number'),
    ({'name': 'a', 'xyz': [1.0, 2.0]}, 'xyz: expected 3 values, got 2'),
    ({'name': 'a', 'flags': 'yes'}, 'flags: expected a list'),
    ({'name': 3}, 'name: expected a string'),
    ({'name': 'a', 'inner': 5}, 'inner: expected a mapping'),
])
def test_wrong_values_name_their_path(raw: dict, message: str) -> None:
    with pytest.raises(ConfigError, match=message):
        parse(Outer, raw)


def test_flatten_is_the_inverse_of_parse() -> None:
    for cls in (ControllerSettings, ObserverSettings):
        flat = defaults(cls)
        assert flatten(parse(cls, flat)) == flat
        assert flatten(parse(cls, unflatten(flat))) == flat
    changed = parse(ControllerSettings, {'startup.ramp_s': 1.0, 'gains.m_d': [1.0] * 6})
    assert flatten(changed)['startup.ramp_s'] == 1.0
    assert parse(ControllerSettings, flatten(changed)) == changed


def test_unflatten_rejects_a_key_through_a_value() -> None:
    with pytest.raises(ConfigError, match='nested mapping'):
        unflatten({'a': 1, 'a.b': 2})
