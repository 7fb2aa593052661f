"""Iterative torque compensation of experiment 4 (paper section 6.2.4, steps 1-3).

``dobhsmic compensate SCENARIO --iterations N --out FILE.npz``:

0. (once) the planning trajectory is recorded with the scenario's ``planning`` controller
   (the paper: F/T-sensor-fed proportional control at -15 N along A -> B); the recorded tool
   path becomes the planned trajectory of every run below;
1.-3. the core procedure (:func:`dobhsmic.core.compensation_procedure.run_iterative_compensation`,
   the same loop a robot over ROS runs, :mod:`dobhsmic.tools.compensate`): each pass runs
   the planned trajectory with the scenario's observer-fed controller and the current table
   in the observer; offline ``J^T (F_observer - F_sensor_filtered)`` is binned along the path
   and accumulated into the table, written to the compensation file after each correction.

The contact passes here are in-process experiment runs (:func:`run_experiment`, with every
series and the metrics of the report); the core's run-time checks
(:class:`dobhsmic.core.contact_safety.ContactSafety`) are applied to every sample of each
run afterwards (the simulated arm cannot be hurt; a violation still stops the procedure).
With ``observer.free_space_calibration`` the first pass starts from the sensor-free
calibration table instead of zero.
"""

from __future__ import annotations

from dataclasses import dataclass, field
import json
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from dobhsmic.core.builder import build_dynamics
from dobhsmic.core.compensation_procedure import (
    CompensationSettings,
    ContactRecording,
    run_iterative_compensation,
)
from dobhsmic.core.contact_safety import ContactSafety
from dobhsmic.core.errors import ConfigError, require
from dobhsmic.core.identification.errors import ProcedureAbortedError
from dobhsmic.core.identification.robot_interface import JointSample
from dobhsmic.core.observer import TorqueCompensation
from sim_experiments.calibration_run import free_space_calibration
from sim_experiments.models import observer_settings
from sim_experiments.planned_path import record_planning_path
from sim_experiments.runner import run_experiment

Array = NDArray[np.float64]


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


def check_run(safety: ContactSafety, dynamics: Any, series: dict[str, Array]) -> None:
    """Every sample of a run through :meth:`ContactSafety.violation` (raises at the first)."""
    for k in range(len(series['t_s'])):
        sample = JointSample(float(series['t_s'][k]), series['q'][k], series['dq'][k],
                             series['tau'][k])
        reason = safety.violation(dynamics, sample, series['tool_position_m'][k],
                                  series['observer_wrench'][k], series['sensor_tool0'][k])
        if reason is not None:
            raise ProcedureAbortedError(f'compensation run stopped at t = '
                                        f'{sample.t_s:.3f} s: {reason}', series)


class HarnessRunner:
    """The core procedure's contact runner: one in-process experiment run per pass."""

    def __init__(self, scenario: Any, work: Path, planned: Any, kind: str, progress: bool,
                 safety: ContactSafety | None = None) -> None:
        self.scenario, self.work, self.planned = scenario, work, planned
        self.kind, self.progress = kind, progress
        self.safety = safety or ContactSafety()
        self.dynamics = build_dynamics(observer_settings(scenario))
        self.iterations = scenario.compensation.iterations

    def run_pass(self, iteration: int, table: TorqueCompensation | None) -> ContactRecording:
        """Run the scenario with ``table`` in the observer; its series as the recording."""
        run = run_experiment(
            self.scenario, self.work / f'iter_{iteration}', progress=self.progress,
            plots=False, bag=False, planned=self.planned, compensation=table,
            compensation_iterations=iteration,
            compensation_kind=self.kind if table is not None else None,
            label=f'{self.scenario.name} compensation {iteration}/{self.iterations}')
        series = run.series
        check_run(self.safety, self.dynamics, series)
        return ContactRecording(series['t_s'], series['q'], series['observer_wrench'],
                                series['sensor_tool0'], series['tool_position_m'],
                                dict(run.metrics), run)


def compensation_settings(scenario: Any, iterations: int) -> CompensationSettings:
    """The core settings of the scenario's ``compensation`` section."""
    spec = scenario.compensation
    return CompensationSettings(iterations=iterations, bins=spec.bins, gain=spec.gain)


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
        ProcedureAbortedError: When a run broke a :class:`ContactSafety` check.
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
    runner = HarnessRunner(scenario, work, planned, kind, progress)

    def save_table(new: TorqueCompensation, _iteration: int) -> None:
        new.save(out_file)

    outcome = run_iterative_compensation(
        runner, runner.dynamics, compensation_settings(scenario, iterations), initial=table,
        on_table=save_table)
    for rec in outcome.passes:
        run = rec.result
        result.runs.append(run)
        pairs = run.metrics.get('pairs', {})
        result.history.append({
            'iteration': len(result.history),
            'sensor_filtered_vs_desired': pairs.get('sensor_filtered_vs_desired'),
            'observer_vs_sensor_filtered': pairs.get('observer_vs_sensor_filtered')})
    final = outcome.table
    if final is None:  # zero iterations: an explicit zero table along the planned path
        final = TorqueCompensation.zeros_along(result.runs[0].series['q'][::100])
    if iterations == 0:
        final.save(out_file)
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
