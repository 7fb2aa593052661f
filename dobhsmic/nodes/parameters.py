"""Parameter schemas of the nodes: one ``<node>_parameters.yaml`` each (no rclpy needed).

The format follows generate_parameter_library's ``*_parameters.yaml``: under the node name,
a nested mapping whose leaves are parameters (a namespace level gives the dotted name,
``startup: {ramp_s: {...}}`` is ``startup.ramp_s``). Each parameter has

* ``type``: ``bool``, ``int``, ``double``, ``string``, ``double_array`` or ``string_array``;
* ``description`` and ``unit`` (``''`` for none);
* ``default_value`` - only for parameters the node alone uses; a parameter that is a field
  of the node's core settings (:mod:`dobhsmic.core.builder`) takes the dataclass default,
  the one place it is written (a schema repeating it is rejected);
* ``read_only`` (default false): settable only at start-up;
* ``validation``: ``bounds<>: [lo, hi]``, ``gt<>``, ``gt_eq<>``, ``lt<>``, ``lt_eq<>``,
  ``one_of<>: [...]``, ``fixed_size<>: n``, ``size_one_of<>: [0, n]``,
  ``element_bounds<>: [lo, hi]``, ``lower_element_bounds<>: lo``, ``element_gt<>: lo``,
  ``unique<>: []``, ``not_empty<>: []``.

:meth:`ParameterSpec.coerce` turns what rclpy hands over into the Python value (float,
int, bool, str, tuple): an integer for a double becomes a float; arrays may arrive as lists
or ``array.array``; an empty array may arrive as ``None``, an empty byte/bool/integer array
(how ``[]`` comes back from ``ros2 param dump`` files); anything else that does not fit is a
``ValueError`` with an "expected X, got Y" reason.
"""

from __future__ import annotations

import array
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass
import math
from pathlib import Path
from typing import Any

import numpy as np

from dobhsmic.core.errors import ConfigError, describe, require
from dobhsmic.core.paths import read_yaml

TYPES = ('bool', 'int', 'double', 'string', 'double_array', 'string_array')
VALIDATORS = ('bounds<>', 'gt<>', 'gt_eq<>', 'lt<>', 'lt_eq<>', 'one_of<>', 'fixed_size<>',
              'size_one_of<>', 'element_bounds<>', 'lower_element_bounds<>', 'element_gt<>',
              'unique<>', 'not_empty<>')
KEYS = {'type', 'description', 'unit', 'default_value', 'read_only', 'validation'}
_ARRAYS = (list, tuple, np.ndarray, array.array)
SCHEMA_DIR = Path(__file__).resolve().parent


@dataclass(frozen=True)
class ParameterSpec:
    """One parameter of a schema.

    Attributes:
        name: Dotted parameter name.
        type: One of :data:`TYPES`.
        default: The default (coerced Python value).
        description: What it is.
        unit: Its unit ('' for none).
        read_only: Settable only at start-up.
        validation: ``(validator, argument)`` pairs.
        from_settings: The default comes from the core settings dataclass.
    """

    name: str
    type: str
    default: Any
    description: str
    unit: str = ''
    read_only: bool = False
    validation: tuple[tuple[str, Any], ...] = ()
    from_settings: bool = False

    @property
    def is_array(self) -> bool:
        """True for ``double_array`` and ``string_array``."""
        return self.type.endswith('_array')

    @property
    def allows_empty(self) -> bool:
        """True when an empty array is a valid value."""
        rules = dict(self.validation)
        if 'fixed_size<>' in rules or 'not_empty<>' in rules:
            return False
        return 'size_one_of<>' not in rules or 0 in rules['size_one_of<>']

    def coerce(self, value: Any) -> Any:
        """Return ``value`` as this parameter's Python value, validated.

        Args:
            value: As rclpy, a YAML file or a caller provides it.

        Returns:
            float, int, bool, str or a tuple of floats / strings.

        Raises:
            ValueError: With an "expected X, got Y" reason.
        """
        out = self.convert(value)
        self._validate(out)
        return out

    def convert(self, value: Any) -> Any:
        """Return ``value`` in this parameter's Python type (no validation rules applied).

        Raises:
            ValueError: When the value has no such form.
        """
        if self.is_array:
            out: Any = self._coerce_array(value)
        elif self.type == 'double':
            if isinstance(value, bool) or not isinstance(value, (int, float, np.number)):
                raise ValueError(f'{self.name}: expected a number, got {describe(value)}')
            out = float(value)
            if not math.isfinite(out):
                raise ValueError(f'{self.name}: expected a finite number, got {out!r}')
        elif self.type == 'int':
            if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
                raise ValueError(f'{self.name}: expected an integer, got {describe(value)}')
            out = int(value)
        elif self.type == 'bool':
            if not isinstance(value, bool):
                raise ValueError(f'{self.name}: expected true or false, got {describe(value)}')
            out = value
        elif not isinstance(value, str):
            raise ValueError(f'{self.name}: expected a string, got {describe(value)}')
        else:
            out = value
        return out

    def _coerce_array(self, value: Any) -> tuple[Any, ...]:
        if value is None or (isinstance(value, (bytes, bytearray)) and not value):
            value = ()
        if not isinstance(value, _ARRAYS):
            raise ValueError(f'{self.name}: expected a list, got {describe(value)}')
        items = list(value)
        if not items:
            return ()
        if self.type == 'string_array':
            if not all(isinstance(v, str) for v in items):
                raise ValueError(f'{self.name}: expected strings, got {describe(items)}')
            return tuple(items)
        floats = []
        for v in items:
            if isinstance(v, (bool, np.bool_)) or not isinstance(v, (int, float, np.number)):
                raise ValueError(f'{self.name}: expected numbers, got {describe(items)}')
            floats.append(float(v))
        if not all(map(math.isfinite, floats)):
            raise ValueError(f'{self.name}: expected finite numbers, got {floats}')
        return tuple(floats)

    def _validate(self, value: Any) -> None:
        for rule, arg in self.validation:
            reason = _check(rule, arg, value)
            if reason:
                raise ValueError(f'{self.name}: expected {reason}, got {describe(value)}')

    def constraints(self) -> str:
        """The validation rules in words (descriptor and README)."""
        return '; '.join(_describe_rule(rule, arg) for rule, arg in self.validation)

    def range(self) -> tuple[float | None, float | None]:
        """Inclusive ``(low, high)`` of a scalar from ``bounds<>``/``gt_eq<>``/``lt_eq<>``."""
        rules = dict(self.validation)
        low, high = rules.get('bounds<>', (None, None))
        low = rules.get('gt_eq<>', low)
        high = rules.get('lt_eq<>', high)
        return low, high


def _check(rule: str, arg: Any, value: Any) -> str:
    """'' when ``value`` satisfies ``rule``, else the expectation in words."""
    ok = True
    if rule == 'bounds<>':
        ok = arg[0] <= value <= arg[1]
    elif rule == 'gt<>':
        ok = value > arg
    elif rule == 'gt_eq<>':
        ok = value >= arg
    elif rule == 'lt<>':
        ok = value < arg
    elif rule == 'lt_eq<>':
        ok = value <= arg
    elif rule == 'one_of<>':
        ok = value in arg
    elif rule == 'fixed_size<>':
        ok = len(value) == arg
    elif rule == 'size_one_of<>':
        ok = len(value) in arg
    elif rule == 'element_bounds<>':
        ok = all(arg[0] <= v <= arg[1] for v in value)
    elif rule == 'lower_element_bounds<>':
        ok = all(v >= arg for v in value)
    elif rule == 'element_gt<>':
        ok = all(v > arg for v in value)
    elif rule == 'unique<>':
        ok = len(set(value)) == len(value)
    elif rule == 'not_empty<>':
        ok = len(value) > 0
    return '' if ok else _describe_rule(rule, arg)


def _describe_rule(rule: str, arg: Any) -> str:
    texts = {
        'bounds<>': lambda a: f'a value in [{a[0]:g}, {a[1]:g}]',
        'gt<>': lambda a: f'a value > {a:g}', 'gt_eq<>': lambda a: f'a value >= {a:g}',
        'lt<>': lambda a: f'a value < {a:g}', 'lt_eq<>': lambda a: f'a value <= {a:g}',
        'one_of<>': lambda a: 'one of ' + ', '.join(str(v) for v in a),
        'fixed_size<>': lambda a: f'{a} values',
        'size_one_of<>': lambda a: ' or '.join(
            [f'{n} values' for n in a if n] + (['none'] if 0 in a else [])),
        'element_bounds<>': lambda a: f'every value in [{a[0]:g}, {a[1]:g}]',
        'lower_element_bounds<>': lambda a: f'every value >= {a:g}',
        'element_gt<>': lambda a: f'every value > {a:g}',
        'unique<>': lambda a: 'distinct values', 'not_empty<>': lambda a: 'a non-empty value',
    }
    return texts[rule](arg)


@dataclass(frozen=True)
class ParameterSchema:
    """All parameters of one node, in file order.

    Attributes:
        node: Node name (the top-level key of the file).
        parameters: The parameters.
        path: The schema file.
    """

    node: str
    parameters: tuple[ParameterSpec, ...]
    path: Path

    def __iter__(self) -> Iterator[ParameterSpec]:
        return iter(self.parameters)

    def __getitem__(self, name: str) -> ParameterSpec:
        for spec in self.parameters:
            if spec.name == name:
                return spec
        raise KeyError(name)

    @property
    def names(self) -> tuple[str, ...]:
        """The parameter names."""
        return tuple(p.name for p in self.parameters)

    def defaults(self) -> dict[str, Any]:
        """``{name: default}`` of every parameter."""
        return {p.name: p.default for p in self.parameters}

    def coerce(self, values: Mapping[str, Any]) -> dict[str, Any]:
        """Defaults overlaid with ``values`` (coerced); unknown names raise ConfigError."""
        unknown = sorted(set(values) - set(self.names))
        require(not unknown, ConfigError,
                f'{self.node}: expected parameters among {list(self.names)}, got unknown '
                f'{unknown}')
        out = self.defaults()
        for name, value in values.items():
            try:
                out[name] = self[name].coerce(value)
            except ValueError as exc:
                raise ConfigError(str(exc)) from exc
        return out


def load_schema(path: str | Path, settings_defaults: Mapping[str, Any] | None = None,
                ) -> ParameterSchema:
    """Read a ``<node>_parameters.yaml`` (module docstring).

    Args:
        path: The schema file, or a bare file name next to this module.
        settings_defaults: Flat defaults of the node's core settings
            (:func:`dobhsmic.core.settings.defaults`); a parameter without ``default_value``
            takes its default from here.

    Returns:
        The schema.

    Raises:
        ConfigError: On an unreadable file, unknown keys, types or validators, a parameter
            with no default or two.
    """
    file = Path(path)
    if not file.is_absolute() and not file.exists():
        file = SCHEMA_DIR / file
    raw = read_yaml(file, 'parameter schema')
    require(isinstance(raw, dict) and len(raw) == 1, ConfigError,
            f'{file}: expected one top-level key (the node name), got {describe(raw)}')
    node, tree = next(iter(raw.items()))
    settings = dict(settings_defaults or {})
    specs = [_spec(name, entry, settings, file) for name, entry in _leaves(tree)]
    return ParameterSchema(str(node), tuple(specs), file)


def _leaves(tree: Any, prefix: str = '') -> Iterator[tuple[str, dict[str, Any]]]:
    require(isinstance(tree, dict), ConfigError,
            f'{prefix or "schema"}: expected a mapping, got {describe(tree)}')
    for key, value in tree.items():
        name = f'{prefix}{key}'
        if isinstance(value, dict) and 'type' in value:
            yield name, value
        else:
            yield from _leaves(value, name + '.')


def _spec(name: str, entry: dict[str, Any], settings: Mapping[str, Any],
          file: Path) -> ParameterSpec:
    where = f'{file.name}: {name}'
    unknown = sorted(set(entry) - KEYS)
    require(not unknown, ConfigError, f'{where}: expected keys among {sorted(KEYS)}, got '
            f'unknown {unknown}')
    kind = entry['type']
    require(kind in TYPES, ConfigError, f'{where}: expected a type in {TYPES}, got {kind!r}')
    rules = entry.get('validation') or {}
    require(isinstance(rules, dict) and set(rules) <= set(VALIDATORS), ConfigError,
            f'{where}: expected validators among {VALIDATORS}, got {describe(rules)}')
    has_default = 'default_value' in entry
    require(has_default != (name in settings), ConfigError,
            f'{where}: expected a default_value only for a parameter outside the settings '
            f'(settings field: {name in settings}), got default_value: {has_default}')
    require(bool(entry.get('description')), ConfigError, f'{where}: expected a description')
    spec = ParameterSpec(name, kind, None, str(entry['description']),
                         str(entry.get('unit', '')), bool(entry.get('read_only', False)),
                         tuple((k, _plain(v)) for k, v in rules.items()), not has_default)
    raw_default = entry['default_value'] if has_default else settings[name]
    try:
        default = spec.coerce(raw_default)
    except ValueError as exc:
        raise ConfigError(f'{where}: default {describe(raw_default)} invalid: {exc}') from exc
    return ParameterSpec(spec.name, spec.type, default, spec.description, spec.unit,
                         spec.read_only, spec.validation, spec.from_settings)


def _plain(value: Any) -> Any:
    return tuple(value) if isinstance(value, list) else value


def markdown_table(schema: ParameterSchema, settings_name: str = '') -> str:
    """The schema as a Markdown table (the README's parameter tables are generated by it).

    Args:
        schema: The schema.
        settings_name: Where the ``*`` defaults come from (named in the heading line).

    Returns:
        The table, one parameter per row.
    """
    lines = ['| parameter | type | default | unit | description | constraints |',
             '|---|---|---|---|---|---|']
    for p in schema:
        default = _format_default(p.default) + (' \\*' if p.from_settings else '')
        flags = '; read-only' if p.read_only else ''
        cells = [f'`{p.name}`', p.type, default, p.unit, p.description + flags, p.constraints()]
        lines.append('| ' + ' | '.join(c.replace('|', '\\|') if i > 2 else c
                                       for i, c in enumerate(cells)) + ' |')
    if settings_name and any(p.from_settings for p in schema):
        lines.append('')
        lines.append(f'\\* default defined by `{settings_name}`.')
    return '\n'.join(lines)


def _format_default(value: Any) -> str:
    if isinstance(value, tuple):
        return '`[' + ', '.join(_format_default(v).strip('`') for v in value) + ']`'
    if isinstance(value, float):
        short = f'{value:g}'
        return f'`{short}`' if float(short) == value else f'`{value!r}`'
    if isinstance(value, bool):
        return '`true`' if value else '`false`'
    if isinstance(value, str):
        return f"`'{value}'`" if value == '' else f'`{value}`'
    return f'`{value}`'


def settings_values(values: Mapping[str, Any], names: Sequence[str]) -> dict[str, Any]:
    """The entries of ``values`` that are settings fields (``names``)."""
    return {n: values[n] for n in names if n in values}
