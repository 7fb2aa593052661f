"""``dobhsmic sweep``: one scenario over a grid of scenario values (e.g. gains x seeds).

Every ``--vary KEY=VALUES`` adds an axis (``VALUES``: a YAML list, ``[-30, -40, -60]``, or
comma-separated scalars, ``-30,-40,-60``); ``--seeds 0-4`` adds ``seed``. The grid is the
Cartesian product of the axes in the order given (the first varies slowest); each point is
the scenario with ``--set`` overrides, then the point's values, run in-process
(:func:`sim_experiments.runner.run_experiment`, no bag, no plots) as one job of
:mod:`sim_experiments.executors` (local processes, or a Dask cluster with ``--scheduler``).

Outputs in ``--out DIR``: ``sweep.json`` (the axes and, per point in grid order, its values,
overrides and metrics or error) and ``sweep.csv`` (one row per point: the values and the
summary metrics of :data:`SUMMARY`); each point's run directory under ``DIR/runs/``. The
results do not depend on the executor: a run is deterministic given its scenario, and the
points are written in grid order, whatever order they finished in.
"""

from __future__ import annotations

from collections.abc import Sequence
import csv
from dataclasses import dataclass
import itertools
import json
from pathlib import Path
import re
from typing import Any

import yaml

from dobhsmic.core.errors import ConfigError, require
from sim_experiments.executors import Job, Progress, executor, run_jobs

SUMMARY = ('pairs.truth_vs_desired.max_dev_n', 'pairs.truth_vs_desired.rmse_n',
           'pairs.observer_vs_sensor_filtered.max_dev_n',
           'pairs.observer_vs_sensor_filtered.rmse_n', 'contact_fz_window_mean_n',
           'observer_settle_time_s', 'pipeline_flag_cycles')
"""Metrics (dotted paths into metrics.json) in ``sweep.csv``."""
WALL_CLOCK_KEYS = ('wall_time_s', 'realtime_factor')
"""Metrics that depend on the machine, not on the run (left out of comparisons)."""


@dataclass(frozen=True)
class Axis:
    """One varied scenario key and its values."""

    key: str
    values: tuple[Any, ...]


def parse_axis(text: str) -> Axis:
    """``KEY=VALUES`` (a YAML list, or comma-separated scalars) as an :class:`Axis`.

    Args:
        text: The ``--vary`` argument.

    Returns:
        The axis.

    Raises:
        ConfigError: On a malformed argument or an empty list.
    """
    key, sep, raw = text.partition('=')
    key = key.strip()
    require(bool(sep) and bool(key) and bool(raw.strip()), ConfigError,
            f'--vary: expected KEY=V1,V2,... or KEY=[V1, V2], got {text!r}')
    raw = raw.strip()
    try:
        values = yaml.safe_load(raw) if raw.startswith('[') else [
            yaml.safe_load(part) for part in raw.split(',')]
    except yaml.YAMLError as exc:
        raise ConfigError(f'--vary {key}: expected YAML values, got {raw!r}: {exc}') from exc
    require(isinstance(values, list) and len(values) > 0, ConfigError,
            f'--vary {key}: expected a non-empty list of values, got {raw!r}')
    return Axis(key, tuple(values))


def grid(axes: Sequence[Axis]) -> list[dict[str, Any]]:
    """Every point of the axes' product, first axis slowest."""
    keys = [a.key for a in axes]
    require(len(set(keys)) == len(keys), ConfigError,
            f'--vary: expected each key once, got {keys}')
    return [dict(zip(keys, combo)) for combo in itertools.product(*(a.values for a in axes))]


def point_overrides(point: dict[str, Any]) -> list[str]:
    """The ``key=value`` overrides of a point (values as JSON, which YAML reads back)."""
    return [f'{k}={json.dumps(v)}' for k, v in point.items()]


def point_name(point: dict[str, Any]) -> str:
    """A directory name for a point (``{'a.b': -40}`` -> ``b_-40``)."""
    parts = [f'{k.split(".")[-1]}_{v}' for k, v in point.items()]
    return re.sub(r'[^A-Za-z0-9_.+-]+', '', '__'.join(parts)) or 'point'


def run_point(scenario: str, overrides: tuple[str, ...], out_dir: str | None) -> dict[str, Any]:
    """One grid point in a worker: the run's metrics (JSON-like).

    Args:
        scenario: Scenario name or YAML path (the same path on every worker).
        overrides: Base ``--set`` overrides, then the point's.
        out_dir: The point's run directory (metrics.json, series.npz), or None.

    Returns:
        ``{'metrics': ...}``.
    """
    from sim_experiments.loading import load_scenario
    from sim_experiments.runner import run_experiment

    scn = load_scenario(scenario, overrides)
    run = run_experiment(scn, out_dir, progress=False, plots=False, bag=False)
    return {'metrics': run.metrics}


def _lookup(metrics: dict[str, Any], dotted: str) -> Any:
    value: Any = metrics
    for part in dotted.split('.'):
        if not isinstance(value, dict) or part not in value:
            return None
        value = value[part]
    return value


def run_sweep(scenario: str, axes: Sequence[Axis], base_overrides: Sequence[str] = (),
              out_dir: Path | None = None, workers: int = 2, scheduler: str | None = None,
              progress: bool = True) -> dict[str, Any]:
    """Run the grid and write ``sweep.json`` and ``sweep.csv`` (module docstring).

    Args:
        scenario: Scenario name or path.
        axes: The varied keys.
        base_overrides: ``--set`` overrides applied to every point first.
        out_dir: Output directory (None: write nothing, return the results).
        workers: Local worker processes (0: serial in this process).
        scheduler: Dask scheduler address (replaces the local processes).
        progress: Show progress on stderr.

    Returns:
        The ``sweep.json`` content.

    Raises:
        ConfigError: On a bad axis, or an invalid scenario at the first point (checked
            here before anything is submitted).
    """
    from sim_experiments.loading import load_scenario

    points = grid(axes)
    base = tuple(base_overrides)
    load_scenario(scenario, base + tuple(point_overrides(points[0])))   # fail fast, here
    runs = None if out_dir is None else Path(out_dir).resolve() / 'runs'
    jobs = [Job(i, run_point, (scenario, base + tuple(point_overrides(p)),
                               None if runs is None else str(runs / f'{i:03d}_{point_name(p)}')))
            for i, p in enumerate(points)]
    with executor(workers, scheduler) as pool:
        results, errors = run_jobs(jobs, pool, Progress('sweep', jobs, progress))
    out: dict[str, Any] = {
        'scenario': scenario, 'overrides': list(base),
        'axes': {a.key: list(a.values) for a in axes},
        'executor': scheduler or (f'{workers} local processes' if workers > 0 else 'serial'),
        'points': []}
    for i, p in enumerate(points):
        entry: dict[str, Any] = {'point': p, 'overrides': point_overrides(p)}
        if i in errors:
            entry['error'] = errors[i]
        else:
            entry['metrics'] = results[i]['metrics']
        out['points'].append(entry)
    if out_dir is not None:
        _write(Path(out_dir), out, [a.key for a in axes])
    return out


def _write(out_dir: Path, result: dict[str, Any], keys: list[str]) -> None:
    out_dir.mkdir(parents=True, exist_ok=True)
    (out_dir / 'sweep.json').write_text(json.dumps(result, indent=1, default=float))
    with open(out_dir / 'sweep.csv', 'w', newline='', encoding='utf-8') as f:
        writer = csv.writer(f)
        writer.writerow(keys + list(SUMMARY) + ['error'])
        for entry in result['points']:
            metrics = entry.get('metrics', {})
            writer.writerow([json.dumps(entry['point'][k]) for k in keys]
                            + [_lookup(metrics, m) for m in SUMMARY] + [entry.get('error', '')])
