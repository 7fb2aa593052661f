"""The observer node loads and hot-reloads its compensation table (``compensation_file``).

A table set at run time replaces the running observer's table with its state kept; a file
that is missing, unreadable or made for another number of joints is refused with the reason
(the parameter keeps its value and the observer its table).
"""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest

pytest.importorskip('rclpy')
from rclpy.parameter import Parameter  # noqa: E402

from dobhsmic.core.observer import TorqueCompensation  # noqa: E402


@pytest.fixture
def observer(context: Any) -> Iterator[Any]:
    from dobhsmic.nodes.disturbance_observer_node import DisturbanceObserverNode

    node = DisturbanceObserverNode(context=context)
    yield node
    node.destroy_node()


def _set(node: Any, value: str) -> Any:
    return node.set_parameters([Parameter('compensation_file', value=value)])[0]


def test_a_table_is_hot_loaded_with_the_observer_state_kept(observer: Any,
                                                            tmp_path: Path) -> None:
    tau = np.array([0.1, -0.2, 0.3, 0.0, 0.05, -0.01])
    file = TorqueCompensation.constant(tau).save(tmp_path / 'table6.npz')
    running = observer.observer
    result = _set(observer, str(file))
    assert result.successful, result.reason
    assert observer.observer is running                      # state kept: same observer
    np.testing.assert_array_equal(observer.observer.compensation.torque(np.zeros(6)), tau)
    assert _set(observer, '').successful
    assert observer.observer is running and observer.observer.compensation is None


@pytest.mark.parametrize('case, reason', [
    ('joints', 'compensation_file: expected a table of 6 joints, got 7'),
    ('missing', 'expected an existing file, got missing path'),
    ('garbage', 'expected'),
])
def test_a_bad_table_is_refused_and_the_old_one_kept(observer: Any, tmp_path: Path,
                                                     case: str, reason: str) -> None:
    good = TorqueCompensation.constant(np.full(6, 0.2)).save(tmp_path / 'good.npz')
    assert _set(observer, str(good)).successful
    if case == 'joints':
        bad = TorqueCompensation.constant(np.zeros(7)).save(tmp_path / 'table7.npz')
    elif case == 'missing':
        bad = tmp_path / 'nowhere.npz'
    else:
        bad = tmp_path / 'garbage.npz'
        bad.write_bytes(b'not a table')
    result = _set(observer, str(bad))
    assert not result.successful and reason in result.reason
    assert observer.get_parameter('compensation_file').value == str(good)
    np.testing.assert_array_equal(observer.observer.compensation.torque(np.zeros(6)),
                                  np.full(6, 0.2))
