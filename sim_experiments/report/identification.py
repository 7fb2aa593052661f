"""The issue-14 section of RESULTS.md: identify once, track any path.

Every figure of the issue's table, worst over seeds: *now* (the rows without a per-path
run: the ``paper`` exp1 variant, the uncompensated ``sim_tuned`` rows), *identified* (the
identified model, friction at the encoder velocity), *identified, fast* (the stop-transient
remedy: point-contact wrench estimate and K_I = 10) and the target; the stop transient
(item 3: the observer error before and in the last 0.5 s of the motion, with the noise it
passes, and its figure, first seed); then the identified parameters against the simulator's
truth for the first seed.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from sim_experiments.report.figures import figure_stop_transient
from sim_experiments.report.paper import (
    ISSUE14_EXP1_MAX_N,
    ISSUE14_EXP2_MAX_N,
    ISSUE14_EXP3_TARGETS_N,
    ISSUE14_EXP4_TARGETS_N,
    ISSUE14_RATIO_TARGET,
)
from sim_experiments.report.rows import FAST_SUFFIX, IDENTIFIED_SUFFIX
from sim_experiments.report.stats import Results, fmt, matching, pair_values, stat


def _exp1(results: Results, variant: str, axis: str, key: str = 'max_dev') -> float:
    ms = [r['metrics'] for r in matching(results, 'exp1', variant)]
    return stat([m['axes'][axis][key] for m in ms if m.get('axes')])[1]


def _exp1_noise(results: Results, variant: str, axis: str) -> float:
    ms = [r['metrics'] for r in matching(results, 'exp1', variant)]
    return stat([(m.get('observer_noise_above_10hz') or {}).get(axis) for m in ms])[1]


def _exp2(results: Results, row: str) -> float:
    ms = [r['metrics'] for r in matching(results, 'exp2', row)]
    return stat(pair_values(ms, 'sensor_filtered_vs_desired', 'max_dev_n'))[1]


def _exp3(results: Results, row: str, force: float, key: str) -> float:
    ms = [r['metrics'] for k, r in results.items()
          if k[:2] == ('exp3', row) and k[3] == force and k[4] == 'hsmic']
    return stat(pair_values(ms, 'sensor_filtered_vs_desired', key))[1]


def _exp4(results: Results, row: str, run: str, key: str) -> float:
    ms = [r['metrics'][run] for r in matching(results, 'exp4', row)]
    return stat(pair_values(ms, 'sensor_filtered_vs_desired', key))[1]


def _exp4_ratio(results: Results, row: str, run: str) -> float:
    vals = []
    for r in matching(results, 'exp4', row):
        a = r['metrics'][run]['pairs']['sensor_filtered_vs_desired']['rmse_n']
        b = r['metrics']['impedance']['pairs']['sensor_filtered_vs_desired']['rmse_n']
        vals.append(a / max(b, 1e-12))
    return stat(vals)[1]


def _cells(values: Sequence[float], limit: float) -> list[str]:
    return [('-' if v != v else f'{fmt(v)} ' + ('PASS' if v <= limit else 'MISS'))
            for v in values]


def issue14_table(results: Results, gain_set: str, forces3: Sequence[float]) -> list[str]:
    """The issue's table: now / identified / identified, fast / target (worst over seeds)."""
    ident, fast = gain_set + IDENTIFIED_SUFFIX, gain_set + FAST_SUFFIX
    lines = ['| figure (worst over seeds) | now | identified | identified, fast | target |',
             '|---|---|---|---|---|']

    def row(name: str, values: Sequence[float], limit: float, target: str) -> None:
        lines.append(f'| {name} | ' + ' | '.join(_cells(values, limit)) + f' | {target} |')

    for axis in ('fz', 'fy', 'fx'):
        limit = ISSUE14_EXP1_MAX_N[axis]
        row(f'exp1 observer vs filtered sensor {axis.upper()} max, N',
            [_exp1(results, v, axis) for v in ('paper', 'identified', 'identified_fast')],
            limit, f'<= {limit:g} N')
    noise = [_exp1_noise(results, v, 'fz') for v in ('paper', 'identified', 'identified_fast')]
    lines.append('| exp1 observer Fz noise above 10 Hz (RMS), N | '
                 + ' | '.join(fmt(v, 3) for v in noise) + ' | not more than now |')
    row('exp2 sensor-fed fluctuation (max, whole window), N',
        [_exp2(results, r) for r in (gain_set, ident, fast)], ISSUE14_EXP2_MAX_N,
        f'<= {ISSUE14_EXP2_MAX_N:g} N')
    mx, rm = ISSUE14_EXP3_TARGETS_N
    for f in forces3:
        row(f'exp3 {f:g} N max, N', [_exp3(results, r, f, 'max_dev_n')
                                      for r in (gain_set, ident, fast)], mx, f'<= {mx:g} N')
        row(f'exp3 {f:g} N RMSE, N', [_exp3(results, r, f, 'rmse_n')
                                       for r in (gain_set, ident, fast)], rm, f'<= {rm:g} N')
    mx, rm = ISSUE14_EXP4_TARGETS_N
    for key, limit in (('max_dev_n', mx), ('rmse_n', rm)):
        row(f'exp4 {"max" if key == "max_dev_n" else "RMSE"} without iterative compensation, '
            'N', [_exp4(results, r, 'uncompensated', key) for r in (gain_set, ident, fast)],
            limit, f'<= {limit:g} N')
    row('HSMIC / impedance RMSE, exp4 (now: after the iterative compensation)',
        [_exp4_ratio(results, gain_set, 'compensated'),
         _exp4_ratio(results, ident, 'uncompensated'),
         _exp4_ratio(results, fast, 'uncompensated')], ISSUE14_RATIO_TARGET,
        f'<= {ISSUE14_RATIO_TARGET:g}')
    return lines


STOP_VARIANTS = ('paper', 'identified', 'identified_eq2', 'identified_contact',
                 'identified_contact_k5', 'identified_fast')
"""The experiment-1 variants of the stop-transient table (those that ran)."""
STOP_S = 0.5
"""The end of the window the stop-transient table separates, s."""


def _stop_maxima(r: dict[str, Any]) -> list[tuple[float, float]]:
    """``(max |error| before the last STOP_S, in it)`` for Fx, Fy, Fz of one exp1 run."""
    s = r['series']
    w0, w1 = (float(x) for x in r['metrics']['window_s'])
    t = s['t_s']
    err = np.abs(s['observer_wrench'] - s['sensor_filtered_tool0'])
    win = (t >= w0) & (t <= w1)
    late = win & (t > w1 - STOP_S)
    early = win & ~late
    return [(float(err[early, i].max()) if early.any() else float('nan'),
             float(err[late, i].max()) if late.any() else float('nan')) for i in range(3)]


def stop_transient_table(results: Results, seed: int) -> list[str]:
    """Item 3: where the exp1 maxima are (before / in the stop) and the noise passed."""
    lines = []
    for v in STOP_VARIANTS:
        r = results.get(('exp1', v, seed))
        if not r or r.get('series') is None:
            continue
        cells = [f'{fmt(a)} / {fmt(b)}' for a, b in _stop_maxima(r)]
        noise = r['metrics'].get('observer_noise_above_10hz') or {}
        lines.append(f'| `{v}` | ' + ' | '.join(cells) + ' | '
                     + ' / '.join(fmt(noise.get(ax, float('nan')), 3) for ax in ('fx', 'fz'))
                     + ' |')
    if not lines:
        return []
    return ([f'Stop transient (item 3), seed {seed}: observer vs filtered sensor, max |error| '
             f'before / in the last {STOP_S:g} s of the window (the motion stops at its end), '
             'and the observer noise above 10 Hz (RMS):', '',
             '| variant | Fx, N | Fy, N | Fz, N | noise Fx / Fz, N |', '|---|---|---|---|---|']
            + lines + [''])


def truth_tables(seed: int) -> list[str]:
    """Identified vs true parameters of the cached identification of ``seed`` (if any)."""
    from dobhsmic.core.identification.model_file import IdentifiedModel
    from sim_experiments.identification_run import cache_path
    from sim_experiments.identification_truth import friction_rows, gravity_rows, ripple_rows
    from sim_experiments.loading import load_scenario

    scenario = load_scenario('exp1', [f'seed={seed}'])
    path = cache_path(scenario, None)
    if not path.exists():
        return []
    model = IdentifiedModel.load(path)
    info = model.info
    return ([f'Identified vs true parameters, robot of seed {seed} (`{path}`, '
             f'{info.get("recorded_s", 0):.0f} s of motion; the simulator knows the truth, '
             'the procedure never reads it):', ''] + friction_rows(model, scenario) + ['']
            + ripple_rows(model, scenario) + [''] + gravity_rows(model, scenario) + [''])


def identification_section(results: Results, gain_sets: Sequence[str],
                           forces3: Sequence[float], first_seed: int,
                           fig_dir: Path | None = None, out_dir: Path | None = None,
                           ) -> list[str]:
    """The issue-14 section (empty when no identified row ran).

    Args:
        results: Job results (:func:`sim_experiments.report.markdown.build_markdown`).
        gain_sets: The reported gain sets.
        forces3: Desired forces of experiment 3, N.
        first_seed: The seed of the stop-transient table, the figure and the truth tables.
        fig_dir: Where the stop-transient figure goes (None: no figure).
        out_dir: Directory of RESULTS.md (the figure link is relative to it).
    """
    if not any(k[0] == 'exp1' and k[1] == 'identified' for k in results):
        return []
    lines = ['## Identification (issue 14): identify once, track any path', '',
             'The observer and controller load the model `dobhsmic identify` writes: friction '
             'sweeps and an inertial excitation in free space, no F/T sensor, once per robot '
             "(arm, profile, seed: the seed draws the motors' ripple phases; independent "
             'noise), no per-path run. "now" is the row without a per-path run (exp1 '
             '`paper`, the other experiments `sim_tuned` without calibration).', '']
    for gs in gain_sets:
        if gs == 'paper':
            continue
        lines.append(f'Gain set `{gs}`:')
        lines.append('')
        lines.extend(issue14_table(results, gs, forces3))
        lines.append('')
    lines.extend(stop_transient_table(results, first_seed))
    if fig_dir is not None:
        fig = figure_stop_transient(results, first_seed, fig_dir, STOP_VARIANTS)
        if fig is not None:
            link = fig.relative_to(out_dir).as_posix() if out_dir is not None else str(fig)
            lines.extend([f'![stop transient, seed {first_seed}]({link})', ''])
    lines.extend(truth_tables(first_seed))
    return lines
