"""``ros2 param set|get|dump`` and ``--params-file`` through the nodes' parameter services.

The ros2 CLI is not installed here; these tests take the code paths it takes. ``ros2 param
set NODE NAME TEXT``: the value parsed from the command-line text by
``rclpy.parameter.get_parameter_value`` (``[1, 10, 5]`` is an integer array, ``-30`` an
integer), sent to the node's ``~/set_parameters`` service (``AsyncParameterClient``);
``ros2 param dump NODE``: ``~/list_parameters`` and ``~/get_parameters``, each value through
``parameter_value_to_python``, nested at the dots, ``yaml.dump(default_flow_style=False)``;
a fresh node then starts from that file (``--ros-args --params-file``).
"""

from __future__ import annotations

from collections.abc import Iterator
import threading
import time
from typing import Any

import pytest
import yaml

rclpy = pytest.importorskip('rclpy')
from rcl_interfaces.msg import Parameter as ParameterMsg, ParameterType  # noqa: E402
from rclpy.parameter import get_parameter_value, parameter_value_to_python  # noqa: E402
from rclpy.parameter_client import AsyncParameterClient  # noqa: E402

TIMEOUT_S = 20.0
NODES = ('disturbance_observer', 'hsmic_controller')


def _node_class(name: str) -> Any:
    if name == 'disturbance_observer':
        from dobhsmic.nodes.disturbance_observer_node import DisturbanceObserverNode
        return DisturbanceObserverNode
    from dobhsmic.nodes.hsmic_controller_node import HsmicControllerNode
    return HsmicControllerNode


class Cli:
    """A node under test spun in a thread, and a client node doing what ``ros2 param`` does."""

    def __init__(self, name: str, args: list[str] | None = None) -> None:
        self.context = rclpy.Context()
        rclpy.init(context=self.context, args=args)
        self.node = _node_class(name)(context=self.context)
        self.cli = rclpy.create_node('ros2cli_param_test', context=self.context)
        self.client = AsyncParameterClient(self.cli, name)
        self.executor = rclpy.executors.SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.executor.add_node(self.cli)
        self._thread = threading.Thread(target=self._spin, daemon=True)
        self._thread.start()
        assert self.client.wait_for_services(timeout_sec=TIMEOUT_S)

    def _spin(self) -> None:
        try:
            while self.context.ok():
                self.executor.spin_once(timeout_sec=0.05)
        except rclpy.executors.ExternalShutdownException:
            pass  # closed

    def _wait(self, future: Any) -> Any:
        deadline = time.monotonic() + TIMEOUT_S
        while not future.done():
            assert time.monotonic() < deadline, 'the parameter service did not answer'
            time.sleep(0.01)
        return future.result()

    def set(self, name: str, text: str) -> Any:
        """``ros2 param set NODE name text``: the SetParametersResult."""
        msg = ParameterMsg(name=name, value=get_parameter_value(string_value=text))
        return self._wait(self.client.set_parameters([msg])).results[0]

    def get(self, name: str) -> tuple[int, Any]:
        """``ros2 param get NODE name``: (ParameterType, Python value)."""
        value = self._wait(self.client.get_parameters([name])).values[0]
        return value.type, parameter_value_to_python(value)

    def dump(self) -> str:
        """``ros2 param dump NODE``: the YAML text."""
        names = sorted(self._wait(self.client.list_parameters()).result.names)
        values = self._wait(self.client.get_parameters(names)).values
        params: dict[str, Any] = {}
        for name, value in zip(names, values):
            *path, leaf = name.split('.')
            level = params
            for key in path:
                level = level.setdefault(key, {})
            level[leaf] = parameter_value_to_python(value)
        return yaml.dump({self.node.get_name(): {'ros__parameters': params}},
                         default_flow_style=False)

    def close(self) -> None:
        self.context.try_shutdown()
        self._thread.join(5.0)
        self.executor.shutdown()
        self.node.destroy_node()
        self.cli.destroy_node()


@pytest.fixture(params=NODES)
def cli(request: pytest.FixtureRequest) -> Iterator[Cli]:
    c = Cli(request.param)
    yield c
    c.close()


def _text(values: list[Any], *, integral: bool) -> str:
    """A list as a user types it: ``[1, 10, 5]`` (integral) or ``[1.0, 10.0, 5.0]``."""
    if integral:
        return '[' + ', '.join(str(int(v)) if float(v).is_integer() else repr(v)
                               for v in values) + ']'
    return '[' + ', '.join(repr(float(v)) for v in values) + ']'


def test_every_writable_array_parameter_is_set_like_ros2_param_set(cli: Cli) -> None:
    checked = 0
    for spec in cli.node.params.schema:
        if not spec.is_array or spec.read_only:
            continue
        type_id, current = cli.get(spec.name)
        want = (ParameterType.PARAMETER_DOUBLE_ARRAY if spec.type == 'double_array'
                else ParameterType.PARAMETER_STRING_ARRAY)
        assert type_id == want, spec.name
        texts = ([_text(current, integral=True), _text(current, integral=False)]
                 if spec.type == 'double_array' else [yaml.safe_dump(current).strip()])
        for text in texts:
            result = cli.set(spec.name, text)
            assert result.successful, (spec.name, text, result.reason)
            assert cli.get(spec.name) == (want, list(current)), (spec.name, text)
        checked += 1
    assert checked >= 3


def test_a_valid_gain_vector_typed_as_integers_is_accepted(cli: Cli) -> None:
    name = 'gains_per_s' if cli.node.get_name() == 'disturbance_observer' else 'gains.m_d'
    result = cli.set(name, '[1, 10, 5, 1, 1, 1]')
    assert result.successful, result.reason
    assert cli.get(name) == (ParameterType.PARAMETER_DOUBLE_ARRAY, [1.0, 10.0, 5.0, 1.0, 1.0,
                                                                    1.0])
    result = cli.set(name, '[1, 10]')
    assert not result.successful and 'expected 6' in result.reason


def test_a_list_mixing_integers_and_decimals_is_accepted(cli: Cli) -> None:
    """``ros2 param set NODE gains_per_s "[1, 10, 5, 0.5, 1, 0.01]"`` sends a string."""
    name = 'gains_per_s' if cli.node.get_name() == 'disturbance_observer' else 'gains.m_d'
    text = '[1, 10, 5, 0.5, 1, 0.01]'
    assert get_parameter_value(string_value=text).type == ParameterType.PARAMETER_STRING
    result = cli.set(name, text)
    assert result.successful, result.reason
    assert cli.get(name) == (ParameterType.PARAMETER_DOUBLE_ARRAY, [1.0, 10.0, 5.0, 0.5, 1.0,
                                                                    0.01])
    for bad in ('[1, 0.5, x]', 'fast'):  # still a string: refused with the type
        result = cli.set(name, bad)
        assert not result.successful and 'DOUBLE_ARRAY' in result.reason, result.reason


def test_dt_s_is_read_only(cli: Cli) -> None:
    before = cli.get('dt_s')
    result = cli.set('dt_s', '1.0')
    assert not result.successful and 'read-only' in result.reason
    assert cli.get('dt_s') == before


def test_desired_force_from_the_command_line() -> None:
    c = Cli('hsmic_controller')
    try:
        result = c.set('desired_force_n', '-30')            # an integer for a double
        assert result.successful, result.reason
        assert c.get('desired_force_n') == (ParameterType.PARAMETER_DOUBLE, -30.0)
        result = c.set('desired_force_n', '20.0')           # pulling: rejected
        assert not result.successful
        assert c.get('desired_force_n') == (ParameterType.PARAMETER_DOUBLE, -30.0)
        assert c.node.params.config.controller.desired_force_n == -30.0
    finally:
        c.close()


@pytest.mark.parametrize('name', NODES)
def test_a_dump_loads_back_as_params_file(name: str, tmp_path: Any) -> None:
    first = Cli(name)
    try:
        if name == 'hsmic_controller':
            assert first.set('desired_force_n', '-25').successful
            assert first.set('gains.m_d', '[50, 50, 5, 50, 50, 50]').successful
        else:
            assert first.set('gains_per_s', '[1, 10, 5, 1, 1, 1]').successful
        text = first.dump()
        values = first.node.params.values
    finally:
        first.close()
    file = tmp_path / 'dump.yaml'
    file.write_text(text)
    assert 'null' not in text
    again = Cli(name, args=['--ros-args', '--params-file', str(file)])
    try:
        assert again.node.params.values == values
    finally:
        again.close()
