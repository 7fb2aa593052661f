"""Locate the package's shared files (config, description) in a source tree or an install.

:func:`read_yaml` reads any YAML file of the project with one error message shape.
"""

from __future__ import annotations

import os
from pathlib import Path
import sys
from typing import Any

import yaml

from dobhsmic.core.errors import ConfigError

PACKAGE_NAME = 'dobhsmic'


def share_dir() -> Path:
    """Return the directory that holds ``config/`` and ``description/``.

    Looks, in order, at ``$DOBHSMIC_SHARE``, the source tree this module lives in, the ament
    index (``share/dobhsmic`` of a colcon install) and ``<sys.prefix>/share/dobhsmic``.

    Returns:
        The first candidate directory that contains ``config/`` and ``description/``.

    Raises:
        ConfigError: When no candidate holds them.
    """
    candidates: list[Path] = []
    env = os.environ.get('DOBHSMIC_SHARE')
    if env:
        candidates.append(Path(env))
    candidates.append(Path(__file__).resolve().parents[2])
    for prefix in os.environ.get('AMENT_PREFIX_PATH', '').split(os.pathsep):
        if prefix:
            candidates.append(Path(prefix) / 'share' / PACKAGE_NAME)
    candidates.append(Path(sys.prefix) / 'share' / PACKAGE_NAME)
    for cand in candidates:
        if (cand / 'config').is_dir() and (cand / 'description').is_dir():
            return cand
    raise ConfigError(
        'expected a dobhsmic share directory with config/ and description/, got none among '
        + ', '.join(str(c) for c in candidates))


def share_file(relative: str | Path) -> Path:
    """Resolve a path relative to the share directory; absolute paths pass through.

    Args:
        relative: For example ``'config/profiles/paper_like.yaml'``.

    Returns:
        The existing file's path.

    Raises:
        ConfigError: When the file does not exist.
    """
    path = Path(relative)
    if not path.is_absolute():
        if path.exists():
            return path.resolve()
        path = share_dir() / path
    if not path.exists():
        raise ConfigError(f'expected an existing file, got missing path {str(path)!r}')
    return path


def read_yaml(path: str | Path, what: str) -> Any:
    """The parsed content of the YAML file ``path`` (``what`` names it in errors).

    Raises:
        ConfigError: When the file cannot be read or is not valid YAML.
    """
    try:
        return yaml.safe_load(Path(path).read_text(encoding='utf-8'))
    except (OSError, yaml.YAMLError) as exc:
        raise ConfigError(f'{what}: expected a readable YAML file, got {str(path)!r}: '
                          f'{exc}') from exc
