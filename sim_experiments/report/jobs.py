"""What a worker process of the report runs: one job returns metrics and figure series."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from sim_experiments.compensation import run_compensation
from sim_experiments.loading import load_scenario
from sim_experiments.planned_path import PlannedPath
from sim_experiments.runner import run_experiment

Array = NDArray[np.float64]

QUICK_OVERRIDES = ('motion.length_m=0.05', 'timing.engage_delay_s=1.0', 'timing.ramp_s=1.5',
                   'timing.window_start_s=3.0')
QUICK_ITERATIONS = 2
FIGURE_DECIMATION = 5


def _figure_series(series: dict[str, Array]) -> dict[str, Array]:
    sl = slice(None, None, FIGURE_DECIMATION)
    return {k: np.asarray(series[k][sl]) for k in (
        't_s', 'sensor_tool0', 'sensor_filtered_tool0', 'observer_wrench', 'naive_wrench')}


def _scenario(name: str, seed: int, quick: bool, extra: Sequence[str] = ()) -> Any:
    overrides = list(QUICK_OVERRIDES if quick else ()) + [f'seed={seed}'] + list(extra)
    return load_scenario(name, overrides)


def job_single(name: str, seed: int, quick: bool, extra: Sequence[str], work_dir: str,
               keep_series: bool) -> dict[str, Any]:
    """One run (exp1, exp2, exp3) in a worker: metrics and, if asked, figure data."""
    scn = _scenario(name, seed, quick, extra)
    tag = '_'.join([name, f's{seed}'] + [e.split('=')[-1] for e in extra])
    run = run_experiment(scn, Path(work_dir) / tag, progress=False, plots=False, bag=False)
    return {'metrics': run.metrics,
            'series': _figure_series(run.series) if keep_series else None}


def job_identify(seed: int) -> dict[str, Any]:
    """The sensor-free identification of the robot of ``seed`` (cached on disk)."""
    from sim_experiments.identification_run import identify_scenario_robot

    _, path = identify_scenario_robot(load_scenario('exp1', [f'seed={seed}']))
    return {'path': str(path)}


def job_exp1(seed: int, quick: bool, variants: dict[str, list[str]], work_dir: str,
             keep_series: bool) -> dict[str, Any]:
    """Every experiment-1 observer variant of one seed in one worker.

    The variants run one after the other in this process so that the free-space
    calibration run (:func:`sim_experiments.calibration_run.free_space_calibration`, cached
    per process) is made once per seed and shared by every calibrated variant.
    """
    out: dict[str, Any] = {'metrics': {}, 'series': {} if keep_series else None}
    for name, extra in variants.items():
        scn = _scenario('exp1', seed, quick, extra)
        run = run_experiment(scn, Path(work_dir) / f'exp1_s{seed}_{name}', progress=False,
                             plots=False, bag=False)
        run.metrics['observer_variant']['name'] = name
        out['metrics'][name] = run.metrics
        if keep_series:
            out['series'][name] = _figure_series(run.series)
    return out


def job_exp4(seed: int, quick: bool, gain_set: str, work_dir: str,
             keep_series: bool, extra: Sequence[str] = (), row: str | None = None,
             ) -> dict[str, Any]:
    """Experiment 4 in a worker: planning, compensation iterations, final runs.

    ``extra`` are further overrides of the row (e.g. the free-space calibration), ``row`` its
    name (the work directory).
    """
    scn = _scenario('exp4', seed, quick, [f'controller.gain_set={gain_set}',
                                          f'planning.gain_set={gain_set}'] + list(extra))
    iterations = QUICK_ITERATIONS if quick else scn.compensation.iterations
    work = Path(work_dir) / f'exp4_s{seed}_{row or gain_set}'
    comp = run_compensation(scn, iterations, work / 'compensation.npz', work_dir=work,
                            progress=False, controller_types=('impedance',))
    planned = PlannedPath.load(work / 'planning' / 'planned_path.npz')
    free = run_experiment(scn.replace(controller__type='none'), work / 'no_controller',
                          progress=False, plots=False, bag=False, planned=planned)
    runs = {'uncompensated': comp.runs[0], 'compensated': comp.runs[iterations],
            'impedance': comp.runs[-1], 'no_controller': free}
    out: dict[str, Any] = {
        'metrics': {k: r.metrics for k, r in runs.items()},
        'history': [r.metrics for r in comp.runs[:iterations + 1]],
        'iterations': iterations,
        'series': ({k: _figure_series(r.series) for k, r in runs.items()}
                   if keep_series else None),
    }
    if keep_series:
        out['planned_positions_m'] = planned.positions_m
    return out
