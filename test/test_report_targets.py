"""Targets table rows of experiment 4 (sim_experiments.report.targets)."""

from typing import Any

from sim_experiments.report.targets import _exp4_row_targets


def _pair(rmse_n: float, max_dev_n: float, seed: int = 0) -> dict[str, Any]:
    return {'seed': seed, 'pairs': {'sensor_filtered_vs_desired': {'rmse_n': rmse_n,
                                                                    'max_dev_n': max_dev_n}}}


def _exp4(rmse_n: float, max_dev_n: float, imp_rmse_n: float) -> dict[str, Any]:
    """An exp4 job without iterations: its run is its own uncompensated run."""
    run = _pair(rmse_n, max_dev_n)
    return {'iterations': 0, 'metrics': {'compensated': run, 'uncompensated': run,
                                         'impedance': _pair(imp_rmse_n, 1.0)}}


def test_a_row_without_iterations_is_judged_on_its_own_run_not_its_gain_sets():
    # The identified row (gain set sim_tuned) and the plain sim_tuned row, both uncompensated:
    # the identified row's figures must be its own (0.12 / 0.39), not sim_tuned's (0.39 / 0.82).
    results = {('exp4', 'sim_tuned', 0): _exp4(0.39, 0.82, 0.40),
               ('exp4', 'sim_tuned_identified', 0): _exp4(0.12, 0.39, 0.121)}
    rows = {'sim_tuned_identified': {'gain_set': 'sim_tuned'}}
    tgt: list[str] = []
    _exp4_row_targets(tgt, results, rows, 'sim_tuned_identified')
    assert tgt[0].endswith('| 0.12 N | PASS | 0.84 N (compensated) |'), tgt
    assert tgt[1].endswith('| 0.39 N | PASS | 2.78 N (compensated) |'), tgt
    assert '| ratio 0.99 | PASS |' in tgt[2], tgt
