"""Motor torque-ripple identification (dobhsmic.core.ripple)."""

from __future__ import annotations

import numpy as np
import numpy.testing as npt

from dobhsmic.core.filters import observer_lowpass
from dobhsmic.core.ripple import ripple_cycles_per_rad, ripple_fit, ripple_torque

DT_S = 0.001


def test_ripple_fit_identifies_a_position_periodic_ripple() -> None:
    t = np.arange(0.0, 4.0, 0.001)
    w = np.array([0.0, 6 * 80.9656, 6 * 72.4678, 0.0, 0.0, 0.0])
    q = np.column_stack([0.3 + 0.05 * t] * 6)  # joints moving at 50 mrad/s (about 4 Hz ripple)
    true = np.zeros((6, 2))
    true[1] = (0.4, -0.1)
    true[2] = (-0.05, 0.2)
    slow = 0.3 * np.sin(0.5 * t)[:, None] * np.ones((1, 6))  # slow model error, not ripple
    r = observer_lowpass(ripple_torque(q, true, w) + slow, 50.0, DT_S)
    coef = ripple_fit(q, r, w, 50.0, n_avg=300, k_start=100, dt_s=DT_S)
    npt.assert_allclose(coef[1:3], true[1:3], atol=0.02)
    npt.assert_array_equal(coef[[0, 3, 4, 5]], 0.0)
    # A ripple too slow to be told from the model error is left alone (joint nearly still).
    q_slow = np.column_stack([0.3 + 1e-5 * t] * 6)
    r_slow = observer_lowpass(ripple_torque(q_slow, true, w), 50.0, DT_S)
    npt.assert_array_equal(ripple_fit(q_slow, r_slow, w, 50.0, n_avg=300,
                                                     k_start=100, dt_s=DT_S), 0.0)


def test_cycles_per_rad_is_the_motor_order_times_the_reduction() -> None:
    ratio = np.array([80.9656, 72.4678, 60.0, 50.0, 40.0, 30.0])
    npt.assert_allclose(ripple_cycles_per_rad(6, ratio), 6.0 * ratio, rtol=0.0, atol=1e-12)
    assert ripple_cycles_per_rad(0, ratio) is None
