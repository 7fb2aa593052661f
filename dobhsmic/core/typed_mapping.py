"""Frozen dataclasses from plain mappings (YAML), checked against the field types.

:func:`dataclass_from_mapping` builds a dataclass from a mapping: unknown keys, missing
required keys and values of the wrong type are rejected with "expected X, got Y"
:class:`ConfigError` messages that name the dotted path of the value. Nested dataclasses,
``X | None``, ``tuple[T, ...]``, ``Mapping[str, Any]``, ``bool``, ``int``, ``float`` (finite)
and ``str`` fields are supported; value ranges are checked by the dataclass itself
(``__post_init__``).
"""

from __future__ import annotations

from collections.abc import Collection, Mapping
import dataclasses
import math
import types
import typing
from typing import Any, Union

from dobhsmic.core.errors import ConfigError, describe, require


def convert_value(path: str, value: Any, hint: Any) -> Any:
    """Type-check and convert ``value`` against a dataclass field type ``hint``.

    Args:
        path: Dotted path of the value (for messages).
        value: The plain value.
        hint: The field's resolved type.

    Returns:
        The converted value (a nested dataclass, a tuple, a float, ...).

    Raises:
        ConfigError: When the value does not have the expected type.
    """
    origin = typing.get_origin(hint)
    if origin in (Union, types.UnionType):
        return _convert_union(path, value, typing.get_args(hint))
    if dataclasses.is_dataclass(hint) and isinstance(hint, type):
        require(isinstance(value, Mapping), ConfigError,
                f'{path}: expected a mapping, got {describe(value)}')
        return dataclass_from_mapping(hint, value, path)
    if hint is bool:
        require(isinstance(value, bool), ConfigError,
                f'{path}: expected true or false, got {describe(value)}')
        return value
    if hint is int:
        require(isinstance(value, int) and not isinstance(value, bool), ConfigError,
                f'{path}: expected an integer, got {describe(value)}')
        return int(value)
    if hint is float:
        ok = isinstance(value, (int, float)) and not isinstance(value, bool)
        require(ok and math.isfinite(float(value)), ConfigError,
                f'{path}: expected a finite number, got {describe(value)}')
        return float(value)
    if hint is str:
        require(isinstance(value, str), ConfigError,
                f'{path}: expected a string, got {describe(value)}')
        return value
    if origin is tuple:
        require(isinstance(value, (list, tuple)), ConfigError,
                f'{path}: expected a list, got {describe(value)}')
        item_hint = typing.get_args(hint)[0]
        return tuple(convert_value(f'{path}[{i}]', v, item_hint) for i, v in enumerate(value))
    if origin is not None and issubclass(origin, Mapping):
        require(isinstance(value, Mapping), ConfigError,
                f'{path}: expected a mapping, got {describe(value)}')
        return dict(value)
    raise ConfigError(f'{path}: unsupported field type {hint!r}')  # pragma: no cover


def _convert_union(path: str, value: Any, options: tuple[Any, ...]) -> Any:
    """The first option of ``X | Y | None`` that accepts ``value``."""
    if value is None and type(None) in options:
        return None
    errors = []
    for option in options:
        if option is type(None):
            continue
        try:
            return convert_value(path, value, option)
        except ConfigError as exc:
            errors.append(str(exc))
    raise ConfigError(errors[0] if errors else f'{path}: expected a value, got None')


def dataclass_from_mapping(cls: type, raw: Mapping[str, Any], prefix: str = '',
                           exclude: Collection[str] = (), label: str = '') -> Any:
    """Build dataclass ``cls`` from ``raw``, rejecting unknown keys and wrong types.

    Args:
        cls: The dataclass.
        raw: Plain values by field name.
        prefix: Dotted path of ``raw`` (for messages; '' at the top level).
        exclude: Fields that may not be given (set by the caller afterwards).
        label: Name of the top-level mapping in messages (default: the class name).

    Returns:
        The instance.

    Raises:
        ConfigError: On an unknown key, a missing required key or a wrong type.
    """
    hints = typing.get_type_hints(cls)
    fields = [f for f in dataclasses.fields(cls) if f.name not in exclude]
    names = [f.name for f in fields]
    kwargs: dict[str, Any] = {}
    for key, value in raw.items():
        path = f'{prefix}.{key}' if prefix else str(key)
        if key not in names:
            raise ConfigError(f'{path}: expected one of {", ".join(names)}, got {key!r}')
        kwargs[key] = convert_value(path, value, hints[key])
    missing = [f.name for f in fields if f.name not in kwargs
               and f.default is dataclasses.MISSING
               and f.default_factory is dataclasses.MISSING]
    require(not missing, ConfigError,
            f'{prefix or label or cls.__name__}: expected keys {", ".join(missing)}, got none')
    return cls(**kwargs)
