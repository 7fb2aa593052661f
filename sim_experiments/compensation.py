"""Iterative torque compensation of experiment 4 (paper section 6.2.4, steps 1-3).

``dobhsmic compensate SCENARIO --iterations N --out FILE.npz``:

0. (once) the planning trajectory is recorded with the scenario's ``planning`` controller
   (the paper: F/T-sensor-fed proportional control at -15 N along A -> B); the recorded tool
   path becomes the planned trajectory of every run below;
1. the planned trajectory is run with the scenario's controller fed by the **observer**
   (the paper: HSMIC at -10 N) and the current compensation table loaded into the observer
   (zero in the first run);
2. offline, along the run, the joint-torque correction
   ``delta_tau(q) = J(q)^T (F_observer - F_sensor_filtered)`` is computed (tool0 wrenches, the
   sensor transformed by eq. 12 and zero-phase filtered as DESIGN.md section 9 defines it) with
   :func:`dobhsmic.core.observer.compensation_increment`, averaged in ``compensation.bins``
   bins along the path (noise), from ``SETTLE_S`` after motion start on (before that the
   observer has not converged and its error says nothing about the model);
3. it is accumulated into the table (:meth:`TorqueCompensation.accumulate`: the new table
   holds ``old(q_i) + gain * delta_tau_i`` on the bin centres of this run) and written to
   the compensation file the observer (in-process or the ``disturbance_observer`` node,
   parameter ``compensation_file``) loads. Steps 1-3 repeat ``N`` times.

The F/T sensor is used offline only (step 2): the controller of every run is fed by the
observer. Sign: the observer residual converges to ``tau_ext + model_error - tau_comp``
(:mod:`dobhsmic.core.observer`), so adding ``J^T (F_obs - F_sensor)`` moves the estimate
onto the sensor.
"""

from __future__ import annotations

from dataclasses import dataclass, field
import json
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from dobhsmic.core.builder import build_dynamics
from dobhsmic.core.errors import ConfigError, require
from dobhsmic.core.observer import TorqueCompensation, compensation_increment
from sim_experiments.calibration_run import free_space_calibration
from sim_experiments.models import observer_settings
from sim_experiments.planned_path import record_planning_path
from sim_experiments.runner import run_experiment

Array = NDArray[np.float64]
SETTLE_S = 2.0
"""Samples before this time after motion start are not used for the correction."""


@dataclass
class CompensationResult:
    """Outcome of :func:`run_compensation`.

    Attributes:
        table_file: The final compensation file.
        history: One row per run: iteration, metrics of that run (Fz pairs).
        runs: The result of every run (iteration 0 = no compensation).
        planned_path_file: The recorded planning path (``.npz``).
    """

    table_file: Path
    history: list[dict[str, Any]] = field(default_factory=list)
    runs: list[Any] = field(default_factory=list)
    planned_path_file: Path | None = None


def binned_increment(dynamics: Any, t_s: Array, q: Array, wrench_observer_tool0: Array,
                     wrench_sensor_filtered_tool0: Array, path_s: Array, bins: int,
                     settle_s: float = SETTLE_S) -> tuple[Array, Array]:
    """Bin-averaged ``J^T (F_obs - F_sensor)`` along the path.

    Args:
        dynamics: The observer's (nominal) :class:`RobotDynamics`.
        t_s: Sample times since motion start (N,).
        q: Joint positions (N, 6).
        wrench_observer_tool0: Observer wrenches (N, 6).
        wrench_sensor_filtered_tool0: Filtered sensor wrenches in tool0 (N, 6).
        path_s: Path coordinate of each sample (N,), e.g. the distance travelled.
        bins: Number of bins over the used part of the path.
        settle_s: Samples before this time are not used.

    Returns:
        ``(q_bins (M, 6), delta_tau_bins (M, 6))`` for the non-empty bins, in path order.

    Raises:
        ConfigError: When no sample is left after ``settle_s``.
    """
    use = t_s >= settle_s
    require(int(np.count_nonzero(use)) >= 2, ConfigError,
            f'compensation: expected samples after {settle_s} s, got none')
    s = path_s[use]
    edges = np.linspace(float(s.min()), float(s.max()) + 1e-12, bins + 1)
    idx = np.clip(np.searchsorted(edges, s, side='right') - 1, 0, bins - 1)
    q_use = q[use]
    diff_obs = wrench_observer_tool0[use]
    diff_sen = wrench_sensor_filtered_tool0[use]
    q_bins: list[Array] = []
    w_obs: list[Array] = []
    w_sen: list[Array] = []
    for b in range(bins):
        sel = idx == b
        if not np.any(sel):
            continue
        q_bins.append(q_use[sel].mean(axis=0))
        w_obs.append(diff_obs[sel].mean(axis=0))
        w_sen.append(diff_sen[sel].mean(axis=0))
    qb = np.array(q_bins)
    # Consecutive bins must be distinct joint-space points for the polyline lookup.
    keep = np.concatenate([[True], np.linalg.norm(np.diff(qb, axis=0), axis=1) > 1e-9])
    qb = qb[keep]
    delta = compensation_increment(dynamics, qb, np.array(w_obs)[keep], np.array(w_sen)[keep])
    return qb, np.asarray(delta, dtype=np.float64)


def path_coordinate(position_m: Array) -> Array:
    """Distance travelled along a sampled tool path (N, 3) -> (N,)."""
    steps = np.linalg.norm(np.diff(position_m, axis=0), axis=1)
    return np.concatenate([[0.0], np.cumsum(steps)])


def run_compensation(scenario: Any, iterations: int, out_file: Path, *,
                     work_dir: Path | None = None, progress: bool = True,
                     planned: Any = None,
                     controller_types: tuple[str, ...] = ()) -> CompensationResult:
    """Run the iterative compensation (module docstring) and write the table.

    Args:
        scenario: The experiment-4 scenario (its controller must be observer-fed).
        iterations: Number of compensation iterations N (>= 0). Run 0 has no compensation;
            after each run the table is updated, so N iterations need N runs, plus one run
            with the final table (always made: it is the "with compensation" result).
        out_file: The compensation file to write (``.npz``).
        work_dir: Directory of the individual runs (default: ``<out_file stem>_runs``).
        progress: Show progress on a terminal.
        planned: A planned trajectory (``PlannedPath``) to reuse instead of recording one.
        controller_types: Extra controller types (e.g. ``('impedance',)``) to run once with
            the final table, for comparison.

    Returns:
        The result with the history of every run.

    Raises:
        ConfigError: When the controller is fed by the sensor or iterations < 0.
    """
    require(iterations >= 0, ConfigError, f'iterations: expected >= 0, got {iterations}')
    require(scenario.controller.force_source == 'observer', ConfigError,
            'compensation: expected an observer-fed controller (the sensor is used offline '
            f'only), got controller.force_source={scenario.controller.force_source!r}')
    out_file = Path(out_file)
    if out_file.suffix != '.npz':
        out_file = out_file.with_name(out_file.name + '.npz')
    out_file.parent.mkdir(parents=True, exist_ok=True)
    work = Path(work_dir) if work_dir is not None else out_file.with_name(
        out_file.stem + '_runs')
    work.mkdir(parents=True, exist_ok=True)
    if planned is None:
        planned = record_planning_path(scenario, work / 'planning', progress=progress)
    result = CompensationResult(table_file=out_file, planned_path_file=planned.file)
    table: TorqueCompensation | None = None
    kind = 'iterative_ft'
    if scenario.observer.free_space_calibration:
        # Start from the sensor-free free-space calibration instead of zero.
        table, _ = free_space_calibration(scenario, planned=planned,
                                          out_dir=work / 'calibration', progress=progress)
        kind = 'calibrated_iterative_ft'
    dyn = build_dynamics(observer_settings(scenario))
    for it in range(iterations + 1):
        run_dir = work / f'iter_{it}'
        run = run_experiment(
            scenario, run_dir, progress=progress, plots=False, bag=False, planned=planned,
            compensation=table, compensation_iterations=it,
            compensation_kind=kind if table is not None else None,
            label=f'{scenario.name} compensation {it}/{iterations}')
        result.runs.append(run)
        pairs = run.metrics.get('pairs', {})
        row = {'iteration': it,
               'sensor_filtered_vs_desired': pairs.get('sensor_filtered_vs_desired'),
               'observer_vs_sensor_filtered': pairs.get('observer_vs_sensor_filtered')}
        result.history.append(row)
        if it == iterations:
            break
        series = run.series
        qb, delta = binned_increment(
            dyn, series['t_s'], series['q'], series['observer_wrench'],
            series['sensor_filtered_tool0'], path_coordinate(series['tool_position_m']),
            scenario.compensation.bins)
        delta = scenario.compensation.gain * delta
        table = (TorqueCompensation(qb, delta) if table is None
                 else table.accumulate(qb, delta))
        table.save(out_file)
    if table is None:  # zero iterations: an explicit zero table along the planned path
        table = TorqueCompensation.zeros_along(result.runs[0].series['q'][::100])
        table.save(out_file)
    elif iterations == 0:  # zero iterations from the free-space calibration
        table.save(out_file)
    _comparison_runs(result, scenario, controller_types, iterations, kind, work, planned,
                     progress)
    (work / 'history.json').write_text(json.dumps(result.history, indent=2))
    return result


def _comparison_runs(result: CompensationResult, scenario: Any,
                     controller_types: tuple[str, ...], iterations: int, kind: str, work: Path,
                     planned: Any, progress: bool) -> None:
    """Run each of ``controller_types`` once with the final table (appended to ``result``).

    The table's kind (``kind``, not the controller type) labels the observer variant.
    """
    for controller_type in controller_types:
        comp_scn = scenario.replace(controller__type=controller_type)
        run = run_experiment(
            comp_scn, work / f'final_{controller_type}', progress=progress, plots=False,
            bag=False, planned=planned, compensation=TorqueCompensation.load(result.table_file),
            compensation_iterations=iterations, compensation_kind=kind,
            label=f'{scenario.name} {controller_type} with compensation')
        result.runs.append(run)
        result.history.append({'iteration': iterations, 'controller': controller_type,
                               'sensor_filtered_vs_desired':
                               run.metrics['pairs'].get('sensor_filtered_vs_desired')})
