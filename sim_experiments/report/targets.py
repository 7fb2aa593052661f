"""The targets table of RESULTS.md (worst over seeds, PASS/MISS, the paper beside).

One function per experiment appends its rows; :func:`exp1_variant_matrix` puts the
experiment-1 targets of every observer variant side by side.
"""

from __future__ import annotations

from collections.abc import Sequence
import math
from typing import Any

from sim_experiments.report.exp1 import exp1_runs, variant_label
from sim_experiments.report.paper import (
    EXP1_NAIVE_RATIO_TARGET,
    EXP1_SETTLE_TARGET_S,
    EXP1_TARGETS,
    EXP3_TARGETS_N,
    EXP4_HALVING_TARGET,
    EXP4_TARGETS_N,
    ISSUE14_EXP4_TARGETS_N,
    PAPER_EXP1,
    PAPER_EXP2_BAND_N,
    PAPER_TABLE3,
    PAPER_TABLE4,
    PAPER_TABLE5,
    PAPER_TABLE6,
)
from sim_experiments.report.stats import Results, Rows, matching, pair_values, settle_worst, stat

_PAPER_UNCOMPENSATED = PAPER_TABLE4['sensor_filtered_vs_desired']  # (max, RMSE), N
_PAPER_COMPENSATED = PAPER_TABLE5['sensor_filtered_vs_desired']
_PAPER_IMPEDANCE = PAPER_TABLE6['sensor_filtered_vs_desired']
_PAPER_EXP4_MAX = f'{_PAPER_COMPENSATED[0]:.2f} N'
_PAPER_EXP4_RMSE = f'{_PAPER_COMPENSATED[1]:.2f} N'
_PAPER_EXP4_HALVING = f'{_PAPER_COMPENSATED[1] / _PAPER_UNCOMPENSATED[1]:.2f}'
_PAPER_EXP4_VS_IMPEDANCE = f'{_PAPER_COMPENSATED[1] / _PAPER_IMPEDANCE[1]:.2f}'


def target_row(rows: list[str], name: str, measured: str, ok: bool | None, paper: str) -> None:
    """Append one ``| target | measured | verdict | paper |`` row."""
    verdict = 'n/a' if ok is None else ('PASS' if ok else 'MISS')
    rows.append(f'| {name} | {measured} | {verdict} | {paper} |')


def exp1_checks(ms: Sequence[dict[str, Any]]) -> list[tuple[str, str, bool, str]]:
    """Experiment-1 targets over runs ``ms``: ``(target, measured worst, pass, paper)``."""
    rows: list[tuple[str, str, bool, str]] = []
    for axis, limit in EXP1_TARGETS:
        worst = stat([m['axes'][axis]['max_dev'] for m in ms if m.get('axes')])[1]
        rows.append((f'max abs d{axis.upper()} <= {limit:g} N', f'{worst:.2f} N',
                     bool(worst <= limit), f'{PAPER_EXP1[axis]} N'))
    settle = [settle_worst(m, ('fx', 'fy', 'fz')) for m in ms]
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


def _exp1_targets(tgt: list[str], results: Results) -> None:
    ms = [r['metrics'] for r in matching(results, 'exp1', 'paper')]
    if not ms:
        return
    label = variant_label(ms, 'paper')
    for target, measured, ok, paper in exp1_checks(ms):
        target_row(tgt, f'exp1 [`paper`: {label}] observer vs filtered sensor, {target}',
                   measured, ok, paper)


def _exp2_targets(tgt: list[str], results: Results, rows: Rows) -> None:
    for gs in rows:
        exp2 = [r['metrics'] for r in matching(results, 'exp2', gs)]
        if exp2:
            worst = stat(pair_values(exp2, 'sensor_filtered_vs_desired', 'max_dev_n'))[1]
            band = PAPER_EXP2_BAND_N
            target_row(tgt, f'exp2 [{gs}] filtered sensor within +/-{band:g} N of desired '
                       '(all forces)', f'{worst:.2f} N', worst <= band, f'{band:g} N')


def _exp3_targets(tgt: list[str], results: Results, rows: Rows, forces3: list[float]) -> None:
    for gs in rows:
        for f in forces3:
            runs = [r['metrics'] for k, r in results.items()
                    if k[:2] == ('exp3', gs) and k[3] == f and k[4] == 'hsmic']
            if not runs:
                continue
            mx = stat(pair_values(runs, 'sensor_filtered_vs_desired', 'max_dev_n'))[1]
            rm = stat(pair_values(runs, 'sensor_filtered_vs_desired', 'rmse_n'))[1]
            p = PAPER_TABLE3.get(f, (math.nan,) * 6)
            max_n, rmse_n = EXP3_TARGETS_N
            target_row(tgt, f'exp3 [{gs}] {f:g} N: filtered sensor max dev <= {max_n:g} N',
                       f'{mx:.2f} N', mx <= max_n, f'{p[0]} N')
            target_row(tgt, f'exp3 [{gs}] {f:g} N: filtered sensor RMSE <= {rmse_n:g} N',
                       f'{rm:.2f} N', rm <= rmse_n, f'{p[1]} N')


def _rmse(m: dict[str, Any]) -> float:
    return float(m['pairs']['sensor_filtered_vs_desired']['rmse_n'])


def _exp4_row_targets(tgt: list[str], results: Results, rows: Rows, gs: str) -> None:
    exp4 = matching(results, 'exp4', gs)
    if not exp4:
        return
    comp = [r['metrics']['compensated'] for r in exp4]
    # "Without compensation" is the row's gain set with a plain observer (for a
    # calibrated row: the uncalibrated row of the same set, seed by seed, when run).
    base = rows.get(gs, {}).get('gain_set', gs)
    plain = {r['metrics']['uncompensated']['seed']: r['metrics']['uncompensated']
             for r in matching(results, 'exp4', base)}
    unc = [plain.get(r['metrics']['uncompensated']['seed'],
                     r['metrics']['uncompensated']) for r in exp4]
    imp = [r['metrics']['impedance'] for r in exp4]
    it = exp4[0]['iterations']
    if it == 0:  # a row that is its own uncompensated run (e.g. the identified model)
        _exp4_uncompensated_targets(tgt, gs, [r['metrics']['uncompensated'] for r in exp4],
                                    imp)
        return
    rm = stat(pair_values(comp, 'sensor_filtered_vs_desired', 'rmse_n'))[1]
    mx = stat(pair_values(comp, 'sensor_filtered_vs_desired', 'max_dev_n'))[1]
    max_n, rmse_n = EXP4_TARGETS_N
    target_row(tgt, f'exp4 [{gs}] after {it} iterations: filtered sensor RMSE <= {rmse_n:g} N',
               f'{rm:.2f} N', rm <= rmse_n, _PAPER_EXP4_RMSE)
    target_row(tgt, f'exp4 [{gs}] after {it} iterations: filtered sensor max dev <= {max_n:g} N',
               f'{mx:.2f} N', mx <= max_n, _PAPER_EXP4_MAX)
    ratio = max(_rmse(c) / max(_rmse(u), 1e-12) for c, u in zip(comp, unc))
    target_row(tgt, f'exp4 [{gs}] compensation halves RMSE (compensated/uncompensated '
               f'<= {EXP4_HALVING_TARGET:g})', f'ratio {ratio:.2f}',
               ratio <= EXP4_HALVING_TARGET, _PAPER_EXP4_HALVING)
    _impedance_target(tgt, gs, comp, imp)


def _impedance_target(tgt: list[str], gs: str, runs: Sequence[dict[str, Any]],
                      imp: Sequence[dict[str, Any]]) -> None:
    rel = max(_rmse(c) / max(_rmse(i), 1e-12) for c, i in zip(runs, imp))
    target_row(tgt, f'exp4 [{gs}] HSMIC below impedance on RMSE (HSMIC/impedance < 1)',
               f'ratio {rel:.2f}', rel < 1.0, _PAPER_EXP4_VS_IMPEDANCE)


def _exp4_uncompensated_targets(tgt: list[str], gs: str, unc: Sequence[dict[str, Any]],
                                imp: Sequence[dict[str, Any]]) -> None:
    """A row without iterative compensation (issue 14's max and RMSE targets)."""
    rm = stat(pair_values(unc, 'sensor_filtered_vs_desired', 'rmse_n'))[1]
    mx = stat(pair_values(unc, 'sensor_filtered_vs_desired', 'max_dev_n'))[1]
    max_n, rmse_n = ISSUE14_EXP4_TARGETS_N
    target_row(tgt, f'exp4 [{gs}] without iterative compensation: filtered sensor RMSE <= '
               f'{rmse_n:g} N', f'{rm:.2f} N', rm <= rmse_n, f'{_PAPER_EXP4_RMSE} (compensated)')
    target_row(tgt, f'exp4 [{gs}] without iterative compensation: filtered sensor max dev '
               f'<= {max_n:g} N', f'{mx:.2f} N', mx <= max_n, f'{_PAPER_EXP4_MAX} (compensated)')
    _impedance_target(tgt, gs, unc, imp)


def targets_section(results: Results, rows: dict[str, Rows], forces3: list[float]) -> list[str]:
    """The targets table: experiment 1 (``paper`` variant), then every row of 2, 3 and 4."""
    tgt: list[str] = ['## Targets (issue #6; worst over seeds)\n',
                      '| target | measured (worst) | verdict | paper |', '|---|---|---|---|']
    _exp1_targets(tgt, results)
    _exp2_targets(tgt, results, rows['exp2'])
    _exp3_targets(tgt, results, rows['exp3'], forces3)
    for gs in rows['exp4']:
        _exp4_row_targets(tgt, results, rows['exp4'], gs)
    return tgt


def exp1_variant_matrix(results: Results, variants: dict[str, list[str]]) -> list[str]:
    """Experiment-1 targets (rows) against every observer variant (columns)."""
    present = [v for v in variants if exp1_runs(results, v)]
    if not present:
        return []
    lines = ['### Experiment 1 targets by observer variant (worst over seeds)\n']
    for v in present:
        ms = exp1_runs(results, v)
        lines.append(f'- `{v}`: {variant_label(ms, v)}; overrides '
                     f'`{" ".join(variants[v]) or "(none)"}`')
    lines.append('')
    lines.append('| target | ' + ' | '.join(f'`{v}`' for v in present) + ' | paper |')
    lines.append('|---|' + '---|' * (len(present) + 1))
    checks = {v: exp1_checks(exp1_runs(results, v)) for v in present}
    for i, (target, _, _, paper) in enumerate(checks[present[0]]):
        cells = []
        for v in present:
            _, measured, ok, _ = checks[v][i]
            cells.append(f'{measured} {"PASS" if ok else "MISS"}')
        lines.append(f'| {target} | ' + ' | '.join(cells) + f' | {paper} |')
    lines.append('')
    return lines
