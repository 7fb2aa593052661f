"""The report's labelled rows and the scenario key ``motion.blend_s`` (no simulation)."""

from __future__ import annotations

import numpy as np
import numpy.testing as npt
import pytest

from dobhsmic.core.errors import ConfigError
from sim_bridge.experiment import _default_trajectory, load_scenario
from sim_bridge.report import exp1_variants, report_rows


def test_rows_report_the_paper_set_as_is_and_label_the_calibrated_observer() -> None:
    exp2 = report_rows(['paper', 'sim_tuned'], 'exp2')
    assert list(exp2) == ['paper', 'sim_tuned']
    for exp in ('exp3', 'exp4'):
        rows = report_rows(['paper', 'sim_tuned'], exp)
        assert list(rows) == ['paper', 'sim_tuned', 'sim_tuned_calibrated']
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


def test_motion_blend_sets_the_stop_of_the_planned_trajectory() -> None:
    start = np.eye(4)
    for blend in (0.5, 0.2):
        scn = load_scenario('exp2', [f'motion.blend_s={blend}'])
        traj = _default_trajectory(scn, start)
        npt.assert_allclose(traj.duration_s, 15.0 + blend, atol=1e-9)
        # Full cruise speed until the stop blend, at rest at the end.
        npt.assert_allclose(traj.sample(traj.duration_s - blend - 0.01).twist_tool0[0], 0.01,
                            atol=1e-12)
        npt.assert_allclose(traj.sample(traj.duration_s).twist_tool0[0], 0.0, atol=1e-12)
    assert load_scenario('exp2').motion.blend_s == 0.5
    with pytest.raises(ConfigError, match='motion.blend_s: expected 0.05 <= value <= 5 s'):
        load_scenario('exp2', ['motion.blend_s=0'])
