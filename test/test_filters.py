"""The calibration's filters (dobhsmic.core.filters): zero phase and the observer's law."""

from __future__ import annotations

import math

import numpy as np
import numpy.testing as npt

from dobhsmic.core.filters import moving_average, observer_lowpass

DT_S = 0.001


def test_moving_average_is_centred_and_keeps_ramps() -> None:
    t = np.arange(0.0, 1.0, DT_S)
    ramp = np.column_stack([2.0 * t, -t + 0.3])
    out = moving_average(ramp, 101)
    # A centred window of an odd length does not shift a ramp (zero phase) in the interior.
    npt.assert_allclose(out[60:-60], ramp[60:-60], rtol=0.0, atol=1e-12)
    # A sine of the window's period averages to zero there.
    sine = np.sin(2.0 * math.pi * t / (101 * DT_S))[:, None]
    assert float(np.abs(moving_average(sine, 101)[60:-60]).max()) < 1e-3
    # Too short a window, or more window than data: the input (a copy).
    npt.assert_array_equal(moving_average(ramp, 1), ramp)
    npt.assert_array_equal(moving_average(ramp[:50], 101), ramp[:50])


def test_observer_lowpass_follows_the_first_order_observer_law() -> None:
    gain = 20.0
    n = 500
    u = np.ones((n, 1))
    u[0] = 0.0                                   # a unit step after the first sample
    r = observer_lowpass(u, gain, DT_S)[:, 0]
    t = np.arange(n) * DT_S
    # dr/dt = K_I (u - r): the step response 1 - exp(-K_I t) (trapezoidal rule: O(dt)).
    npt.assert_allclose(r[1:], 1.0 - np.exp(-gain * (t[1:] - 0.5 * DT_S)), atol=2e-3)
    # The discrete law itself, at every sample.
    dr = np.diff(r) / DT_S
    mid = 0.5 * (u[1:, 0] + u[:-1, 0]) - 0.5 * (r[1:] + r[:-1])
    npt.assert_allclose(dr, gain * mid, rtol=1e-3, atol=1e-3)
