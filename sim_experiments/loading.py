"""Reading scenarios: a YAML file or mapping, deep-merged ``--set dotted.key=value`` overrides.

:func:`load_scenario` reads a file (a path or a name under ``config/scenarios/``), applies the
overrides (:func:`apply_overrides`; values parsed as YAML) and validates the result into a
frozen :class:`sim_experiments.scenario.Scenario`; unknown keys, wrong types and invalid
values are ``ConfigError`` s that name the key.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
import copy
import dataclasses
from pathlib import Path
from typing import Any

import yaml

from dobhsmic.core.errors import ConfigError, describe, require
from dobhsmic.core.settings import parse
from sim_bridge.scene import read_scenario_file
from sim_experiments.scenario import Scenario


def parse_override(text: str) -> tuple[list[str], Any]:
    """Split one ``dotted.key=value`` override; the value is parsed as YAML.

    Args:
        text: For example ``'controller.desired_force_n=-60'``.

    Returns:
        The key path and the parsed value.

    Raises:
        ConfigError: When there is no ``=`` or the key is empty.
    """
    key, sep, raw = text.partition('=')
    key = key.strip()
    require(bool(sep) and bool(key) and all(key.split('.')), ConfigError,
            f'--set: expected dotted.key=value, got {text!r}')
    try:
        value = yaml.safe_load(raw) if raw.strip() else None
    except yaml.YAMLError as exc:
        raise ConfigError(f'--set {key}: expected a YAML value, got {raw!r}') from exc
    return key.split('.'), value


def apply_overrides(raw: dict[str, Any], overrides: Sequence[str]) -> dict[str, Any]:
    """Deep-merge ``dotted.key=value`` overrides into a scenario mapping (a copy).

    Args:
        raw: The scenario as read from YAML.
        overrides: ``dotted.key=value`` strings; later ones win.

    Returns:
        The merged mapping (unknown keys are rejected later, by validation).

    Raises:
        ConfigError: When a path runs through a non-mapping value.
    """
    merged = copy.deepcopy(raw)
    for text in overrides:
        path, value = parse_override(text)
        node = merged
        for depth, part in enumerate(path[:-1]):
            child = node.get(part)
            if child is None:
                child = {}
                node[part] = child
            require(isinstance(child, dict), ConfigError,
                    f'--set {".".join(path)}: expected {".".join(path[:depth + 1])} to be a '
                    f'section, got {describe(child)}')
            node = child
        if isinstance(value, dict) and isinstance(node.get(path[-1]), dict):
            node[path[-1]] = _deep_merge(node[path[-1]], value)
        else:
            node[path[-1]] = value
    return merged


def _deep_merge(base: dict[str, Any], extra: Mapping[str, Any]) -> dict[str, Any]:
    out = copy.deepcopy(base)
    for key, value in extra.items():
        if isinstance(value, Mapping) and isinstance(out.get(key), dict):
            out[key] = _deep_merge(out[key], value)
        else:
            out[key] = copy.deepcopy(value)
    return out


def scenario_from_dict(raw: Mapping[str, Any], overrides: Sequence[str] = (),
                       source_file: str = '') -> Scenario:
    """Validate a scenario mapping (after deep-merging ``overrides``).

    Args:
        raw: The scenario mapping.
        overrides: ``dotted.key=value`` strings.
        source_file: Recorded in the result.

    Returns:
        The validated scenario.

    Raises:
        ConfigError: On unknown keys ("expected one of ..., got ..."), wrong types or values.
    """
    require(isinstance(raw, Mapping), ConfigError,
            f'scenario: expected a mapping, got {describe(raw)}')
    merged = apply_overrides(dict(raw), overrides)
    scenario = parse(Scenario, merged, exclude=('source_file',), label='scenario')
    return dataclasses.replace(scenario, source_file=source_file)


def load_scenario(path: str | Path, overrides: Sequence[str] = ()) -> Scenario:
    """Load and validate a scenario file with ``dotted.key=value`` overrides.

    Args:
        path: Scenario YAML path or a name under ``config/scenarios/`` (``'exp3'``).
        overrides: For example ``['controller.desired_force_n=-60', 'seed=3']``.

    Returns:
        The validated scenario.

    Raises:
        ConfigError: On a missing file, YAML errors, unknown keys or invalid values.
    """
    file, raw = read_scenario_file(path)
    try:
        return scenario_from_dict(raw, overrides, source_file=str(file))
    except ConfigError as exc:
        raise ConfigError(f'{file.name}: {exc}') from exc
