"""Experiment 4's planned trajectory: recorded once with the planning controller, then reused.

:func:`record_planning_path` runs the planning controller along the straight line A -> B;
:func:`planned_path_from_series` turns the recorded tool path into waypoints
(:class:`PlannedPath`, saved as ``planned_path.npz``) that every later run follows.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from dobhsmic.core.errors import ConfigError
from dobhsmic.core.filters import moving_average
from sim_experiments.scenario import CONTROL_DT_S, Scenario

Array = NDArray[np.float64]


@dataclass
class PlannedPath:
    """A planned trajectory recorded with the planning controller (experiment 4).

    Attributes:
        positions_m: Waypoint positions of tool0 in ``base_link`` (M, 3).
        rotation: Constant ``base_R_tool0`` of the waypoints (3, 3).
        speed_m_s: Cruise speed of the path.
        file: Where it was saved (``.npz``) or None.
    """

    positions_m: Array
    rotation: Array
    speed_m_s: float
    file: Path | None = None

    def trajectory(self, blend_s: float = 0.5) -> Any:
        """The :class:`WaypointPath` through the recorded positions (start/stop blends)."""
        from dobhsmic.core.path_file import waypoint_path

        return waypoint_path(self.positions_m, self.rotation, self.speed_m_s, blend_s)

    def lifted(self, lift_m: float) -> PlannedPath:
        """The same path ``lift_m`` higher along base Z (the free-space calibration run)."""
        return PlannedPath(self.positions_m + np.array([0.0, 0.0, float(lift_m)]),
                           self.rotation.copy(), self.speed_m_s, None)

    def save(self, path: Path) -> Path:
        """Write ``positions_m``, ``rotation``, ``speed_m_s`` to an ``.npz``."""
        path.parent.mkdir(parents=True, exist_ok=True)
        np.savez(path, positions_m=self.positions_m, rotation=self.rotation,
                 speed_m_s=np.array(self.speed_m_s))
        self.file = path
        return path

    @classmethod
    def load(cls, path: Path) -> PlannedPath:
        """Read a file written by :meth:`save`."""
        try:
            with np.load(path) as data:
                return cls(np.asarray(data['positions_m']), np.asarray(data['rotation']),
                           float(data['speed_m_s']), Path(path))
        except (OSError, KeyError, ValueError) as exc:
            raise ConfigError(f'planned path: expected an .npz with positions_m, rotation, '
                              f'speed_m_s, got {str(path)!r}: {exc}') from exc


def planned_path_from_series(series: Mapping[str, Array], speed_m_s: float, t_end_s: float,
                             smoothing_s: float, spacing_m: float = 0.001) -> PlannedPath:
    """Turn a recorded tool path into waypoints (moving average, resampled by arc length).

    Args:
        series: A run's series (``t_s``, ``tool_position_m``, ``tool_rotation``).
        speed_m_s: Speed of the planned path.
        t_end_s: End of the motion (samples after it are dropped).
        smoothing_s: Moving-average length in time.
        spacing_m: Waypoint spacing along the path.

    Returns:
        The planned path (tool orientation: the recorded start orientation).
    """
    t = series['t_s']
    pos = np.asarray(series['tool_position_m'])[t <= t_end_s + 1e-9]
    pos = moving_average(pos, max(int(round(smoothing_s / CONTROL_DT_S)), 1))
    steps = np.linalg.norm(np.diff(pos, axis=0), axis=1)
    arc = np.concatenate([[0.0], np.cumsum(steps)])
    n_pts = max(int(arc[-1] / spacing_m), 1) + 1
    targets = np.linspace(0.0, arc[-1], n_pts)
    keep = np.concatenate([[True], steps > 1e-12])
    arc_k, pos_k = arc[keep], pos[keep]
    way = np.column_stack([np.interp(targets, arc_k, pos_k[:, i]) for i in range(3)])
    rotation = np.asarray(series['tool_rotation'][0])
    return PlannedPath(way, rotation, speed_m_s)


def record_planning_path(scenario: Scenario, out_dir: Path, progress: bool = True,
                         plots: bool = False) -> PlannedPath:
    """Experiment 4 step 0: record the planned trajectory with the planning controller.

    The planning controller (``planning.controller``, fed by ``planning.force_source``, the
    paper: the F/T sensor, proportional, -15 N) follows the straight line A -> B of
    ``motion`` from the start pose, engaged from the motion start with a 1 s ramp (it is a
    recording aid, not one of the compared runs); the recorded tool0 path (moving-averaged over
    ``planning.smoothing_s``, resampled every 1 mm) becomes the planned trajectory.

    Args:
        scenario: The experiment-4 scenario.
        out_dir: Where the planning run and ``planned_path.npz`` go.
        progress: Show progress on a terminal.
        plots: Write the planning run's plots.

    Returns:
        The planned path (saved to ``out_dir/planned_path.npz``).
    """
    pl = scenario.planning
    scn = scenario.replace(controller__type=pl.controller,
                           controller__force_source=pl.force_source,
                           controller__desired_force_n=pl.desired_force_n,
                           controller__gain_set=pl.gain_set, observer__compensation_file=None,
                           timing__engage_delay_s=0.0, timing__ramp_s=1.0,
                           planning__enabled=False)
    from sim_experiments.runner import run_experiment

    run = run_experiment(scn, out_dir, progress=progress, plots=plots, bag=False,
                         label=f'{scenario.name} planning')
    path = planned_path_from_series(run.series, scenario.motion.speed_m_s,
                                    run.motion_end_s, pl.smoothing_s)
    path.save(Path(out_dir) / 'planned_path.npz')
    return path
