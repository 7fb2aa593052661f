"""Experiment 1 in RESULTS.md: per observer variant, six-axis tables and the Fig. 7 analog."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

from sim_experiments.report.figures import figure_exp1
from sim_experiments.report.paper import AXES, PAPER_EXP1, PAPER_EXP1_SETTLE
from sim_experiments.report.stats import Results, fmt, stat


def exp1_runs(results: Results, name: str) -> list[dict[str, Any]]:
    """Metrics of every seed of experiment-1 variant ``name``, in seed order."""
    return [results[k]['metrics'] for k in sorted(
        (k for k in results if k[0] == 'exp1' and k[1] == name), key=lambda k: k[2])]


def variant_label(ms: Sequence[dict[str, Any]], name: str) -> str:
    """The recorded label of an observer variant (its name when none is recorded)."""
    variant = ms[0].get('observer_variant') or {}
    return str(variant.get('label', name))


def _axis_table(ms: Sequence[dict[str, Any]]) -> list[str]:
    """Observer and naive estimate against the filtered sensor, all six axes."""
    lines = ['| axis | observer max dev mean / worst | observer RMSE mean / worst | '
             'naive max dev mean / worst | naive RMSE mean / worst | paper max dev |',
             '|---|---|---|---|---|---|']
    for axis in AXES:
        om = stat([m['axes'][axis]['max_dev'] for m in ms])
        orr = stat([m['axes'][axis]['rmse'] for m in ms])
        nm = stat([m['naive_axes'][axis]['max_dev'] for m in ms])
        nr = stat([m['naive_axes'][axis]['rmse'] for m in ms])
        lines.append(f'| {axis} | {fmt(om[0])} / {fmt(om[1])} | {fmt(orr[0])} / '
                     f'{fmt(orr[1])} | {fmt(nm[0])} / {fmt(nm[1])} | {fmt(nr[0])} / '
                     f'{fmt(nr[1])} | {PAPER_EXP1[axis]} |')
    return lines


def _settle_line(ms: Sequence[dict[str, Any]]) -> str:
    """Observer settle time per force axis and the initial contact force."""
    st = {a: stat([(m.get('observer_settle_time_per_axis_s') or {}).get(a)
                   for m in ms]) for a in ('fx', 'fy', 'fz')}
    never = {a: sum(1 for m in ms
                    if (m.get('observer_settle_time_per_axis_s') or {}).get(a) is None)
             for a in ('fx', 'fy', 'fz')}
    return ('\nObserver settle time (within 3 N of the filtered sensor for good), '
            'mean / worst of the seeds that settle: ' + ', '.join(
                f'{a} {fmt(v[0])} / {fmt(v[1])} s'
                + (f' ({never[a]} of {len(ms)} seeds never)' if never[a] else '')
                + f' (paper {PAPER_EXP1_SETTLE[a]} s)' for a, v in st.items())
            + f'. Initial contact force (exact): {ms[0]["initial_contact_force_n"]:.1f}'
            ' N.')


def _calibration_line(cal: dict[str, Any]) -> str:
    """How the free-space calibration of a variant was made."""
    return (f'Free-space calibration: motion {cal["lift_m"] * 1000:.0f} mm above '
            f'the plate, calibration observer K_I = {cal["observer_gain_per_s"]:g} '
            f'1/s, residual smoothed over {cal["smoothing_s"]:g} s, independent '
            'noise; table mean (N m, joints 1-6, first seed) '
            + ', '.join(f'{v:.2f}' for v in cal['table_mean_nm']) + '.')


def exp1_section(results: Results, variants: dict[str, list[str]], first_seed: int,
                 fig_dir: Path, out_dir: Path) -> list[str]:
    """The experiment-1 section: per-variant six-axis tables and Fig. 7 analogs."""
    lines = ['## Experiment 1: observer against the filtered sensor (paper Fig. 7)\n',
             'No force controller; tool in contact with the plate, 150 mm along base X at '
             '10 mm/s. Observer and naive estimate against the filtered sensor, all six '
             'axes, over the window (N or N m). The naive estimate does not depend on the '
             'observer variant except through the smooth-sign scale of its friction term.\n']
    for name in variants:
        ms = exp1_runs(results, name)
        if not ms:
            continue
        lines.append(f'### Variant `{name}`: {variant_label(ms, name)}\n')
        lines.extend(_axis_table(ms))
        lines.append(_settle_line(ms))
        cal = ms[0].get('calibration')
        if cal:
            lines.append(_calibration_line(cal))
        lines.append('')
        fig = figure_exp1(results, first_seed, fig_dir, name)
        if fig:
            lines.append(f'![Fig. 7 analog, {name}]({fig.relative_to(out_dir).as_posix()})\n')
    return lines
