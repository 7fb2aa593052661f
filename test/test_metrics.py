"""Metrics of DESIGN.md section 9 on synthetic signals with known answers (issue #3 item 8)."""

from __future__ import annotations

import json

import numpy as np
import numpy.testing as npt
import pytest

from dobhsmic.core.errors import InputError
from dobhsmic.core.metrics import (
    AXES,
    PAIRS,
    compute_metrics,
    filtered_sensor,
    lowpass_zero_phase,
    max_deviation,
    rmse,
    settle_time,
    window_mask,
)

T = np.arange(0.0, 20.0, 1e-3)


def test_rmse_and_max_deviation_of_a_sine() -> None:
    a = 3.0 * np.sin(2 * np.pi * 1.0 * T)
    npt.assert_allclose(rmse(a, 0.0), 3.0 / np.sqrt(2), rtol=1e-6)
    npt.assert_allclose(max_deviation(a, 0.0), 3.0, rtol=1e-6)
    npt.assert_allclose(rmse(a + 1.0, a), 1.0, rtol=1e-12)
    npt.assert_allclose(max_deviation(-40.0 + 0 * T, -38.5), 1.5)


def test_filter_is_zero_phase_and_attenuates_high_frequency() -> None:
    slow = np.sin(2 * np.pi * 1.0 * T)
    fast = np.sin(2 * np.pi * 100.0 * T)
    out_slow = lowpass_zero_phase(T, slow)
    out_fast = lowpass_zero_phase(T, fast)
    inner = (T > 1.0) & (T < 19.0)
    # 1 Hz: not delayed (zero phase) and essentially unattenuated (|H|^2 of 2nd order 10 Hz).
    npt.assert_allclose(out_slow[inner], slow[inner], atol=2e-4)
    lag = np.argmax(np.correlate(out_slow[inner], slow[inner], 'full')) - (inner.sum() - 1)
    assert lag == 0
    # 100 Hz: |H(100)|^2 = 1 / (1 + 10^4) -> about 1e-4.
    assert np.max(np.abs(out_fast[inner])) < 2e-4
    # A causal (single-pass) filter would delay 1 Hz by about 22 ms: make sure we would see it.
    from scipy.signal import butter, lfilter
    b, a = butter(2, 10.0, fs=1000.0)
    causal = lfilter(b, a, slow)
    assert np.max(np.abs(causal[inner] - slow[inner])) > 0.05


def test_filtered_sensor_filters_each_axis() -> None:
    rng = np.random.default_rng(0)
    wrench = np.tile([1.0, 2.0, -40.0, 0.1, 0.2, 0.3], (T.size, 1))
    noisy = wrench + rng.normal(0, 0.3, wrench.shape)
    out = filtered_sensor(T, noisy)
    assert out.shape == (T.size, 6)
    inner = (T > 1.0) & (T < 19.0)
    assert np.std(out[inner] - wrench[inner]) < 0.3 * 0.2
    with pytest.raises(InputError, match='expected strictly increasing times'):
        filtered_sensor(T[::-1], noisy)
    with pytest.raises(InputError, match='cutoff_hz: expected a value in'):
        lowpass_zero_phase(T, noisy, cutoff_hz=600.0)


def test_settle_time_and_window() -> None:
    t = np.arange(0.0, 10.0, 0.01)
    a = np.where(t < 3.0, 10.0, 0.5)
    a[t > 7.0] = 0.0
    a[(t > 5.0) & (t < 5.05)] = 5.0          # a late excursion resets the settle time
    st = settle_time(t, a, 0.0, band=1.0)
    npt.assert_allclose(st, 5.05, atol=1e-9)
    assert settle_time(t, a, 0.0, band=1.0, t0_s=6.0) == pytest.approx(6.0)
    assert settle_time(t, np.where(t < 9.99, 0.0, 3.0), 0.0, band=1.0) is None
    mask = window_mask(t, 2.0, 4.0)
    assert t[mask][0] == pytest.approx(2.0) and t[mask][-1] == pytest.approx(4.0)


def test_compute_metrics_keys_and_values() -> None:
    n = T.size
    truth = np.zeros((n, 6))
    truth[:, 2] = -40.0 + 1.0 * np.sin(2 * np.pi * 0.5 * T)
    sensor = truth.copy()
    obs = truth.copy()
    obs[:, 2] += 0.5
    obs[:, 0] += np.where(T < 4.0, 10.0, 0.2)
    naive = truth + 2.0
    m = compute_metrics(T, observer_wrench_tool0=obs, sensor_wrench_tool0=sensor,
                        truth_wrench_tool0=truth, naive_wrench_tool0=naive,
                        desired_force_n=-40.0, scenario='exp3', profile='paper_like',
                        gain_set='paper', controller='hsmic', force_source='observer',
                        seed=3, wall_time_s=10.0)
    for key in ('scenario', 'profile', 'gain_set', 'controller', 'force_source',
                'desired_force_n', 'seed', 'window_s', 'compensation_iterations', 'pairs',
                'axes', 'observer_settle_time_s', 'sim_time_s', 'wall_time_s',
                'realtime_factor'):
        assert key in m, key
    assert set(m['pairs']) == set(PAIRS)
    assert set(m['axes']) == set(AXES)
    assert m['window_s'] == [6.0, pytest.approx(T[-1])]
    pairs = m['pairs']
    npt.assert_allclose(pairs['truth_vs_desired']['rmse_n'], 1 / np.sqrt(2), rtol=1e-3)
    npt.assert_allclose(pairs['truth_vs_desired']['max_dev_n'], 1.0, rtol=1e-4)
    npt.assert_allclose(pairs['observer_vs_sensor_filtered']['rmse_n'], 0.5, rtol=1e-3)
    npt.assert_allclose(pairs['naive_vs_sensor_filtered']['max_dev_n'], 2.0, rtol=1e-3)
    npt.assert_allclose(m['axes']['fx']['max_dev'], 0.2, rtol=1e-3)
    assert m['observer_settle_time_s'] == pytest.approx(0.0)
    assert m['observer_settle_time_per_axis_s']['fx'] == pytest.approx(4.0)
    npt.assert_allclose(m['realtime_factor'], T[-1] / 10.0)
    json.dumps(m)


def test_compute_metrics_missing_pairs_are_null() -> None:
    n = T.size
    sensor = np.zeros((n, 6))
    m = compute_metrics(T, observer_wrench_tool0=None, sensor_wrench_tool0=sensor,
                        truth_wrench_tool0=sensor, naive_wrench_tool0=None,
                        desired_force_n=None, controller='none')
    assert all(v is None for v in m['pairs'].values())
    assert m['axes'] is None and m['observer_settle_time_s'] is None
    m = compute_metrics(T, observer_wrench_tool0=None, sensor_wrench_tool0=sensor,
                        truth_wrench_tool0=None, naive_wrench_tool0=None,
                        desired_force_n=-30.0, controller='hsmic', force_source='sensor')
    assert m['pairs']['sensor_filtered_vs_desired'] is not None
    assert m['pairs']['observer_vs_desired'] is None
    with pytest.raises(InputError, match='expected shape'):
        compute_metrics(T, observer_wrench_tool0=np.zeros((3, 6)), sensor_wrench_tool0=None,
                        truth_wrench_tool0=None, naive_wrench_tool0=None,
                        desired_force_n=None)
