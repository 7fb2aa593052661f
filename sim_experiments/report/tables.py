"""Experiments 2-4 in RESULTS.md: one section per row, in the layout of the paper's tables."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from sim_experiments.report.figures import figure_exp4, figure_forces
from sim_experiments.report.paper import (
    PAIR_LABELS,
    PAPER_EXP2_BAND_N,
    PAPER_TABLE3,
    PAPER_TABLE4,
    PAPER_TABLE5,
    PAPER_TABLE6,
)
from sim_experiments.report.rows import CALIBRATED_SUFFIX
from sim_experiments.report.stats import (
    Results,
    Rows,
    fmt,
    matching,
    pair_values,
    stat,
    window_mean,
)

PAIRS = ('sensor_filtered_vs_desired', 'observer_vs_desired', 'observer_vs_sensor_filtered',
         'naive_vs_sensor_filtered')


def _figure_link(fig: Path | None, out_dir: Path, caption: str) -> list[str]:
    return [f'\n![{caption}]({fig.relative_to(out_dir).as_posix()})\n'] if fig else []


def exp2_sections(results: Results, rows: Rows, forces2: list[float], first_seed: int,
                  fig_dir: Path, out_dir: Path) -> list[str]:
    """Experiment 2 (sensor-fed HSMIC, paper Fig. 8), one section per row."""
    lines: list[str] = []
    for gs, row in rows.items():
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
            a = stat(pair_values(ms, 'sensor_filtered_vs_desired', 'max_dev_n'))
            b = stat(pair_values(ms, 'sensor_filtered_vs_desired', 'rmse_n'))
            c = stat(pair_values(ms, 'observer_vs_sensor_filtered', 'rmse_n'))
            lines.append(f'| {f:g} | {fmt(a[0])} / {fmt(a[1])} | {fmt(b[0])} / '
                         f'{fmt(b[1])} | {fmt(c[0])} | fluctuation <= {PAPER_EXP2_BAND_N} N |')
        fig = figure_forces(results, 'exp2', gs, forces2, first_seed, fig_dir, None)
        lines.extend(_figure_link(fig, out_dir, 'Fig. 8 analog'))
    return lines


def _exp3_row(ms: list[dict[str, Any]], f: float, kind: str) -> str:
    """One controller at one desired force: the four pairs, and the paper for HSMIC."""
    cells = []
    for pair in PAIRS:
        a = stat(pair_values(ms, pair, 'max_dev_n'))
        b = stat(pair_values(ms, pair, 'rmse_n'))
        cells.append(f'{fmt(a[0])} ({fmt(a[1])}) / {fmt(b[0])} ({fmt(b[1])})')
    p3 = PAPER_TABLE3.get(f)
    paper_cells = (['-'] * 3 if p3 is None or kind != 'hsmic' else
                   [f'{p3[0]} / {p3[1]}', f'{p3[2]} / {p3[3]}', f'{p3[4]} / {p3[5]}'])
    return f'| {f:g} | {kind} | ' + ' | '.join(cells + paper_cells) + ' |'


def exp3_sections(results: Results, rows: Rows, forces3: list[float], first_seed: int,
                  fig_dir: Path, out_dir: Path) -> list[str]:
    """Experiment 3 (observer-fed control on the plate, paper Table 3 and Fig. 10)."""
    lines: list[str] = []
    for gs, row in rows.items():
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
                if ms:
                    lines.append(_exp3_row(ms, f, kind))
        fig = figure_forces(results, 'exp3', gs, forces3, first_seed, fig_dir, 'hsmic')
        lines.extend(_figure_link(fig, out_dir, 'Fig. 10 analog'))
    return lines


def _exp4_tables(exp4: list[dict[str, Any]], it: int) -> list[str]:
    """Tables 4-6: without compensation, after ``it`` iterations, ordinary impedance."""
    lines: list[str] = []
    tables = (('uncompensated', 'Table 4: HSMIC without compensation', PAPER_TABLE4),
              ('compensated', f'Table 5: HSMIC after {it} iterations', PAPER_TABLE5),
              ('impedance', 'Table 6: ordinary impedance, same compensation', PAPER_TABLE6))
    for key4, title, paper4 in tables:
        lines.append(f'**{title}**\n')
        lines.append('| comparison | max dev mean (worst) | RMSE mean (worst) | paper max '
                     'dev | paper RMSE |')
        lines.append('|---|---|---|---|---|')
        ms = [r['metrics'][key4] for r in exp4]
        for pair in ('observer_vs_desired', 'sensor_filtered_vs_desired',
                     'observer_vs_sensor_filtered', 'naive_vs_sensor_filtered'):
            a = stat(pair_values(ms, pair, 'max_dev_n'))
            b = stat(pair_values(ms, pair, 'rmse_n'))
            pp = paper4.get(pair)
            lines.append(f'| {PAIR_LABELS[pair]} | {fmt(a[0])} ({fmt(a[1])}) | '
                         f'{fmt(b[0])} ({fmt(b[1])}) | '
                         f'{"-" if pp is None else pp[0]} | {"-" if pp is None else pp[1]} |')
        lines.append('')
    return lines


def _exp4_history(exp4: list[dict[str, Any]], it: int) -> list[str]:
    """Filtered sensor vs desired RMSE per compensation iteration and seed."""
    lines = ['Compensation history (filtered sensor vs desired RMSE, N, per seed):\n',
             '| seed | ' + ' | '.join(f'iter {i}' for i in range(it + 1)) + ' |',
             '|---|' + '---|' * (it + 1)]
    for r in exp4:
        vals = pair_values(r['history'], 'sensor_filtered_vs_desired', 'rmse_n')
        seed = r['metrics']['compensated']['seed']
        lines.append(f'| {seed} | ' + ' | '.join(fmt(v) for v in vals) + ' |')
    return lines


def exp4_sections(results: Results, rows: Rows, first_seed: int, fig_dir: Path,
                  out_dir: Path) -> list[str]:
    """Experiment 4 (curved workpiece, paper Tables 4-6 and Fig. 13), one section per row."""
    lines: list[str] = []
    for gs, row in rows.items():
        exp4 = matching(results, 'exp4', gs)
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
        lines.extend(_exp4_tables(exp4, it))
        lines.extend(_exp4_history(exp4, it))
        nc = [r['metrics']['no_controller'] for r in exp4]
        lines.append('\nPlanned trajectory without a force controller (Fig. 13 a): exact '
                     'contact force Fz mean over the window, per seed: ' + ', '.join(
                         fmt(window_mean(m)) for m in nc) + ' N.\n')
        fig = figure_exp4(results, gs, first_seed, fig_dir)
        if fig:
            lines.append(f'![Fig. 13 analog]({fig.relative_to(out_dir).as_posix()})\n')
    return lines
