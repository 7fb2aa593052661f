"""Experiment 4's planned path sent to the controller node as a ``nav_msgs/Path``.

In a ROS run of a scenario with a planned path (``dobhsmic experiment exp4 --ros``) the
path recorded by the planning run (``planning/planned_path.npz``) is sent by a
``python -m dobhsmic.tools.send_path --gate`` process, stamped from the motion start, so
the controller checks it and starts it in its first control cycle (the sender gates the
lockstep bridge). The controller's own line is set to rest at the start pose
(``trajectory.length_m: 0``) until the path takes over (blended in over ``path.blend_s``).

:func:`equivalent_reference` builds the same reference in process (the file sampled the
same way, through the same message conversion, the same take-over), so a ROS run can be
compared sample by sample with the in-process run of it (the sliding-mode controller
amplifies even a rounding difference in the reference: it must be bit for bit the same).
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path
import sys

import numpy as np
from numpy.typing import NDArray

from dobhsmic.core.builder import ControllerSettings, build_trajectory
from dobhsmic.core.path_file import load_path_file, timed_samples
from dobhsmic.core.path_reference import PathReference
from dobhsmic.core.path_settings import PathInputSettings
from dobhsmic.core.timed_path import TimedPath

Array = NDArray[np.float64]
STEP_S = 0.01
"""Sampling step of the planned path in the message, s."""


def path_duration_s(path_file: Path, blend_s: float) -> float:
    """Duration of the path in ``path_file`` (from its first pose), s."""
    return float(load_path_file(path_file, blend_s).duration_s)


def sender_command(path_file: Path, blend_s: float, frame: str, *,
                   start_at_s: float = 0.0) -> list[str]:
    """The ``send_path --gate`` process of a lockstep run."""
    return [sys.executable, '-m', 'dobhsmic.tools.send_path', str(path_file),
            '--start-at', repr(float(start_at_s)), '--step', repr(STEP_S),
            '--blend', repr(float(blend_s)), '--frame', frame, '--gate', '--use-sim-time',
            '--timeout', '120']


def timed_path(path_file: Path, blend_s: float, start_at_s: float = 0.0) -> TimedPath:
    """The path as the controller receives it (module docstring).

    Sampled every :data:`STEP_S`, stamped in ns from ``start_at_s``, through
    ``nav_msgs/Path`` and back.
    """
    from dobhsmic.nodes.path_messages import path_from_msg, path_to_msg

    t_s, poses = timed_samples(load_path_file(path_file, blend_s), STEP_S)
    stamps = [int(round((start_at_s + float(t)) * 1e9)) for t in t_s]
    _, stamps_ns, received = path_from_msg(path_to_msg('base_link', stamps, list(poses)))
    return TimedPath([ns * 1e-9 for ns in stamps_ns], received)


def equivalent_reference(settings: ControllerSettings, start_pose: Array, path_file: Path,
                         blend_s: float,
                         path_settings: PathInputSettings | None = None) -> PathReference:
    """The controller node's reference of a ROS run with the path sent (module docstring)."""
    ps = path_settings or PathInputSettings()
    rest = build_trajectory(replace(settings.trajectory, length_m=0.0), start_pose)
    reference = PathReference(rest, stop_s=ps.stop_s, blend_s=ps.blend_s)
    reference.start(timed_path(path_file, blend_s), 0.0, label='nav_msgs/Path')
    return reference
