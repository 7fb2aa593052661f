"""``dobhsmic report``: the paper's experiments 1-4 for several seeds -> ``docs/RESULTS.md``.

Every run is in-process (:func:`sim_bridge.experiment.run_experiment`) on the ``paper_like``
profile of the scenario files, with the contract's timing (DESIGN.md section 5) and metrics
(section 9); nothing here changes the profile, the window or the filter. Jobs run in a pool
of ``workers`` processes (2 by default). For each gain set reported (``paper`` always, and
``sim_tuned`` when ``config/gain_sets/sim_tuned.yaml`` exists):

- exp1 (observer only), one job per seed running every observer variant
  (:func:`exp1_variants`: ``paper`` = the paper's K_I without compensation, the variants of
  exp1.yaml ``report.observer_variants`` such as the free-space calibration, and the K_I of
  other gain sets); the free-space calibration run is made once per seed and shared;
- exp2 (sensor-fed HSMIC) at each desired force of the scenario's ``report`` section;
- exp3 (observer-fed HSMIC and the ordinary impedance controller) at each desired force;
- exp4: planning run, iterative compensation (``compensation.iterations``), HSMIC with the
  final table, the impedance controller with the same table, and the planned trajectory run
  without a force controller (paper Fig. 13 a).

Experiments 2-4 are reported per *row* (:func:`report_rows`): one row per gain set as it is
(the paper set always as-is), and for exp3 and exp4 the row ``<set>_calibrated`` of every
non-paper set, whose observer loads the sensor-free free-space calibration
(``observer.free_space_calibration``; docs/results_notes.md). Every table names its row.

RESULTS.md holds tables in the layout of the paper's Tables 3-6 with the paper's numbers
beside ours (mean and worst over seeds), the naive ``J^-T tau`` estimate and the impedance
baseline in the same tables, the issue's targets with PASS/MISS and the measured figure, and
figures like the paper's Figs. 7, 8, 10 and 13 under ``docs/figures/``, and the
hand-maintained reasons for the misses from :data:`NOTES_FILE` (``docs/results_notes.md``).

``--quick`` shortens every motion to 50 mm with a 1 s engage delay, 1.5 s ramp and a window
from 3 s, and uses 2 compensation iterations: a smoke test of the pipeline whose numbers are
NOT the contract (RESULTS.md says so in its first line).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
import concurrent.futures as cf
import datetime
import json
import math
import multiprocessing
from pathlib import Path
import sys
import time
from typing import Any

import numpy as np
from numpy.typing import NDArray

Array = NDArray[np.float64]

QUICK_OVERRIDES = ('motion.length_m=0.05', 'timing.engage_delay_s=1.0', 'timing.ramp_s=1.5',
                   'timing.window_start_s=3.0')
QUICK_ITERATIONS = 2
NOTES_FILE = 'docs/results_notes.md'
"""Hand-maintained reasons and notes, copied into RESULTS.md (survives regeneration)."""
EXP1_TARGETS = (('fz', 1.5), ('fy', 1.5), ('fx', 3.0))
EXP1_SETTLE_TARGET_S = 1.0
EXP1_NAIVE_RATIO_TARGET = 1.0 / 3.0
FIGURE_DECIMATION = 5

# The paper's numbers (section 6.2; Tables 3-6).
PAPER_EXP1 = {'fx': 7.0, 'fy': 2.5, 'fz': 3.0, 'mx': 2.5, 'my': 3.0, 'mz': 0.1}
PAPER_EXP1_SETTLE = {'fx': 6.0, 'fy': 6.0, 'fz': 2.0}
PAPER_EXP2_BAND_N = 0.2
PAPER_TABLE3 = {  # desired: (sensor-desired max, rmse, observer-desired max, rmse, obs-sensor)
    -30.0: (2.97, 1.37, 2.91, 1.35, 3.60, 1.59),
    -40.0: (3.39, 1.29, 2.67, 0.87, 4.15, 1.41),
    -60.0: (3.17, 1.05, 3.05, 0.87, 3.96, 1.16),
}
PAPER_TABLE4 = {'observer_vs_desired': (4.5435, 0.8250),
                'sensor_filtered_vs_desired': (5.6338, 1.7167),
                'observer_vs_sensor_filtered': (5.6250, 1.9019)}
PAPER_TABLE5 = {'observer_vs_desired': (1.1515, 0.4122),
                'sensor_filtered_vs_desired': (2.7768, 0.8402),
                'observer_vs_sensor_filtered': (2.6767, 0.8482)}
PAPER_TABLE6 = {'observer_vs_desired': (1.2890, 0.4028),
                'sensor_filtered_vs_desired': (2.8464, 1.0827),
                'observer_vs_sensor_filtered': (3.0292, 1.1311)}
AXES = ('fx', 'fy', 'fz', 'mx', 'my', 'mz')
PAIR_LABELS = {'sensor_filtered_vs_desired': 'filtered sensor vs desired',
               'observer_vs_desired': 'observer vs desired',
               'observer_vs_sensor_filtered': 'observer vs filtered sensor',
               'naive_vs_sensor_filtered': 'naive J^-T tau vs filtered sensor',
               'truth_vs_desired': 'exact contact vs desired'}


# ----------------------------------------------------------------------------- jobs


def _figure_series(series: dict[str, Array]) -> dict[str, Array]:
    sl = slice(None, None, FIGURE_DECIMATION)
    return {k: np.asarray(series[k][sl]) for k in (
        't_s', 'sensor_tool0', 'sensor_filtered_tool0', 'observer_wrench', 'naive_wrench')}


def _scenario(name: str, seed: int, quick: bool, extra: Sequence[str] = ()) -> Any:
    from sim_bridge.experiment import load_scenario

    overrides = list(QUICK_OVERRIDES if quick else ()) + [f'seed={seed}'] + list(extra)
    return load_scenario(name, overrides)


def job_single(name: str, seed: int, quick: bool, extra: Sequence[str], work_dir: str,
               keep_series: bool) -> dict[str, Any]:
    """One run (exp1, exp2, exp3) in a worker: metrics and, if asked, figure data."""
    from sim_bridge.experiment import run_experiment

    scn = _scenario(name, seed, quick, extra)
    tag = '_'.join([name, f's{seed}'] + [e.split('=')[-1] for e in extra])
    run = run_experiment(scn, Path(work_dir) / tag, progress=False, plots=False, bag=False)
    return {'metrics': run.metrics,
            'series': _figure_series(run.series) if keep_series else None}


def job_exp1(seed: int, quick: bool, variants: dict[str, list[str]], work_dir: str,
             keep_series: bool) -> dict[str, Any]:
    """Every experiment-1 observer variant of one seed in one worker.

    The variants run one after the other in this process so that the free-space calibration
    run (:func:`sim_bridge.experiment.free_space_calibration`, cached per process) is made
    once per seed and shared by every calibrated variant.
    """
    from sim_bridge.experiment import run_experiment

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


def exp1_variants(sets: Sequence[str]) -> dict[str, list[str]]:
    """Experiment-1 observer variants.

    ``paper`` (the paper's K_I, nothing else), ``report.observer_variants`` of exp1.yaml, and
    the observer K_I of every other reported gain set that has one and differs from the
    paper's (with and without the free-space calibration).

    Args:
        sets: The reported gain sets.

    Returns:
        ``{variant name: [dotted.key=value overrides]}``, ``paper`` first.
    """
    from dobhsmic.core.config import load_gain_set
    from sim_bridge.experiment import load_scenario

    variants: dict[str, list[str]] = {'paper': []}
    for name, overrides in load_scenario('exp1').report.observer_variants.items():
        variants[str(name)] = [str(o) for o in overrides]
    for gs in sets:
        if gs == 'paper':
            continue
        try:
            k_i = load_gain_set(gs).observer_k_i
        except Exception:  # noqa: BLE001 - a broken set is reported by its own jobs
            continue
        if k_i is not None and tuple(k_i) != tuple(load_gain_set('paper').observer_k_i or ()):
            # (A set with the paper's K_I would repeat the `paper` variants exactly.)
            variants[gs] = [f'observer.gain_set={gs}']
            variants[f'{gs}_calibrated'] = [f'observer.gain_set={gs}',
                                            'observer.free_space_calibration=true']
    return variants


def job_exp4(seed: int, quick: bool, gain_set: str, work_dir: str,
             keep_series: bool, extra: Sequence[str] = (), row: str | None = None,
             ) -> dict[str, Any]:
    """Experiment 4 in a worker: planning, compensation iterations, final runs.

    ``extra`` are further overrides of the row (e.g. the free-space calibration), ``row`` its
    name (the work directory).
    """
    from sim_bridge.compensation import run_compensation
    from sim_bridge.experiment import run_experiment

    scn = _scenario('exp4', seed, quick, [f'controller.gain_set={gain_set}',
                                          f'planning.gain_set={gain_set}'] + list(extra))
    iterations = QUICK_ITERATIONS if quick else scn.compensation.iterations
    work = Path(work_dir) / f'exp4_s{seed}_{row or gain_set}'
    comp = run_compensation(scn, iterations, work / 'compensation.npz', work_dir=work,
                            progress=False, controller_types=('impedance',))
    from sim_bridge.experiment import PlannedPath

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


# ----------------------------------------------------------------------------- statistics


def _stat(values: Sequence[float | None]) -> tuple[float, float]:
    vals = [float(v) for v in values if v is not None and not math.isnan(float(v))]
    if not vals:
        return float('nan'), float('nan')
    return float(np.mean(vals)), float(np.max(vals))


def _fmt(x: float | None, digits: int = 2) -> str:
    if x is None or (isinstance(x, float) and math.isnan(x)):
        return '-'
    return f'{x:.{digits}f}'


def _pair_values(metrics: Sequence[dict[str, Any]], pair: str, key: str) -> list[float | None]:
    out: list[float | None] = []
    for m in metrics:
        p = (m.get('pairs') or {}).get(pair)
        out.append(None if p is None else p[key])
    return out


def _settle_worst(m: dict[str, Any], axes: Sequence[str]) -> float | None:
    per = m.get('observer_settle_time_per_axis_s') or {}
    vals = [per.get(a) for a in axes]
    if any(v is None for v in vals):
        return math.inf
    return max(float(v) for v in vals if v is not None) if vals else None


# ----------------------------------------------------------------------------- report


def available_gain_sets() -> list[str]:
    """``paper`` and, when it exists, ``sim_tuned``."""
    from dobhsmic.core.paths import share_dir

    sets = ['paper']
    if (share_dir() / 'config' / 'gain_sets' / 'sim_tuned.yaml').exists():
        sets.append('sim_tuned')
    return sets


CALIBRATED_SUFFIX = '_calibrated'
CALIBRATION_OVERRIDE = 'observer.free_space_calibration=true'


def report_rows(sets: Sequence[str], experiment: str) -> dict[str, dict[str, Any]]:
    """The labelled rows of experiment 2, 3 or 4 for the reported gain sets.

    Args:
        sets: Reported gain sets (``paper`` is reported as-is, never calibrated).
        experiment: ``'exp2'``, ``'exp3'`` or ``'exp4'``.

    Returns:
        ``{row name: {gain_set, overrides, label}}``: one row per set, and for exp3 and exp4
        ``<set>_calibrated`` (sensor-free free-space calibration of the observer) for every
        set other than ``paper``.
    """
    rows: dict[str, dict[str, Any]] = {}
    for gs in sets:
        rows[gs] = {'gain_set': gs, 'overrides': [f'controller.gain_set={gs}'],
                    'label': f'gain set `{gs}`, observer without compensation'
                    + (' (except the iterative one)' if experiment == 'exp4' else '')}
        if experiment != 'exp2' and gs != 'paper':
            rows[gs + CALIBRATED_SUFFIX] = {
                'gain_set': gs, 'overrides': [f'controller.gain_set={gs}', CALIBRATION_OVERRIDE],
                'label': f'gain set `{gs}`, observer with the sensor-free free-space '
                'calibration' + (' (the iterative compensation starts from it)'
                                 if experiment == 'exp4' else '')}
    return rows


def run_report(seeds: Sequence[int] = (0, 1, 2, 3, 4), quick: bool = False, workers: int = 2,
               out_file: Path | None = None, work_dir: Path | None = None,
               gain_sets: Sequence[str] | None = None, progress: bool = True) -> Path:
    """Run every experiment for ``seeds`` and write RESULTS.md (module docstring).

    Args:
        seeds: Seeds to run.
        quick: Short smoke-test runs (not the contract).
        workers: Process pool size.
        out_file: Results file (default ``docs/RESULTS.md`` of the share directory).
        work_dir: Directory of the individual runs (default ``results/report``).
        gain_sets: Gain sets to report (default :func:`available_gain_sets`).
        progress: Show a progress line on a terminal.

    Returns:
        The results file.
    """
    from dobhsmic.core.paths import share_dir
    from sim_bridge.experiment import load_scenario

    root = share_dir()
    out = Path(out_file) if out_file is not None else root / 'docs' / 'RESULTS.md'
    fig_dir = out.parent / 'figures'
    fig_dir.mkdir(parents=True, exist_ok=True)
    work = Path(work_dir) if work_dir is not None else Path('results') / (
        'report_quick' if quick else 'report')
    work.mkdir(parents=True, exist_ok=True)
    sets = list(gain_sets) if gain_sets else available_gain_sets()
    forces2 = list(load_scenario('exp2').report.desired_forces_n)
    forces3 = list(load_scenario('exp3').report.desired_forces_n)
    first = min(seeds)
    variants = exp1_variants(sets)
    rows = {exp: report_rows(sets, exp) for exp in ('exp2', 'exp3', 'exp4')}

    jobs: list[tuple[tuple[Any, ...], Callable[..., dict[str, Any]], tuple[Any, ...]]] = []
    for seed in seeds:
        keep = seed == first
        for name, row in rows['exp4'].items():
            jobs.append((('exp4', name, seed), job_exp4,
                         (seed, quick, row['gain_set'], str(work), keep,
                          tuple(row['overrides'][1:]), name)))
        jobs.append((('exp1', seed), job_exp1, (seed, quick, variants, str(work), keep)))
        for name, row in rows['exp2'].items():
            for f in forces2:
                jobs.append((('exp2', name, seed, f), job_single,
                             ('exp2', seed, quick, (f'controller.desired_force_n={f}',
                                                    *row['overrides']), str(work), keep)))
        for name, row in rows['exp3'].items():
            for f in forces3:
                for kind in ('hsmic', 'impedance'):
                    jobs.append((('exp3', name, seed, f, kind), job_single,
                                 ('exp3', seed, quick, (f'controller.desired_force_n={f}',
                                                        *row['overrides'],
                                                        f'controller.type={kind}'),
                                  str(work), keep)))
    results: dict[tuple[Any, ...], dict[str, Any]] = {}
    errors: dict[tuple[Any, ...], str] = {}
    wall0 = time.perf_counter()
    isatty = progress and sys.stderr.isatty()
    ctx = multiprocessing.get_context('spawn')
    # Cost of each job in contact-run equivalents, for the progress estimate.
    cost = {job[0]: _job_cost(job[0], quick, variants) for job in jobs}
    total_cost = sum(cost.values())
    if progress:
        sys.stderr.write(f'report: {len(jobs)} jobs ({total_cost:.0f} runs) on {workers} '
                         f'workers, seeds {",".join(map(str, seeds))}, gain sets '
                         f'{",".join(sets)}, exp1 variants {",".join(variants)}\n')
        sys.stderr.flush()
    with cf.ProcessPoolExecutor(max_workers=max(1, workers), mp_context=ctx) as pool:
        futures = {pool.submit(fn, *args): key for key, fn, args in jobs}
        done = 0
        done_cost = 0.0
        for fut in cf.as_completed(futures):
            key = futures[fut]
            try:
                results[key] = fut.result()
            except Exception as exc:  # noqa: BLE001 - reported in RESULTS.md
                errors[key] = f'{type(exc).__name__}: {exc}'
            done += 1
            done_cost += cost[key]
            if progress:
                el = time.perf_counter() - wall0
                eta = el * (total_cost - done_cost) / max(done_cost, 1e-9)
                text = (f'report: {done}/{len(jobs)} jobs, {el:5.0f} s elapsed, ~{eta:5.0f} s '
                        f'left, last {"/".join(map(str, key))}')
                sys.stderr.write(f'\r{text:100s}' if isatty else text + '\n')
                sys.stderr.flush()
    if isatty:
        sys.stderr.write('\n')
    wall = time.perf_counter() - wall0
    results = _flatten_exp1(results)
    errors = {(k if k[0] != 'exp1' else ('exp1', 'all variants') + k[1:]): v
              for k, v in errors.items()}
    (work / 'report_raw.json').write_text(json.dumps(
        {'/'.join(map(str, k)): {kk: vv for kk, vv in v.items()
                                 if kk not in ('series', 'planned_positions_m')}
         for k, v in results.items()}, indent=1, default=float))
    notes_file = root / NOTES_FILE
    notes = notes_file.read_text(encoding='utf-8') if notes_file.exists() else None
    text = build_markdown(results, errors, seeds=list(seeds), sets=sets, forces2=forces2,
                          forces3=forces3, quick=quick, wall_s=wall, fig_dir=fig_dir,
                          out_dir=out.parent, first_seed=first, variants=variants,
                          notes=notes, workers=workers, rows=rows)
    out.write_text(text, encoding='utf-8')
    return out


def _job_cost(key: tuple[Any, ...], quick: bool, variants: dict[str, list[str]]) -> float:
    """Rough cost of a job in runs (progress estimate only)."""
    if key[0] == 'exp1':
        calibrated = any('free_space_calibration=true' in ' '.join(v) for v in variants.values())
        return float(len(variants) + (1 if calibrated else 0))
    if key[0] == 'exp4':
        return float((QUICK_ITERATIONS if quick else 8) + 4)
    return 1.0


def _flatten_exp1(results: dict[tuple[Any, ...], dict[str, Any]],
                  ) -> dict[tuple[Any, ...], dict[str, Any]]:
    """``('exp1', seed)`` job results -> ``('exp1', variant, seed)`` entries."""
    out: dict[tuple[Any, ...], dict[str, Any]] = {}
    for key, value in results.items():
        if key[0] != 'exp1':
            out[key] = value
            continue
        seed = key[1]
        for name, metrics in value['metrics'].items():
            series = value.get('series')
            out[('exp1', name, seed)] = {'metrics': metrics,
                                         'series': None if series is None else series[name]}
    return out


def _target(rows: list[str], name: str, measured: str, ok: bool | None, paper: str) -> None:
    verdict = 'n/a' if ok is None else ('PASS' if ok else 'MISS')
    rows.append(f'| {name} | {measured} | {verdict} | {paper} |')


def build_markdown(results: dict[tuple[Any, ...], dict[str, Any]],
                   errors: dict[tuple[Any, ...], str], *, seeds: list[int], sets: list[str],
                   forces2: list[float], forces3: list[float], quick: bool, wall_s: float,
                   fig_dir: Path, out_dir: Path, first_seed: int,
                   variants: dict[str, list[str]] | None = None, notes: str | None = None,
                   workers: int = 2, rows: dict[str, dict[str, dict[str, Any]]] | None = None,
                   ) -> str:
    """Assemble RESULTS.md from the job results (and draw the figures).

    ``variants`` are the experiment-1 observer variants (:func:`exp1_variants`; results
    keyed ``('exp1', variant, seed)``); ``rows`` the rows of experiments 2-4
    (:func:`report_rows`, default: one per gain set; results keyed by row name);
    ``notes`` is the text of :data:`NOTES_FILE`.
    """
    variants = variants if variants is not None else {'paper': []}
    rows = rows if rows is not None else {exp: report_rows(sets, exp)
                                          for exp in ('exp2', 'exp3', 'exp4')}
    lines: list[str] = []
    now = datetime.datetime.now().strftime('%Y-%m-%d %H:%M')
    if quick:
        lines.append('> **QUICK MODE** (`dobhsmic report --quick`): shortened runs, NOT the '
                     'contract. Run `dobhsmic report` for the real numbers.\n')
    lines.append("# Results: the paper's experiments on the simulated arm\n")
    lines.append(f'Generated by `dobhsmic report{" --quick" if quick else ""} --seeds '
                 f'{",".join(map(str, seeds))}` on {now} ({wall_s / 60:.1f} min wall, '
                 f'{workers} worker processes). Profile `paper_like` (DESIGN.md section 7), '
                 'timing of DESIGN.md section 5 (controller engaged 2 s after motion start, '
                 'ramped for 4 s, metrics window from 6 s after motion start to the end of the '
                 'motion), '
                 'metrics of section 9 (tool0 Fz unless an axis is named; "filtered sensor" = '
                 'eq. 12 + 10 Hz zero-phase Butterworth). "mean" and "worst" are over seeds '
                 f'{", ".join(map(str, seeds))}. Gain sets: {", ".join(f"`{s}`" for s in sets)}'
                 ' (config/gain_sets/). The observer of experiments 2-4 uses the K_I of the '
                 "row's gain set (`paper`: K_I = diag(1, 10, 5, 0.5, 1, 0.01)) with no "
                 "compensation except experiment 4's iterative one; rows named "
                 '`<set>_calibrated` (experiments 3 and 4, never the paper set) load the '
                 'sensor-free free-space calibration of the observer instead (see the notes; '
                 "no F/T value is used). The `paper` rows are the paper's gains as-is. "
                 'Experiment 1 reports '
                 'several observer variants; every experiment-1 row names its variant '
                 '(observer K_I, smooth-sign scale of the eq. 2 friction, compensation kind), '
                 'and `paper` is the paper-gain result without any compensation.\n')
    if errors:
        lines.append('## Failed jobs\n')
        for key, msg in sorted(errors.items(), key=lambda kv: str(kv[0])):
            lines.append(f'- `{"/".join(map(str, key))}`: {msg}')
        lines.append('')

    def get(*key: Any) -> list[dict[str, Any]]:
        return [results[k] for k in results if k[:len(key)] == key]

    # ---------------------------------------------------------------- targets
    tgt: list[str] = ['## Targets (issue #6; worst over seeds)\n',
                      '| target | measured (worst) | verdict | paper |', '|---|---|---|---|']
    exp1 = [r['metrics'] for r in get('exp1', 'paper')]
    if exp1:
        _exp1_target_rows(tgt, exp1, 'paper')
    for gs in rows['exp2']:
        exp2 = [r['metrics'] for r in get('exp2', gs)]
        if exp2:
            worst = _stat(_pair_values(exp2, 'sensor_filtered_vs_desired', 'max_dev_n'))[1]
            _target(tgt, f'exp2 [{gs}] filtered sensor within +/-0.2 N of desired (all forces)',
                    f'{worst:.2f} N', worst <= 0.2, '0.2 N')
    for gs in rows['exp3']:
        for f in forces3:
            runs = [r['metrics'] for k, r in results.items()
                    if k[:2] == ('exp3', gs) and k[3] == f and k[4] == 'hsmic']
            if not runs:
                continue
            mx = _stat(_pair_values(runs, 'sensor_filtered_vs_desired', 'max_dev_n'))[1]
            rm = _stat(_pair_values(runs, 'sensor_filtered_vs_desired', 'rmse_n'))[1]
            p = PAPER_TABLE3.get(f, (math.nan,) * 6)
            _target(tgt, f'exp3 [{gs}] {f:g} N: filtered sensor max dev <= 1.5 N',
                    f'{mx:.2f} N', mx <= 1.5, f'{p[0]} N')
            _target(tgt, f'exp3 [{gs}] {f:g} N: filtered sensor RMSE <= 0.5 N',
                    f'{rm:.2f} N', rm <= 0.5, f'{p[1]} N')
    for gs in rows['exp4']:
        exp4 = get('exp4', gs)
        if exp4:
            comp = [r['metrics']['compensated'] for r in exp4]
            # "Without compensation" is the row's gain set with a plain observer (for a
            # calibrated row: the uncalibrated row of the same set, seed by seed, when run).
            base = rows['exp4'].get(gs, {}).get('gain_set', gs)
            plain = {r['metrics']['uncompensated']['seed']: r['metrics']['uncompensated']
                     for r in get('exp4', base)}
            unc = [plain.get(r['metrics']['uncompensated']['seed'],
                             r['metrics']['uncompensated']) for r in exp4]
            imp = [r['metrics']['impedance'] for r in exp4]
            it = exp4[0]['iterations']
            rm = _stat(_pair_values(comp, 'sensor_filtered_vs_desired', 'rmse_n'))[1]
            mx = _stat(_pair_values(comp, 'sensor_filtered_vs_desired', 'max_dev_n'))[1]
            _target(tgt, f'exp4 [{gs}] after {it} iterations: filtered sensor RMSE <= 0.5 N',
                    f'{rm:.2f} N', rm <= 0.5, '0.84 N')
            _target(tgt, f'exp4 [{gs}] after {it} iterations: filtered sensor max dev <= 1.5 N',
                    f'{mx:.2f} N', mx <= 1.5, '2.78 N')
            ratio = max(c['pairs']['sensor_filtered_vs_desired']['rmse_n']
                        / max(u['pairs']['sensor_filtered_vs_desired']['rmse_n'], 1e-12)
                        for c, u in zip(comp, unc))
            _target(tgt, f'exp4 [{gs}] compensation halves RMSE (compensated/uncompensated '
                    '<= 0.5)', f'ratio {ratio:.2f}', ratio <= 0.5, '0.49')
            rel = max(c['pairs']['sensor_filtered_vs_desired']['rmse_n']
                      / max(i['pairs']['sensor_filtered_vs_desired']['rmse_n'], 1e-12)
                      for c, i in zip(comp, imp))
            _target(tgt, f'exp4 [{gs}] HSMIC below impedance on RMSE (HSMIC/impedance < 1)',
                    f'ratio {rel:.2f}', rel < 1.0, '0.78')
    lines.extend(tgt)
    lines.append('')
    lines.extend(_exp1_variant_matrix(results, variants))

    # ---------------------------------------------------------------- exp1
    if any(k[0] == 'exp1' for k in results):
        lines.extend(_exp1_section(results, variants, first_seed, fig_dir, out_dir))

    # ---------------------------------------------------------------- exp2
    for gs, row in rows['exp2'].items():
        exp2k = sorted(k for k in results if k[:2] == ('exp2', gs))
        if not exp2k:
            continue
        lines.append(f'## Experiment 2: sensor-fed HSMIC, row `{gs}` (paper Fig. 8)\n')
        lines.append(f'Row `{gs}`: {row["label"]}.\n')
        lines.append('| desired (N) | filtered sensor vs desired max dev mean / worst | RMSE '
                     'mean / worst | observer vs filtered sensor RMSE mean | paper |')
        lines.append('|---|---|---|---|---|')
        for f in forces2:
            ms = [results[k]['metrics'] for k in exp2k if k[3] == f]
            a = _stat(_pair_values(ms, 'sensor_filtered_vs_desired', 'max_dev_n'))
            b = _stat(_pair_values(ms, 'sensor_filtered_vs_desired', 'rmse_n'))
            c = _stat(_pair_values(ms, 'observer_vs_sensor_filtered', 'rmse_n'))
            lines.append(f'| {f:g} | {_fmt(a[0])} / {_fmt(a[1])} | {_fmt(b[0])} / '
                         f'{_fmt(b[1])} | {_fmt(c[0])} | fluctuation <= {PAPER_EXP2_BAND_N} N |')
        fig = _figure_forces(results, 'exp2', gs, forces2, first_seed, fig_dir, None)
        if fig:
            lines.append(f'\n![Fig. 8 analog]({fig.relative_to(out_dir).as_posix()})\n')

    # ---------------------------------------------------------------- exp3
    for gs, row in rows['exp3'].items():
        exp3k = [k for k in results if k[:2] == ('exp3', gs)]
        if not exp3k:
            continue
        lines.append(f'## Experiment 3: observer-fed control on the plate, row `{gs}` '
                     '(paper Table 3, Fig. 10)\n')
        lines.append(f'Row `{gs}`: {row["label"]}; the impedance rows use the same gain set '
                     'and observer.\n')
        lines.append('Max deviation / RMSE in N, "mean (worst)" over seeds; paper values in '
                     'the last columns (HSMIC rows).\n')
        lines.append('| desired (N) | controller | filtered sensor vs desired | observer vs '
                     'desired | observer vs filtered sensor | naive vs filtered sensor | paper '
                     'sensor vs desired | paper observer vs desired | paper observer vs sensor |')
        lines.append('|---|---|---|---|---|---|---|---|---|')
        for f in forces3:
            for kind in ('hsmic', 'impedance'):
                ms = [results[k]['metrics'] for k in exp3k if k[3] == f and k[4] == kind]
                if not ms:
                    continue
                cells = []
                for pair in ('sensor_filtered_vs_desired', 'observer_vs_desired',
                             'observer_vs_sensor_filtered', 'naive_vs_sensor_filtered'):
                    a = _stat(_pair_values(ms, pair, 'max_dev_n'))
                    b = _stat(_pair_values(ms, pair, 'rmse_n'))
                    cells.append(f'{_fmt(a[0])} ({_fmt(a[1])}) / {_fmt(b[0])} ({_fmt(b[1])})')
                p3 = PAPER_TABLE3.get(f)
                paper_cells = (['-'] * 3 if p3 is None or kind != 'hsmic' else
                               [f'{p3[0]} / {p3[1]}', f'{p3[2]} / {p3[3]}',
                                f'{p3[4]} / {p3[5]}'])
                lines.append(f'| {f:g} | {kind} | ' + ' | '.join(cells + paper_cells) + ' |')
        fig = _figure_forces(results, 'exp3', gs, forces3, first_seed, fig_dir, 'hsmic')
        if fig:
            lines.append(f'\n![Fig. 10 analog]({fig.relative_to(out_dir).as_posix()})\n')

    # ---------------------------------------------------------------- exp4
    for gs, row in rows['exp4'].items():
        exp4 = get('exp4', gs)
        if not exp4:
            continue
        it = exp4[0]['iterations']
        lines.append(f'## Experiment 4: curved workpiece, row `{gs}` (paper Tables 4-6, '
                     'Fig. 13)\n')
        lines.append(f'Row `{gs}`: {row["label"]}.' + (
            ' "Table 4" of this row is iteration 0, i.e. the free-space calibration alone.'
            if gs.endswith(CALIBRATED_SUFFIX) else '') + '\n')
        lines.append(f'Desired -10 N, observer-fed; planning trajectory recorded with the '
                     f'sensor-fed proportional controller at -15 N; {it} compensation '
                     'iterations (the F/T sensor is used offline only). Max deviation / RMSE '
                     'in N, "mean (worst)" over seeds, paper beside.\n')
        tables = (('uncompensated', 'Table 4: HSMIC without compensation', PAPER_TABLE4),
                  ('compensated', f'Table 5: HSMIC after {it} iterations', PAPER_TABLE5),
                  ('impedance', 'Table 6: ordinary impedance, same compensation',
                   PAPER_TABLE6))
        for key4, title, paper4 in tables:
            lines.append(f'**{title}**\n')
            lines.append('| comparison | max dev mean (worst) | RMSE mean (worst) | paper max '
                         'dev | paper RMSE |')
            lines.append('|---|---|---|---|---|')
            ms = [r['metrics'][key4] for r in exp4]
            for pair in ('observer_vs_desired', 'sensor_filtered_vs_desired',
                         'observer_vs_sensor_filtered', 'naive_vs_sensor_filtered'):
                a = _stat(_pair_values(ms, pair, 'max_dev_n'))
                b = _stat(_pair_values(ms, pair, 'rmse_n'))
                pp = paper4.get(pair)
                lines.append(f'| {PAIR_LABELS[pair]} | {_fmt(a[0])} ({_fmt(a[1])}) | '
                             f'{_fmt(b[0])} ({_fmt(b[1])}) | '
                             f'{"-" if pp is None else pp[0]} | {"-" if pp is None else pp[1]} |')
            lines.append('')
        lines.append('Compensation history (filtered sensor vs desired RMSE, N, per seed):\n')
        lines.append('| seed | ' + ' | '.join(f'iter {i}' for i in range(it + 1)) + ' |')
        lines.append('|---|' + '---|' * (it + 1))
        for r in exp4:
            vals = _pair_values(r['history'], 'sensor_filtered_vs_desired', 'rmse_n')
            seed = r['metrics']['compensated']['seed']
            lines.append(f'| {seed} | ' + ' | '.join(_fmt(v) for v in vals) + ' |')
        nc = [r['metrics']['no_controller'] for r in exp4]
        lines.append('\nPlanned trajectory without a force controller (Fig. 13 a): exact '
                     'contact force Fz mean over the window, per seed: ' + ', '.join(
                         _fmt(_window_mean(m)) for m in nc) + ' N.\n')
        fig = _figure_exp4(results, gs, first_seed, fig_dir)
        if fig:
            lines.append(f'![Fig. 13 analog]({fig.relative_to(out_dir).as_posix()})\n')
    lines.append('## Reasons for the misses, and notes\n')
    if notes:
        lines.append(f'(From `{NOTES_FILE}`, maintained by hand; regenerating RESULTS.md keeps '
                     'it.)\n')
        lines.append(notes.strip() + '\n')
    else:
        lines.append(f'(`{NOTES_FILE}` is missing: no notes.)\n')
    lines.append('## Reproduce\n')
    lines.append('```\ndobhsmic report --seeds ' + ','.join(map(str, seeds))
                 + (' --quick' if quick else '') + '\n'
                 'dobhsmic experiment config/scenarios/exp3.yaml --set '
                 'controller.desired_force_n=-40 --seed 0 --out results/exp3_40\n'
                 'dobhsmic compensate config/scenarios/exp4.yaml --iterations 8 --out '
                 'results/exp4/compensation.npz\n```\n')
    return '\n'.join(lines) + '\n'


def _exp1_checks(ms: Sequence[dict[str, Any]]) -> list[tuple[str, str, bool, str]]:
    """Experiment-1 targets over runs ``ms``: ``(target, measured worst, pass, paper)``."""
    rows: list[tuple[str, str, bool, str]] = []
    for axis, limit in EXP1_TARGETS:
        worst = _stat([m['axes'][axis]['max_dev'] for m in ms if m.get('axes')])[1]
        rows.append((f'max abs d{axis.upper()} <= {limit:g} N', f'{worst:.2f} N',
                     bool(worst <= limit), f'{PAPER_EXP1[axis]} N'))
    settle = [_settle_worst(m, ('fx', 'fy', 'fz')) for m in ms]
    worst_settle = max(float(v) for v in settle if v is not None)
    rows.append((f'settle time (fx, fy, fz within 3 N for good) <= {EXP1_SETTLE_TARGET_S:g} s',
                 'never' if math.isinf(worst_settle) else f'{worst_settle:.2f} s',
                 bool(worst_settle <= EXP1_SETTLE_TARGET_S), '2 s (Z), 6 s (X, Y)'))
    ratios = []
    for m in ms:
        o = m['pairs']['observer_vs_sensor_filtered']['rmse_n']
        nv = m['pairs']['naive_vs_sensor_filtered']['rmse_n']
        ratios.append(o / nv if nv > 0 else math.inf)
    rows.append(('observer RMSE <= 1/3 of naive RMSE (Fz)', f'ratio {max(ratios):.2f}',
                 bool(max(ratios) <= EXP1_NAIVE_RATIO_TARGET), '-'))
    return rows


def _variant_label(ms: Sequence[dict[str, Any]], name: str) -> str:
    variant = ms[0].get('observer_variant') or {}
    return str(variant.get('label', name))


def _exp1_target_rows(tgt: list[str], ms: Sequence[dict[str, Any]], name: str) -> None:
    label = _variant_label(ms, name)
    for target, measured, ok, paper in _exp1_checks(ms):
        _target(tgt, f'exp1 [`{name}`: {label}] observer vs filtered sensor, {target}',
                measured, ok, paper)


def _exp1_runs(results: dict[tuple[Any, ...], dict[str, Any]],
               name: str) -> list[dict[str, Any]]:
    return [results[k]['metrics'] for k in sorted(
        (k for k in results if k[0] == 'exp1' and k[1] == name), key=lambda k: k[2])]


def _exp1_variant_matrix(results: dict[tuple[Any, ...], dict[str, Any]],
                         variants: dict[str, list[str]]) -> list[str]:
    """Experiment-1 targets (rows) against every observer variant (columns)."""
    present = [v for v in variants if _exp1_runs(results, v)]
    if not present:
        return []
    lines = ['### Experiment 1 targets by observer variant (worst over seeds)\n']
    for v in present:
        ms = _exp1_runs(results, v)
        lines.append(f'- `{v}`: {_variant_label(ms, v)}; overrides '
                     f'`{" ".join(variants[v]) or "(none)"}`')
    lines.append('')
    lines.append('| target | ' + ' | '.join(f'`{v}`' for v in present) + ' | paper |')
    lines.append('|---|' + '---|' * (len(present) + 1))
    checks = {v: _exp1_checks(_exp1_runs(results, v)) for v in present}
    for i, (target, _, _, paper) in enumerate(checks[present[0]]):
        cells = []
        for v in present:
            _, measured, ok, _ = checks[v][i]
            cells.append(f'{measured} {"PASS" if ok else "MISS"}')
        lines.append(f'| {target} | ' + ' | '.join(cells) + f' | {paper} |')
    lines.append('')
    return lines


def _exp1_section(results: dict[tuple[Any, ...], dict[str, Any]],
                  variants: dict[str, list[str]], first_seed: int, fig_dir: Path,
                  out_dir: Path) -> list[str]:
    """The experiment-1 section: per-variant six-axis tables and Fig. 7 analogs."""
    lines = ['## Experiment 1: observer against the filtered sensor (paper Fig. 7)\n',
             'No force controller; tool in contact with the plate, 150 mm along base X at '
             '10 mm/s. Observer and naive estimate against the filtered sensor, all six '
             'axes, over the window (N or N m). The naive estimate does not depend on the '
             'observer variant except through the smooth-sign scale of its friction term.\n']
    for name in variants:
        ms = _exp1_runs(results, name)
        if not ms:
            continue
        lines.append(f'### Variant `{name}`: {_variant_label(ms, name)}\n')
        lines.append('| axis | observer max dev mean / worst | observer RMSE mean / worst | '
                     'naive max dev mean / worst | naive RMSE mean / worst | paper max dev |')
        lines.append('|---|---|---|---|---|---|')
        for axis in AXES:
            om = _stat([m['axes'][axis]['max_dev'] for m in ms])
            orr = _stat([m['axes'][axis]['rmse'] for m in ms])
            nm = _stat([m['naive_axes'][axis]['max_dev'] for m in ms])
            nr = _stat([m['naive_axes'][axis]['rmse'] for m in ms])
            lines.append(f'| {axis} | {_fmt(om[0])} / {_fmt(om[1])} | {_fmt(orr[0])} / '
                         f'{_fmt(orr[1])} | {_fmt(nm[0])} / {_fmt(nm[1])} | {_fmt(nr[0])} / '
                         f'{_fmt(nr[1])} | {PAPER_EXP1[axis]} |')
        st = {a: _stat([(m.get('observer_settle_time_per_axis_s') or {}).get(a)
                        for m in ms]) for a in ('fx', 'fy', 'fz')}
        never = {a: sum(1 for m in ms
                        if (m.get('observer_settle_time_per_axis_s') or {}).get(a) is None)
                 for a in ('fx', 'fy', 'fz')}
        lines.append('\nObserver settle time (within 3 N of the filtered sensor for good), '
                     'mean / worst of the seeds that settle: ' + ', '.join(
                         f'{a} {_fmt(v[0])} / {_fmt(v[1])} s'
                         + (f' ({never[a]} of {len(ms)} seeds never)' if never[a] else '')
                         + f' (paper {PAPER_EXP1_SETTLE[a]} s)' for a, v in st.items())
                     + f'. Initial contact force (exact): {ms[0]["initial_contact_force_n"]:.1f}'
                     ' N.')
        cal = ms[0].get('calibration')
        if cal:
            lines.append(f'Free-space calibration: motion {cal["lift_m"] * 1000:.0f} mm above '
                         f'the plate, calibration observer K_I = {cal["observer_gain_per_s"]:g} '
                         f'1/s, residual smoothed over {cal["smoothing_s"]:g} s, independent '
                         'noise; table mean (N m, joints 1-6, first seed) '
                         + ', '.join(f'{v:.2f}' for v in cal['table_mean_nm']) + '.')
        lines.append('')
        fig = _figure_exp1(results, first_seed, fig_dir, name)
        if fig:
            lines.append(f'![Fig. 7 analog, {name}]({fig.relative_to(out_dir).as_posix()})\n')
    return lines


def _window_mean(m: dict[str, Any]) -> float | None:
    value = m.get('contact_fz_window_mean_n')
    return None if value is None else float(value)


# ----------------------------------------------------------------------------- figures


def _figure_exp1(results: dict[tuple[Any, ...], dict[str, Any]], seed: int,
                 fig_dir: Path, variant: str = 'paper') -> Path | None:
    from sim_bridge.experiment import plot_six_axes

    r = results.get(('exp1', variant, seed))
    if not r or r.get('series') is None:
        return None
    s = r['series']
    m = r['metrics']
    suffix = '' if variant == 'paper' else f'_{variant}'
    label = (m.get('observer_variant') or {}).get('label', variant)
    return plot_six_axes(fig_dir / f'fig07_exp1_observer_vs_sensor{suffix}.png', s['t_s'],
                         s['sensor_tool0'], s['sensor_filtered_tool0'], s['observer_wrench'],
                         m['window_s'], f'Experiment 1 (Fig. 7 analog), {m["profile"]}, seed '
                         f'{seed}\n{label}', naive_tool0=s['naive_wrench'])


def _figure_forces(results: dict[tuple[Any, ...], dict[str, Any]], exp: str, gs: str,
                   forces: list[float], seed: int, fig_dir: Path,
                   kind: str | None) -> Path | None:
    from sim_bridge.experiment import _pyplot, plot_force

    keys = []
    for f in forces:
        key = (exp, gs, seed, f) + ((kind,) if kind else ())
        if key in results and results[key].get('series') is not None:
            keys.append((f, key))
    if not keys:
        return None
    plt = _pyplot()
    fig, axes = plt.subplots(len(keys), 1, figsize=(9, 3.2 * len(keys)))
    axes = np.atleast_1d(axes)
    for ax, (f, key) in zip(axes, keys):
        s = results[key]['series']
        m = results[key]['metrics']
        plot_force(Path('unused'), s['t_s'], s['sensor_tool0'][:, 2],
                   s['sensor_filtered_tool0'][:, 2],
                   s['observer_wrench'][:, 2] if exp == 'exp3' else None, f, m['window_s'],
                   f'{exp} F_d = {f:g} N, {m["controller"]} ({m["force_source"]}-fed), gain set '
                   f'{gs}, seed {seed}', ax=ax)
    fig.tight_layout()
    name = {'exp2': 'fig08_exp2_sensor_fed', 'exp3': 'fig10_exp3_observer_fed'}[exp]
    path = fig_dir / f'{name}_{gs}.png'
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


def _figure_exp4(results: dict[tuple[Any, ...], dict[str, Any]], gs: str, seed: int,
                 fig_dir: Path) -> Path | None:
    from sim_bridge.experiment import _pyplot, plot_force

    r = results.get(('exp4', gs, seed))
    if not r or r.get('series') is None:
        return None
    plt = _pyplot()
    fig, axes = plt.subplots(4, 1, figsize=(9, 12))
    titles = (('no_controller', '(a) planned trajectory, no force controller'),
              ('uncompensated', '(b) HSMIC without compensation'),
              ('compensated', f'(c) HSMIC, {r["iterations"]} compensation iterations'),
              ('impedance', f'(d) ordinary impedance, {r["iterations"]} iterations'))
    for ax, (key, title) in zip(axes, titles):
        s = r['series'][key]
        m = r['metrics'][key]
        plot_force(Path('unused'), s['t_s'], s['sensor_tool0'][:, 2],
                   s['sensor_filtered_tool0'][:, 2], s['observer_wrench'][:, 2],
                   None if key == 'no_controller' else -10.0, m['window_s'],
                   f'{title} (gain set {gs}, seed {seed})', ax=ax)
    fig.tight_layout()
    path = fig_dir / f'fig13_exp4_curved_{gs}.png'
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path
