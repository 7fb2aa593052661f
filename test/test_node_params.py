"""Parameter declaration and validation of the nodes (in-process, no other processes)."""

from __future__ import annotations

from collections.abc import Iterator
from typing import Any

import numpy as np
import pytest

rclpy = pytest.importorskip('rclpy')
from rclpy.exceptions import ParameterException  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402

from dobhsmic.core.errors import ConfigError  # noqa: E402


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


def test_observer_descriptors_have_descriptions(observer: Any) -> None:
    for name in ('gains_per_s', 'friction.coulomb_nm', 'model_file', 'dt_s'):
        desc = observer.describe_parameter(name)
        assert desc.description, name
    dt = observer.describe_parameter('dt_s')
    assert dt.description.endswith('[s]') and dt.additional_constraints == 'a value > 0'
    assert not dt.floating_point_range                      # > 0 has no inclusive range
    damping = observer.describe_parameter('jacobian_damping').floating_point_range[0]
    assert damping.from_value == 0.0
    assert observer.describe_parameter('model_file').read_only
    assert observer.describe_parameter('dt_s').type == Parameter.Type.DOUBLE.value


def test_observer_rejects_negative_gain_and_wrong_length(observer: Any) -> None:
    before = observer.observer.config.gains_per_s.copy()
    res = _set(observer, 'gains_per_s', [-1.0, 10.0, 5.0, 0.5, 1.0, 0.01])
    assert not res.successful and 'gains_per_s' in res.reason and '-1.0' in res.reason
    res = _set(observer, 'gains_per_s', [1.0, 10.0, 5.0])
    assert not res.successful and 'gains_per_s: expected 6 values' in res.reason \
        and 'got 3' in res.reason                         # one per joint of the model
    res = _set(observer, 'gains_per_s', [0.0, 10.0, 5.0, 0.5, 1.0, 0.01])  # core rule: > 0
    assert not res.successful and '> 0' in res.reason
    res = _set(observer, 'friction.coulomb_nm', [1.0] * 5)
    assert not res.successful
    np.testing.assert_array_equal(observer.params.config.settings.observer_config().gains_per_s,
                                  before)
    assert list(observer.get_parameter('gains_per_s').value) == []   # still the gain set's


def test_observer_accepts_valid_gain_change(observer: Any) -> None:
    res = _set(observer, 'gains_per_s', [2.0, 2.0, 2.0, 2.0, 2.0, 2.0])
    assert res.successful
    np.testing.assert_array_equal(observer.observer.config.gains_per_s, np.full(6, 2.0))


def test_observer_refuses_to_start_with_invalid_file_value(context: Any) -> None:
    from dobhsmic.nodes.disturbance_observer_node import DisturbanceObserverNode

    with pytest.raises(ConfigError, match='gains_per_s: expected 6 values'):
        DisturbanceObserverNode(context=context, parameter_overrides=[
            Parameter('gains_per_s', value=[1.0, 2.0])])
    with pytest.raises(ParameterException, match='every value > 0'):
        DisturbanceObserverNode(context=context, parameter_overrides=[
            Parameter('gains_per_s', value=[1.0, 2.0, 0.0, 1.0, 1.0, 1.0])])


def test_controller_rejects_negative_gain(controller: Any) -> None:
    res = _set(controller, 'gains.m_d', [-100.0, 100.0, 5.0, 100.0, 100.0, 100.0])
    assert not res.successful and 'm_d' in res.reason
    res = _set(controller, 'gains.c2', [0.001] * 4)
    assert not res.successful and 'expected 6 values or none' in res.reason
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


def test_an_integer_for_a_double_keeps_the_double_type(context: Any) -> None:
    """``-p desired_force_n:=-40`` (an integer) at start-up and at run time."""
    from dobhsmic.nodes.hsmic_controller_node import HsmicControllerNode

    node = HsmicControllerNode(context=context, parameter_overrides=[
        Parameter('desired_force_n', value=-40), Parameter('gains.m_d', value=[1, 2, 3, 4, 5, 6])])
    try:
        p = node.get_parameter('desired_force_n')
        assert p.type_ == Parameter.Type.DOUBLE and p.value == -40.0
        m_d = node.get_parameter('gains.m_d')
        assert m_d.type_ == Parameter.Type.DOUBLE_ARRAY and list(m_d.value) == [1, 2, 3, 4, 5, 6]
        assert node.params.config.controller.gain_set.hsmic.m_d == (1, 2, 3, 4, 5, 6)
        assert _set(node, 'desired_force_n', -55).successful
        p = node.get_parameter('desired_force_n')
        assert p.type_ == Parameter.Type.DOUBLE and p.value == -55.0
        assert node.params.config.controller.desired_force_n == -55.0
        res = _set(node, 'desired_force_n', 'strong')            # wrong type: a reason
        assert not res.successful and 'double' in res.reason.lower()
    finally:
        node.destroy_node()


def test_array_parameters_arrive_as_array_array(controller: Any) -> None:
    import array

    value = array.array('d', [50.0, 50.0, 5.0, 50.0, 50.0, 50.0])
    assert _set(controller, 'gains.m_d', value).successful
    assert controller.params.config.controller.gain_set.hsmic.m_d == tuple(value)
    msg = Parameter('gains.m_d', Parameter.Type.DOUBLE_ARRAY, list(value)).to_parameter_msg()
    from_msg = Parameter.from_parameter_msg(msg)                 # what the service delivers
    assert isinstance(from_msg.value, array.array)
    assert controller.set_parameters([from_msg])[0].successful


def test_empty_arrays_round_trip(controller: Any) -> None:
    """``[]`` as rclpy hands it back (not set, empty bool/byte arrays) stays an empty array."""
    assert _set(controller, 'gains.m_d', [1.0] * 6).successful
    for empty in (Parameter('gains.m_d', Parameter.Type.NOT_SET),
                  Parameter('gains.m_d', Parameter.Type.BOOL_ARRAY, []),
                  Parameter('gains.m_d', Parameter.Type.DOUBLE_ARRAY, [])):
        assert controller.set_parameters([empty])[0].successful
        p = controller.get_parameter('gains.m_d')                  # still declared, typed
        assert p.type_ == Parameter.Type.DOUBLE_ARRAY and list(p.value) == []
        assert controller.params.config.controller.gain_set.hsmic.m_d[0] == 100.0
    res = controller.set_parameters([Parameter('joint_names', Parameter.Type.NOT_SET)])[0]
    assert not res.successful                                 # not optional: never undeclared


def test_a_dumped_parameter_file_loads_back(tmp_path: Any) -> None:
    """Every parameter written like ``ros2 param dump`` does, read back by a fresh node."""
    import yaml

    from dobhsmic.nodes.hsmic_controller_node import HsmicControllerNode

    ctx = rclpy.Context()
    rclpy.init(context=ctx)
    node = HsmicControllerNode(context=ctx, parameter_overrides=[
        Parameter('q_start', value=[0.0, 0.3, 0.5, 0.0, 0.8, 0.0]),
        Parameter('gains.epsilon', value=0.02)])
    dumped = {p: node.get_parameter(p).value for p in node.params.schema.names}
    node.destroy_node()
    ctx.try_shutdown()
    plain = {k: list(v) if not isinstance(v, (str, bool, int, float)) else v
             for k, v in dumped.items()}
    file = tmp_path / 'dump.yaml'
    file.write_text(yaml.safe_dump({'hsmic_controller': {'ros__parameters': plain}}))
    ctx = rclpy.Context()
    rclpy.init(context=ctx, args=['--ros-args', '--params-file', str(file)])
    try:
        again = HsmicControllerNode(context=ctx)
        for name, value in plain.items():
            p = again.get_parameter(name)
            got = list(p.value) if isinstance(value, list) else p.value
            assert got == value and type(got) is type(value), name
        assert again.params.values == node.params.values
        again.destroy_node()
    finally:
        ctx.try_shutdown()


def test_an_out_of_range_integer_is_rejected_for_its_range(controller: Any) -> None:
    res = _set(controller, 'desired_force_n', -500)            # an int, and out of range
    assert not res.successful and 'out of range' in res.reason and '-200' in res.reason
    assert controller.get_parameter('desired_force_n').type_ == Parameter.Type.DOUBLE
