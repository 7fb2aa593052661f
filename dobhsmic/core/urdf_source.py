"""Where a URDF comes from: a file, a ``package://`` URI, or the text itself.

ROS publishes the robot model as a string (the ``robot_description`` parameter of
robot_state_publisher and its transient-local ``/robot_description`` topic); a file or a
``package://NAME/relative/path`` URI is the offline equivalent. Mesh references inside a URDF
use the same URIs; :func:`resolve_package_uris` turns them into absolute paths so that
MuJoCo can compile the description (Pinocchio ignores meshes when it builds the dynamics).

``package://NAME`` is looked up, in order, in ``$DOBHSMIC_PACKAGE_PATH`` and
``$ROS_PACKAGE_PATH`` (directories that contain ``NAME/``), ``share/NAME`` of every prefix in
``$AMENT_PREFIX_PATH`` (a colcon or ROS install), and ``share/NAME`` of the ``cmeel.prefix``
of the Python environment (where PyPI packages such as ``example-robot-data`` install their
data). Nothing is ever downloaded.
"""

from __future__ import annotations

import os
from pathlib import Path
import re
import sys
import sysconfig

from dobhsmic.core.errors import ConfigError, ModelError, require
from dobhsmic.core.paths import share_file

PACKAGE_URI = re.compile(r'package://([A-Za-z0-9_.\-]+)/')
"""A ``package://NAME/`` prefix (the package name is group 1)."""


def package_roots(name: str) -> list[Path]:
    """Candidate directories for ``package://name/`` in lookup order (module docstring).

    Args:
        name: ROS package name, e.g. ``'example-robot-data'``.

    Returns:
        Candidate directories (existing or not), first match wins.
    """
    roots: list[Path] = []
    for var in ('DOBHSMIC_PACKAGE_PATH', 'ROS_PACKAGE_PATH'):
        for entry in os.environ.get(var, '').split(os.pathsep):
            if entry:
                roots.append(Path(entry) / name)
    for prefix in os.environ.get('AMENT_PREFIX_PATH', '').split(os.pathsep):
        if prefix:
            roots.append(Path(prefix) / 'share' / name)
    for lib in {sysconfig.get_paths()['purelib'], sysconfig.get_paths()['platlib']}:
        roots.append(Path(lib) / 'cmeel.prefix' / 'share' / name)
    roots.append(Path(sys.prefix) / 'share' / name)
    return roots


def package_dir(name: str) -> Path:
    """Directory of ROS package ``name`` (see :func:`package_roots`).

    Raises:
        ConfigError: When no candidate directory exists.
    """
    roots = package_roots(name)
    for root in roots:
        if root.is_dir():
            return root
    raise ConfigError(f'package://{name}: expected a directory among '
                      f'{[str(r) for r in roots]}, got none (install the package, e.g. '
                      f'`pip install {name}`, or set DOBHSMIC_PACKAGE_PATH)')


def resolve_uri(uri: str) -> Path:
    """Turn ``package://NAME/rel``, ``file://abs`` or a share-relative path into a file path.

    Args:
        uri: The URI or path.

    Returns:
        The existing file.

    Raises:
        ConfigError: When the file does not exist.
    """
    match = PACKAGE_URI.match(uri)
    if match:
        path = package_dir(match.group(1)) / uri[match.end():]
        require(path.is_file(), ConfigError, f'{uri}: expected a file, got none at {path}')
        return path
    if uri.startswith('file://'):
        uri = uri[len('file://'):]
    return share_file(uri)


def resolve_package_uris(urdf_xml: str) -> str:
    """Replace every ``package://NAME/`` (meshes) by the package's absolute directory.

    Args:
        urdf_xml: URDF text.

    Returns:
        The text with absolute mesh paths (unresolvable packages are left as they are; a
        consumer that needs the meshes then reports the missing file).
    """
    def _sub(match: re.Match[str]) -> str:
        try:
            return str(package_dir(match.group(1))) + '/'
        except ConfigError:
            return match.group(0)
    return PACKAGE_URI.sub(_sub, urdf_xml)


def load_urdf_text(source: str) -> str:
    """Return URDF text from a file path, a URI or the text itself.

    Args:
        source: URDF XML (starts with ``<``), ``package://...``, ``file://...`` or a path
            (absolute or relative to the share directory).

    Returns:
        The URDF text.

    Raises:
        ConfigError: When the file cannot be found.
        ModelError: When it is empty.
    """
    text = source.lstrip()
    if not text.startswith('<'):
        text = resolve_uri(source.strip()).read_text(encoding='utf-8')
    require('<robot' in text, ModelError,
            f'URDF: expected XML with a <robot> element, got {text[:60]!r}')
    return text
