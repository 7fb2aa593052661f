"""Parameter declaration and validation of the nodes (in-process, no other processes)."""

from __future__ import annotations

from collections.abc import Iterator
from typing import Any

import numpy as np
import pytest

rclpy = pytest.importorskip('rclpy')
from rclpy.exceptions import ParameterException  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402

from dobhsmic.nodes.common import ParamSpec  # noqa: E402


@pytest.fixture
def observer(context: Any) -> Iterator[Any]:
    from dobhsmic.nodes.disturbance_observer_node import DisturbanceObserverNode

    node = DisturbanceObserverNode(context=context)
    yield node
    node.destroy_node()


@pytest.fixture
def controller(context: Any) -> Iterator[Any]:
    from dobhsmic.nodes.hsmic_controller_node import HsmicControllerNode

    node = HsmicControllerNode(context=context, parameter_overrides=[
        Parameter('startup.engage_delay_s', value=0.0),
        Parameter('startup.ramp_s', value=0.0)])
    yield node
    node.destroy_node()


def _set(node: Any, name: str, value: Any) -> Any:
    return node.set_parameters([Parameter(name, value=value)])[0]


def test_spec_coerce_rules() -> None:
    spec = ParamSpec('g', [1.0] * 6, 'gain', kind='float_array', length=6, low=0.0)
    assert spec.coerce([1, 2, 3, 4, 5, 6]) == (1.0, 2.0, 3.0, 4.0, 5.0, 6.0)
    with pytest.raises(ValueError, match='expected 6 values, got 5'):
        spec.coerce([1.0] * 5)
    with pytest.raises(ValueError, match='>= 0.0'):
        spec.coerce([-1.0] + [1.0] * 5)
    with pytest.raises(ValueError, match='finite'):
        spec.coerce([float('nan')] + [1.0] * 5)
    choice = ParamSpec('mode', 'a', 'mode', kind='str', choices=('a', 'b'))
    with pytest.raises(ValueError, match='one of'):
        choice.coerce('c')
    desc = spec.descriptor()
    assert desc.description == 'gain' and 'length 6' in desc.additional_constraints
    assert desc.floating_point_range[0].from_value == 0.0


def test_observer_descriptors_have_descriptions(observer: Any) -> None:
    for name in ('gains_per_s', 'friction.coulomb_nm', 'model_file', 'dt_s'):
        desc = observer.describe_parameter(name)
        assert desc.description, name
    assert observer.describe_parameter('dt_s').floating_point_range[0].from_value == 1e-5
    assert observer.describe_parameter('model_file').read_only


def test_observer_rejects_negative_gain_and_wrong_length(observer: Any) -> None:
    before = observer.params.config.observer.gains_per_s.copy()
    res = _set(observer, 'gains_per_s', [-1.0, 10.0, 5.0, 0.5, 1.0, 0.01])
    assert not res.successful and 'gains_per_s' in res.reason and '-1.0' in res.reason
    res = _set(observer, 'gains_per_s', [1.0, 10.0, 5.0])
    assert not res.successful and 'expected 6 values, got 3' in res.reason
    res = _set(observer, 'gains_per_s', [0.0, 10.0, 5.0, 0.5, 1.0, 0.01])  # core rule: > 0
    assert not res.successful and '> 0' in res.reason
    res = _set(observer, 'friction.coulomb_nm', [1.0] * 5)
    assert not res.successful
    np.testing.assert_array_equal(observer.params.config.observer.gains_per_s, before)
    assert list(observer.get_parameter('gains_per_s').value) == before.tolist()


def test_observer_accepts_valid_gain_change(observer: Any) -> None:
    res = _set(observer, 'gains_per_s', [2.0, 2.0, 2.0, 2.0, 2.0, 2.0])
    assert res.successful
    np.testing.assert_array_equal(observer.observer.config.gains_per_s, np.full(6, 2.0))


def test_observer_refuses_to_start_with_invalid_file_value(context: Any) -> None:
    from dobhsmic.nodes.disturbance_observer_node import DisturbanceObserverNode

    with pytest.raises(ParameterException, match='expected 6 values'):
        DisturbanceObserverNode(context=context, parameter_overrides=[
            Parameter('gains_per_s', value=[1.0, 2.0])])


def test_controller_rejects_negative_gain(controller: Any) -> None:
    res = _set(controller, 'gains.m_d', [-100.0, 100.0, 5.0, 100.0, 100.0, 100.0])
    assert not res.successful and 'm_d' in res.reason
    res = _set(controller, 'gains.c2', [0.001] * 4)
    assert not res.successful and 'expected 6 values, got 4' in res.reason
    res = _set(controller, 'desired_force_n', -500.0)
    assert not res.successful and '-200' in res.reason
    res = _set(controller, 'controller_type', 'pid')
    assert not res.successful and 'one of' in res.reason
    res = _set(controller, 'desired_force_n', 'strong')
    assert not res.successful
    assert controller.params.config.controller.desired_force_n == -40.0


def test_controller_gain_override_applies(controller: Any) -> None:
    res = _set(controller, 'gains.epsilon', 0.05)
    assert res.successful
    assert controller.params.config.controller.gain_set.hsmic.epsilon == 0.05


def _joint_state(stamp_ns: int, q: np.ndarray) -> Any:
    from sensor_msgs.msg import JointState

    msg = JointState()
    msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(stamp_ns, 10**9)
    msg.name = [f'joint_{i}' for i in range(1, 7)]
    msg.position = q.tolist()
    msg.velocity = [0.0] * 6
    msg.effort = [0.0] * 6
    return msg


def _wrench(stamp_ns: int, fz: float) -> Any:
    from geometry_msgs.msg import WrenchStamped

    msg = WrenchStamped()
    msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(stamp_ns, 10**9)
    msg.wrench.force.z = fz
    return msg


Q_TEST = np.array([0.0, 0.3, 0.5, 0.0, 0.8, 0.0])


def test_desired_force_change_takes_effect(controller: Any) -> None:
    states: list[list[float]] = []
    controller.pub_state.publish = lambda msg: states.append(list(msg.data))
    # ~/state is built only for a matched subscriber: pretend one.
    controller.pub_state.get_subscription_count = lambda: 1
    clock = controller.get_clock()

    def cycle() -> None:  # fresh stamps: inputs are never older than max_input_age_s
        stamp = clock.now().nanoseconds
        controller._on_wrench(_wrench(stamp, -40.0))
        controller._on_joint_state(_joint_state(stamp, Q_TEST))

    for _ in range(3):
        cycle()
    assert states[-1][0] == pytest.approx(0.0, abs=1e-9)  # -40 desired, -40 measured
    res = _set(controller, 'desired_force_n', -60.0)
    assert res.successful
    cycle()
    assert states[-1][0] == pytest.approx(-20.0, abs=1e-9)  # e_f = F_d - F_hat
    assert states[-1][13] in (1.0, 2.0)  # ramp or active: the controller ran


def test_bridge_rejects_invalid_mode(context: Any) -> None:
    from sim_bridge.servo_bridge_node import ServoBridgeNode

    with pytest.raises(ParameterException, match='one of'):
        ServoBridgeNode(context=context, parameter_overrides=[
            Parameter('mode', value='fast')])
