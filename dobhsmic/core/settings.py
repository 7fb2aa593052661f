"""Typed settings from mappings: the one parser of configuration values.

Every configuration section of the package is a frozen dataclass that validates its values
in ``__post_init__``. :func:`parse` builds one from a mapping (a YAML section, the flat dotted
parameters of a ROS node, a scenario file) by the field type hints:

* a nested dataclass field takes a mapping (or an instance), dotted keys included
  (``'startup.ramp_s': 4.0`` is ``{'startup': {'ramp_s': 4.0}}``);
* ``float`` takes any real number (an integer becomes a float), never a bool; ``int`` an
  integer; ``bool`` true or false; ``str`` a string;
* ``tuple[X, ...]`` (or a fixed-length tuple) takes a list, tuple, numpy or ``array.array``
  sequence and converts each item; ``X | None`` also takes None;
* any other annotation (``ArrayLike``, ``Any``) is passed on for ``__post_init__`` to check.

An unknown key is rejected with the dotted path of the key ("controller.desired_forc_n:
expected one of type, force_source, ..., got 'desired_forc_n'"), missing required ones are
reported, and every type error names the dotted path of the value. :func:`flatten` is the
inverse used to hand settings to ROS nodes; :func:`defaults` gives the flat defaults of a
settings class (the one place they are written is the dataclass).
"""

from __future__ import annotations

import array
from collections.abc import Collection, Mapping
import dataclasses
import math
import types
import typing
from typing import Any, TypeVar, Union

import numpy as np
from numpy.typing import ArrayLike

from dobhsmic.core.errors import ConfigError, describe, require

T = TypeVar('T')
SEQUENCES = (list, tuple, np.ndarray, array.array)


def unflatten(mapping: Mapping[str, Any]) -> dict[str, Any]:
    """Turn dotted keys (``'startup.ramp_s'``, as ROS parameters are) into nested dicts.

    Only the keys are split; a mapping value is merged in as it is (its own keys are split
    when the section it belongs to is parsed), so the keys of a free-form mapping field are
    never touched.

    Args:
        mapping: Keys with or without dots.

    Returns:
        A new nested dictionary (the input is not modified).

    Raises:
        ConfigError: When a key runs through a value that is not a mapping.
    """
    out: dict[str, Any] = {}
    for key, value in mapping.items():
        parts = str(key).split('.')
        node = out
        for part in parts[:-1]:
            child = node.get(part)
            if child is None:
                child = node[part] = {}
            elif isinstance(child, Mapping) and not isinstance(child, dict):
                child = node[part] = dict(child)
            require(isinstance(child, dict), ConfigError,
                    f'{key}: expected a nested mapping under {part!r}, got {describe(child)}')
            node = child
        leaf = parts[-1]
        if isinstance(value, Mapping) and isinstance(node.get(leaf), dict):
            node[leaf].update(value)
        else:
            node[leaf] = dict(value) if isinstance(value, Mapping) else value
    return out


def init_fields(cls: type) -> list[dataclasses.Field[Any]]:
    """The constructor fields of a settings dataclass (private and ``init=False`` ones out)."""
    return [f for f in dataclasses.fields(cls) if f.init and not f.name.startswith('_')]


def parse(cls: type[T], mapping: Mapping[str, Any] | T, section: str = '', *,
          exclude: Collection[str] = (), label: str = '') -> T:
    """Build the settings dataclass ``cls`` from a (nested or dotted) mapping.

    Args:
        cls: A dataclass type.
        mapping: Its values by field name (missing fields keep their defaults), or an
            instance (returned as is).
        section: Dotted path of this section, for messages ('' at the top level).
        exclude: Fields that may not be given (the caller sets them afterwards).
        label: Name of the top-level mapping in messages (default: the class name).

    Returns:
        The validated instance.

    Raises:
        ConfigError: On unknown or missing keys, wrong types or values ``cls`` rejects.
    """
    if isinstance(mapping, cls):
        return mapping
    name = section or label or cls.__name__
    require(isinstance(mapping, Mapping), ConfigError,
            f'{name}: expected a mapping, got {describe(mapping)}')
    data = unflatten(typing.cast(Mapping[str, Any], mapping))
    fields = [f for f in init_fields(cls) if f.name not in exclude]
    names = [f.name for f in fields]
    hints = typing.get_type_hints(cls)
    kwargs: dict[str, Any] = {}
    for key, value in data.items():
        path = f'{section}.{key}' if section else str(key)
        require(key in names, ConfigError,
                f'{path}: expected one of {", ".join(names)}, got {key!r}')
        kwargs[key] = convert(path, value, hints[key])
    missing = [f.name for f in fields if f.name not in kwargs
               and f.default is dataclasses.MISSING
               and f.default_factory is dataclasses.MISSING]
    require(not missing, ConfigError, f'{name}: expected keys {", ".join(missing)}, got none')
    try:
        return cls(**kwargs)
    except TypeError as exc:
        raise ConfigError(f'{name}: expected valid values, got {exc}') from exc


def convert(path: str, value: Any, hint: Any) -> Any:
    """Type-check and convert one value against a field type hint (module docstring).

    Args:
        path: Dotted name for messages.
        value: The raw value.
        hint: The field's type hint.

    Returns:
        The converted value.

    Raises:
        ConfigError: When the value does not fit the hint.
    """
    if hint is ArrayLike or hint is Any:
        return value
    origin = typing.get_origin(hint)
    if origin in (Union, types.UnionType):
        options = [o for o in typing.get_args(hint) if o is not type(None)]
        if value is None and len(options) < len(typing.get_args(hint)):
            return None
        errors = []
        for option in options:
            try:
                return convert(path, value, option)
            except ConfigError as exc:
                errors.append(str(exc))
        raise ConfigError(errors[0] if errors else f'{path}: expected a value, got None')
    if dataclasses.is_dataclass(hint) and isinstance(hint, type):
        return parse(hint, value, path)
    if hint is bool:
        require(isinstance(value, (bool, np.bool_)), ConfigError,
                f'{path}: expected true or false, got {describe(value)}')
        return bool(value)
    if hint is int:
        require(isinstance(value, (int, np.integer)) and not isinstance(value, bool),
                ConfigError, f'{path}: expected an integer, got {describe(value)}')
        return int(value)
    if hint is float:
        ok = isinstance(value, (int, float, np.integer, np.floating)) and not isinstance(
            value, bool)
        require(ok and math.isfinite(float(value)), ConfigError,
                f'{path}: expected a finite number, got {describe(value)}')
        return float(value)
    if hint is str:
        require(isinstance(value, str), ConfigError,
                f'{path}: expected a string, got {describe(value)}')
        return value
    if origin is tuple:
        return _convert_tuple(path, value, typing.get_args(hint))
    if origin is not None and isinstance(origin, type) and issubclass(origin, Mapping):
        require(isinstance(value, Mapping), ConfigError,
                f'{path}: expected a mapping, got {describe(value)}')
        return dict(value)
    return value


def _convert_tuple(path: str, value: Any, args: tuple[Any, ...]) -> tuple[Any, ...]:
    require(isinstance(value, SEQUENCES), ConfigError,
            f'{path}: expected a list, got {describe(value)}')
    items = list(value)
    if len(args) == 2 and args[1] is Ellipsis:
        hints = [args[0]] * len(items)
    else:
        require(len(items) == len(args), ConfigError,
                f'{path}: expected {len(args)} values, got {len(items)}')
        hints = list(args)
    return tuple(convert(f'{path}[{i}]', v, h) for i, (v, h) in enumerate(zip(items, hints)))


def flatten(settings: Any, prefix: str = '') -> dict[str, Any]:
    """The flat dotted form of a settings instance (plain Python values, lists for arrays).

    Args:
        settings: A settings dataclass instance.
        prefix: Dotted prefix of its keys.

    Returns:
        ``{'startup.ramp_s': 4.0, ...}`` over every constructor field, recursively.
    """
    out: dict[str, Any] = {}
    for f in init_fields(type(settings)):
        key = f'{prefix}{f.name}'
        value = getattr(settings, f.name)
        if dataclasses.is_dataclass(value) and not isinstance(value, type):
            out.update(flatten(value, key + '.'))
        else:
            out[key] = plain(value)
    return out


def defaults(cls: type) -> dict[str, Any]:
    """The flat dotted defaults of a settings class whose fields all have defaults."""
    return flatten(cls())


def plain(value: Any) -> Any:
    """A value as plain YAML-able Python: arrays and tuples become lists of floats/str."""
    if isinstance(value, np.ndarray):
        return [float(v) for v in value.reshape(-1)]
    if isinstance(value, (tuple, list)):
        return [plain(v) for v in value]
    if isinstance(value, np.floating):
        return float(value)
    if isinstance(value, np.integer):
        return int(value)
    return value
