"""Declare, validate and describe a node's parameters from its schema (the rclpy side).

:class:`ParameterTable` declares every parameter of a
:class:`~dobhsmic.nodes.parameters.ParameterSchema` with a ``ParameterDescriptor``
(description with the unit, the constraints in words, ``FloatingPointRange`` /
``IntegerRange`` for inclusive bounds, read-only flag, the static type) and validates every
change in one ``on_set_parameters`` callback: each value by the schema, then the node's
typed configuration built from all values (so the rules of the core settings apply too). An
invalid value is rejected with its reason, at start-up (the node refuses to start) and at run
time (``ros2 param set`` reports it).

Types as rclpy delivers them: an integer given for a double (``-p desired_force_n:=-40``) and
an empty array (``[]``, or what ``ros2 param dump`` writes for one) are accepted. At start-up
each parameter is declared with dynamic typing, so such a value passes declaration, then
given its static type with the value converted (``set_descriptor``); at run time a pre-set
callback converts the same cases before rclpy's type check (and a list mixing integers and
decimals, which ``ros2 param set`` sends as a string). ``ros2 param get`` therefore always
shows the declared type.

A managed (lifecycle) node declares its parameters at construction with ``deferred=True``:
each value is still checked by the schema when it is set, the cross-field configuration is
built by :meth:`ParameterTable.check` at the configure transition (and dropped again by
:meth:`ParameterTable.defer` at cleanup), so a node can be given a whole new set of values
while it is unconfigured.
"""

from __future__ import annotations

from collections.abc import Callable
import sys
from typing import Any, Generic, TypeVar

from rcl_interfaces.msg import (
    FloatingPointRange,
    IntegerRange,
    ParameterDescriptor,
    SetParametersResult,
)
from rclpy.node import Node
from rclpy.parameter import Parameter

from dobhsmic.core.errors import ConfigError, DobhsmicError
from dobhsmic.nodes.parameters import ParameterSchema, ParameterSpec

ConfigT = TypeVar('ConfigT')

ROS_TYPES: dict[str, Parameter.Type] = {
    'bool': Parameter.Type.BOOL, 'int': Parameter.Type.INTEGER,
    'double': Parameter.Type.DOUBLE, 'string': Parameter.Type.STRING,
    'double_array': Parameter.Type.DOUBLE_ARRAY, 'string_array': Parameter.Type.STRING_ARRAY}


def ros_value(spec: ParameterSpec, value: Any) -> Any:
    """A coerced value in the Python type rclpy stores for ``spec``'s ROS type."""
    return list(value) if spec.is_array else value


def descriptor(spec: ParameterSpec, *, final: bool = True) -> ParameterDescriptor:
    """The ROS descriptor of ``spec`` (``final=False``: dynamic and writable, to declare).

    Args:
        spec: The parameter.
        final: The descriptor it keeps (static type, read-only flag) or the declaration one.

    Returns:
        The descriptor.
    """
    unit = f' [{spec.unit}]' if spec.unit else ''
    desc = ParameterDescriptor(name=spec.name, description=spec.description + unit,
                               additional_constraints=spec.constraints(),
                               read_only=spec.read_only and final)
    if final:
        desc.type = ROS_TYPES[spec.type].value
    else:
        desc.dynamic_typing = True
    low, high = spec.range()
    if spec.type == 'double' and (low is not None or high is not None):
        desc.floating_point_range = [FloatingPointRange(
            from_value=float(-sys.float_info.max if low is None else low),
            to_value=float(sys.float_info.max if high is None else high), step=0.0)]
    if spec.type == 'int' and (low is not None or high is not None):
        desc.integer_range = [IntegerRange(from_value=int(-2**62 if low is None else low),
                                           to_value=int(2**62 if high is None else high),
                                           step=1)]
    return desc


def _mixed_list(text: str) -> Any:
    """``'[1, 0.5]'`` -> ``[1, 0.5]``: what ``ros2 param set`` sends for a mixed list.

    ros2cli types a YAML list as an integer or double array only when all its items have
    that type; ``[1, 10, 0.5]`` arrives as the string. Anything else stays the string (the
    type check then gives the reason).
    """
    import yaml

    try:
        value = yaml.safe_load(text)
    except yaml.YAMLError:
        return text
    if isinstance(value, list) and all(isinstance(v, (int, float)) and not isinstance(v, bool)
                                       for v in value):
        return value
    return text


class ParameterTable(Generic[ConfigT]):
    """Declares a node's parameters from its schema and keeps a typed configuration.

    ``build(values)`` turns ``{name: coerced value}`` into the node's frozen configuration,
    raising ``DobhsmicError``/``ValueError`` on cross-field problems. A change is accepted
    only if every value coerces and ``build`` succeeds; then ``on_change(config, changed)``
    runs (after the parameters are stored).

    Args:
        node: The node to declare on.
        schema: Its parameter schema.
        build: Builds the typed configuration from all coerced values.
        on_change: Called with the new config and the names that changed at run time.
        deferred: Build the configuration at :meth:`check`, not now (a managed node).
    """

    def __init__(self, node: Node, schema: ParameterSchema,
                 build: Callable[[dict[str, Any]], ConfigT],
                 on_change: Callable[[ConfigT, set[str]], None] | None = None, *,
                 deferred: bool = False) -> None:
        self._node = node
        self.schema = schema
        self._specs = {s.name: s for s in schema}
        self._build = build
        self._on_change = on_change
        self._values: dict[str, Any] = schema.defaults()
        self._declaring = True
        self._pending: tuple[ConfigT, set[str]] | None = None
        node.add_pre_set_parameters_callback(self._convert)
        node.add_on_set_parameters_callback(self._on_set)
        node.add_post_set_parameters_callback(self._on_post_set)
        # One by one so a bad value names its parameter; the cross-field build runs once all
        # are declared. Declared dynamic (an int for a double passes), then made static.
        for spec in schema:
            node.declare_parameter(spec.name, ros_value(spec, spec.default),
                                   descriptor(spec, final=False))
            canonical = Parameter(spec.name, ROS_TYPES[spec.type],
                                  ros_value(spec, self._values[spec.name]))
            node.set_descriptor(spec.name, descriptor(spec),
                                canonical.get_parameter_value())
        self._declaring = False
        self.deferred = deferred
        self._config: ConfigT | None = None if deferred else self._build(dict(self._values))

    @property
    def config(self) -> ConfigT:
        """The typed configuration (raises ``ConfigError`` while deferred)."""
        if self._config is None:
            raise ConfigError('parameters: expected a configured node, got an unconfigured '
                              'one (configure it first)')
        return self._config

    @config.setter
    def config(self, value: ConfigT) -> None:
        self._config = value

    def check(self) -> ConfigT:
        """Build the configuration from the current values; end the deferral.

        Raises:
            DobhsmicError, ValueError: When the values do not make a configuration (the
                node stays unconfigured).
        """
        if self._config is None or self.deferred:
            self._config = self._build(dict(self._values))
            self.deferred = False
        return self._config

    def defer(self) -> None:
        """Drop the configuration: later sets are checked by the schema only (cleanup)."""
        self.deferred = True
        self._config = None

    @property
    def values(self) -> dict[str, Any]:
        """A copy of the current coerced parameter values."""
        return dict(self._values)

    def _convert(self, params: list[Parameter]) -> list[Parameter]:
        """Pre-set: integers for doubles, empty arrays of any type -> the declared type."""
        out = []
        for p in params:
            spec = self._specs.get(p.name)
            if spec is not None and p.type_ != ROS_TYPES[spec.type]:
                value = p.value
                if spec.is_array and p.type_ == Parameter.Type.STRING:
                    value = _mixed_list(value)
                try:  # only the type: the on-set callback applies the rules with a reason
                    p = Parameter(p.name, ROS_TYPES[spec.type],
                                  ros_value(spec, spec.convert(value)))
                except ValueError:
                    pass  # no such form: rclpy's type check gives the reason
            out.append(p)
        return out

    def _on_set(self, params: list[Parameter]) -> SetParametersResult:
        new_values = dict(self._values)
        changed: set[str] = set()
        for p in params:
            spec = self._specs.get(p.name)
            if spec is None:
                continue  # e.g. use_sim_time, handled by rclpy
            try:
                new_values[p.name] = spec.coerce(p.value)
            except ValueError as exc:
                return SetParametersResult(successful=False, reason=str(exc))
            changed.add(p.name)
        if not self._declaring and not self.deferred and changed:
            try:
                config = self._build(dict(new_values))
            except (DobhsmicError, ValueError) as exc:
                return SetParametersResult(successful=False, reason=str(exc))
            self._pending = (config, changed)
        self._values = new_values
        return SetParametersResult(successful=True)

    def _on_post_set(self, params: list[Parameter]) -> None:
        if self._pending is None:
            return
        config, changed = self._pending
        self._pending = None
        self.config = config
        if self._on_change is not None:
            self._on_change(config, changed)
