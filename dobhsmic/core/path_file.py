"""Planned Cartesian paths in files: time-stamped poses or waypoints at a speed.

An ``.npz`` file holds one of

* **timed poses**: ``t_s`` (k,) strictly increasing stamps, s, and ``poses`` (k, 4, 4)
  ``base_T_tool0`` -> :class:`dobhsmic.core.timed_path.TimedPath` (cubic Hermite, what a
  ``nav_msgs/Path`` becomes);
* **waypoints**: ``positions_m`` (k, 3) tool0 positions in the base frame, ``rotation``
  (3, 3) the constant tool orientation (or ``poses`` (k, 4, 4)) and ``speed_m_s`` ->
  :class:`dobhsmic.core.trajectory.WaypointPath` (constant speed with start/stop blends;
  the experiment harness writes its recorded planning path this way).

:func:`timed_samples` turns any trajectory into timed poses (every ``step_s``), the form a
``nav_msgs/Path`` carries.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from dobhsmic.core.errors import ConfigError, require
from dobhsmic.core.timed_path import TimedPath
from dobhsmic.core.trajectory import DEFAULT_BLEND_S, Trajectory, WaypointPath

Array = NDArray[np.float64]


def waypoint_path(positions_m: Array, rotation: Array, speed_m_s: float,
                  blend_s: float = DEFAULT_BLEND_S) -> WaypointPath:
    """Waypoints at ``positions_m`` (k, 3) with one orientation ``rotation`` (3, 3).

    Raises:
        ConfigError: On wrong shapes (or what :class:`WaypointPath` refuses).
    """
    positions = np.asarray(positions_m, dtype=np.float64)
    rot = np.asarray(rotation, dtype=np.float64)
    require(positions.ndim == 2 and positions.shape[1] == 3 and rot.shape == (3, 3),
            ConfigError, f'waypoints: expected positions_m (k, 3) and rotation (3, 3), got '
            f'{positions.shape} and {rot.shape}')
    poses = []
    for p in positions:
        pose = np.eye(4)
        pose[:3, :3] = rot
        pose[:3, 3] = p
        poses.append(pose)
    return WaypointPath(poses, speed_m_s=float(speed_m_s), blend_s=blend_s)


def _waypoints(data: Any, blend_s: float) -> WaypointPath:
    if 'poses' in data:
        poses = np.asarray(data['poses'], dtype=np.float64)
        return WaypointPath(list(poses), speed_m_s=float(data['speed_m_s']), blend_s=blend_s)
    return waypoint_path(data['positions_m'], data['rotation'], float(data['speed_m_s']),
                         blend_s)


def load_path_file(path: str | Path, blend_s: float = DEFAULT_BLEND_S) -> Trajectory:
    """The trajectory of a path file (module docstring).

    Args:
        path: The ``.npz`` file.
        blend_s: Start/stop blend of a waypoint path, s.

    Returns:
        A :class:`TimedPath` or a :class:`WaypointPath`.

    Raises:
        ConfigError: An unreadable file or one with neither form.
    """
    try:
        with np.load(Path(path), allow_pickle=False) as raw:
            data = {k: raw[k] for k in raw.files}
    except (OSError, ValueError) as exc:
        raise ConfigError(f'path file: expected a readable .npz, got {str(path)!r}: {exc}') \
            from exc
    if 't_s' in data and 'poses' in data:
        return TimedPath(data['t_s'], data['poses'])
    require('speed_m_s' in data and ('positions_m' in data or 'poses' in data), ConfigError,
            f'path file {str(path)!r}: expected t_s + poses, or positions_m + rotation + '
            f'speed_m_s, got keys {sorted(data)}')
    return _waypoints(data, blend_s)


def timed_samples(trajectory: Trajectory, step_s: float) -> tuple[Array, Array]:
    """Poses of ``trajectory`` every ``step_s`` from 0 to its end (the end included).

    Returns:
        ``(t_s (k,), poses (k, 4, 4))``.
    """
    duration = float(trajectory.duration_s)
    count = max(int(np.ceil(duration / step_s - 1e-9)), 1)
    times = np.minimum(np.arange(count + 1) * step_s, duration)
    times[-1] = duration
    poses = np.array([trajectory.sample(float(t)).pose for t in times], dtype=np.float64)
    return times, poses


def save_timed_path(path: str | Path, t_s: Array, poses: Array) -> Path:
    """Write timed poses as a path file (``t_s``, ``poses``)."""
    out = Path(path)
    np.savez(out, t_s=np.asarray(t_s, dtype=np.float64),
             poses=np.asarray(poses, dtype=np.float64))
    return out if out.suffix == '.npz' else out.with_name(out.name + '.npz')
