"""What the observer and controller of a scenario are built from (sim_experiments.models)."""

from __future__ import annotations

import numpy as np
import numpy.testing as npt
import pytest

from dobhsmic.core.builder import build_trajectory
from dobhsmic.core.errors import ConfigError
from sim_experiments.loading import load_scenario
from sim_experiments.models import controller_settings


def test_motion_blend_sets_the_stop_of_the_planned_trajectory() -> None:
    start = np.eye(4)
    for blend in (0.5, 0.2):
        scn = load_scenario('exp2', [f'motion.blend_s={blend}'])
        traj = build_trajectory(controller_settings(scn).trajectory, start)
        npt.assert_allclose(traj.duration_s, 15.0 + blend, atol=1e-9)
        # Full cruise speed until the stop blend, at rest at the end.
        npt.assert_allclose(traj.sample(traj.duration_s - blend - 0.01).twist_tool0[0], 0.01,
                            atol=1e-12)
        npt.assert_allclose(traj.sample(traj.duration_s).twist_tool0[0], 0.0, atol=1e-12)
    assert load_scenario('exp2').motion.blend_s == 0.5
    with pytest.raises(ConfigError, match='motion.blend_s: expected 0.05 <= value <= 5 s'):
        load_scenario('exp2', ['motion.blend_s=0'])
