"""The report's labelled rows and experiment-1 variants (sim_experiments.report.rows)."""

from __future__ import annotations

from sim_experiments.loading import load_scenario
from sim_experiments.report.rows import exp1_variants, report_rows


def test_rows_report_the_paper_set_as_is_and_label_the_calibrated_observer() -> None:
    identified = ['sim_tuned_identified', 'sim_tuned_identified_fast']
    exp2 = report_rows(['paper', 'sim_tuned'], 'exp2')
    assert list(exp2) == ['paper', 'sim_tuned', *identified]
    for exp in ('exp3', 'exp4'):
        rows = report_rows(['paper', 'sim_tuned'], exp)
        assert list(rows) == ['paper', 'sim_tuned', 'sim_tuned_calibrated', *identified]
        assert rows['paper']['overrides'] == ['controller.gain_set=paper']
        cal = rows['sim_tuned_calibrated']
        assert cal['gain_set'] == 'sim_tuned'
        assert 'observer.free_space_calibration=true' in cal['overrides']
        assert 'free-space calibration' in cal['label']
        for row in rows.values():
            scn = load_scenario(exp, row['overrides'])     # every row is a valid scenario
            assert scn.controller.gain_set == row['gain_set']


def test_exp1_variants_skip_a_gain_set_with_the_papers_observer_gains() -> None:
    # sim_tuned keeps the paper's K_I: its exp1 variants would repeat `paper` exactly.
    variants = exp1_variants(['paper', 'sim_tuned'])
    assert 'sim_tuned' not in variants and 'sim_tuned_calibrated' not in variants
    assert variants['paper'] == []


def test_exp1_variants_start_with_the_paper_and_are_valid_scenarios() -> None:
    variants = exp1_variants(['paper'])
    assert list(variants)[0] == 'paper' and variants['paper'] == []
    assert variants['paper_calibrated'] == ['observer.free_space_calibration=true']
    for overrides in variants.values():
        load_scenario('exp1', overrides)          # every shipped variant is valid
