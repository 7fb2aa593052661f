"""``dobhsmic report``: the job list, the process pool and the RESULTS.md it writes."""

from __future__ import annotations

from collections.abc import Callable, Sequence
import json
from pathlib import Path
import sys
import time
from typing import Any

from dobhsmic.core.paths import share_dir
from sim_experiments.executors import Job as BatchJob, Progress, executor, run_jobs
from sim_experiments.loading import load_scenario
from sim_experiments.report.jobs import (
    QUICK_ITERATIONS,
    job_exp1,
    job_exp4,
    job_identify,
    job_single,
)
from sim_experiments.report.markdown import NOTES_FILE, build_markdown
from sim_experiments.report.robots import robot_jobs
from sim_experiments.report.rows import available_gain_sets, exp1_variants, report_rows
from sim_experiments.report.stats import Results

Job = tuple[tuple[Any, ...], Callable[..., dict[str, Any]], tuple[Any, ...]]


def _build_jobs(seeds: Sequence[int], quick: bool, work: Path, variants: dict[str, list[str]],
                rows: dict[str, dict[str, dict[str, Any]]], forces2: list[float],
                forces3: list[float]) -> list[Job]:
    """``(key, function, args)`` of every job; the first seed keeps its figure series."""
    first = min(seeds)
    jobs: list[Job] = []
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
    return jobs


def _job_cost(key: tuple[Any, ...], quick: bool, variants: dict[str, list[str]]) -> float:
    """Rough cost of a job in runs (progress estimate only)."""
    if key[0] == 'exp1':
        calibrated = any('free_space_calibration=true' in ' '.join(v) for v in variants.values())
        return float(len(variants) + (1 if calibrated else 0))
    if key[0] == 'exp4':
        return float((QUICK_ITERATIONS if quick else 8) + 4)
    if key[0] == 'robot':
        return 4.0                     # calibration + a lockstep run through three processes
    return 1.0


def _run_jobs(jobs: list[Job], workers: int, cost: dict[tuple[Any, ...], float],
              progress: bool, banner: str, scheduler: str | None = None,
              ) -> tuple[Results, dict[tuple[Any, ...], str]]:
    """Run the jobs on :mod:`sim_experiments.executors` (a failed job is an error entry)."""
    batch = [BatchJob(key, fn, args, cost[key]) for key, fn, args in jobs]
    if progress:
        sys.stderr.write(f'report: {len(jobs)} jobs ({sum(cost.values()):.0f} runs) {banner}\n')
        sys.stderr.flush()
    with executor(workers, scheduler) as pool:
        results, errors = run_jobs(batch, pool, Progress('report', batch, progress))
    return dict(results), dict(errors)  # type: ignore[arg-type]


def _identify_first(jobs: list[Job], seeds: Sequence[int], workers: int,
                    progress: bool, scheduler: str | None = None) -> None:
    """Identify every seed's robot before the jobs that load it (no two workers race)."""
    if not any('identified_model=auto' in repr(args) for _, _, args in jobs):
        return
    ident = [(('identify', seed), job_identify, (seed,)) for seed in seeds]
    _, errors = _run_jobs(ident, workers, {j[0]: 6.0 for j in ident}, progress,
                          "identification of every seed's robot", scheduler)
    for key, message in errors.items():
        sys.stderr.write(f'report: {"/".join(map(str, key))} failed: {message}\n')


def _flatten_exp1(results: Results) -> Results:
    """``('exp1', seed)`` job results -> ``('exp1', variant, seed)`` entries."""
    out: Results = {}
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


def _write_raw(work: Path, results: Results) -> None:
    """``report_raw.json``: every job's metrics (no series)."""
    (work / 'report_raw.json').write_text(json.dumps(
        {'/'.join(map(str, k)): {kk: vv for kk, vv in v.items()
                                 if kk not in ('series', 'planned_positions_m')}
         for k, v in results.items()}, indent=1, default=float))


def run_report(seeds: Sequence[int] = (0, 1, 2, 3, 4), quick: bool = False, workers: int = 2,
               out_file: Path | None = None, work_dir: Path | None = None,
               gain_sets: Sequence[str] | None = None, progress: bool = True,
               robots: bool = True, scheduler: str | None = None) -> Path:
    """Run every experiment for ``seeds`` and write RESULTS.md (:mod:`sim_experiments.report`).

    Args:
        seeds: Seeds to run.
        quick: Short smoke-test runs (not the contract).
        workers: Process pool size (0: every job in this process, one after the other).
        out_file: Results file (default ``docs/RESULTS.md`` of the share directory).
        work_dir: Directory of the individual runs (default ``results/report``).
        gain_sets: Gain sets to report (default :func:`available_gain_sets`).
        progress: Show a progress line on a terminal.
        robots: Add the table of robots (:mod:`sim_experiments.report.robots`: one job per
            arm through the ROS nodes, first seed).
        scheduler: Address of a Dask distributed scheduler to run the jobs on instead of
            local processes (:mod:`sim_experiments.executors`).

    Returns:
        The results file.
    """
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
    variants = exp1_variants(sets)
    rows = {exp: report_rows(sets, exp) for exp in ('exp2', 'exp3', 'exp4')}
    jobs = _build_jobs(seeds, quick, work, variants, rows, forces2, forces3)
    if robots:
        jobs = robot_jobs(min(seeds), quick, work) + jobs   # long jobs first
    # Cost of each job in contact-run equivalents, for the progress estimate.
    cost = {job[0]: _job_cost(job[0], quick, variants) for job in jobs}
    where = scheduler or f'{workers} workers'
    banner = (f'on {where}, seeds {",".join(map(str, seeds))}, gain sets '
              f'{",".join(sets)}, exp1 variants {",".join(variants)}')
    wall0 = time.perf_counter()
    _identify_first(jobs, seeds, workers, progress, scheduler)
    results, errors = _run_jobs(jobs, workers, cost, progress, banner, scheduler)
    wall = time.perf_counter() - wall0
    results = _flatten_exp1(results)
    errors = {(k if k[0] != 'exp1' else ('exp1', 'all variants') + k[1:]): v
              for k, v in errors.items()}
    _write_raw(work, results)
    notes_file = root / NOTES_FILE
    notes = notes_file.read_text(encoding='utf-8') if notes_file.exists() else None
    text = build_markdown(results, errors, seeds=list(seeds), sets=sets, forces2=forces2,
                          forces3=forces3, quick=quick, wall_s=wall, fig_dir=fig_dir,
                          out_dir=out.parent, first_seed=min(seeds), variants=variants,
                          notes=notes, workers=workers, rows=rows)
    out.write_text(text, encoding='utf-8')
    return out
