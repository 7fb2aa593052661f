"""Effort ripple identification (dobhsmic.core.identification.ripple)."""

import numpy as np
import pytest

from dobhsmic.core.errors import ConfigError
from dobhsmic.core.identification.ripple import RippleModel, fit_joint_ripple, ripple_model

N = 80.9656


def _windows(a, b, order, noise, seed=0, slope=3.0):
    """Steady windows of a sweep: gravity-like trend + friction offset + ripple + noise."""
    rng = np.random.default_rng(seed)
    w = order * N
    out = []
    for k, (start, length) in enumerate([(0.1, 0.05), (0.3, 0.1), (0.5, 0.2), (0.0, 0.005)]):
        q = np.linspace(start, start + length, 3000)
        tau = (slope * np.sin(q) + 0.7 * (-1) ** k + a * np.sin(w * q) + b * np.cos(w * q)
               + rng.normal(scale=noise, size=q.size))
        out.append((q, tau))
    return out


def test_recovers_amplitude_phase_and_order():
    fit = fit_joint_ripple(1, _windows(-0.3, 0.25, 6, 0.3), N)
    assert fit.order == 6
    assert fit.cycles_per_rad == pytest.approx(6 * N)
    assert abs(fit.sin_nm + 0.3) < 4 * fit.amplitude_std_nm + 1e-3
    assert abs(fit.cos_nm - 0.25) < 4 * fit.amplitude_std_nm + 1e-3
    assert fit.amplitude_std_nm < 0.01
    # The scan sees the right order as the most significant one.
    ratios = {h: a / s for h, (a, s) in fit.scan.items()}
    assert max(ratios, key=ratios.get) == 6


def test_datasheet_order_is_used_and_no_ripple_gives_order_zero():
    fit = fit_joint_ripple(0, _windows(0.0, 0.2, 4, 0.1), N, datasheet_order=4)
    assert fit.order == 4 and fit.cos_nm == pytest.approx(0.2, abs=0.01)
    none = fit_joint_ripple(0, _windows(0.0, 0.0, 6, 0.3), N)
    assert none.order == 0 and none.cycles_per_rad == 0.0


def test_model_torque_and_mapping():
    model = ripple_model([fit_joint_ripple(1, _windows(0.1, 0.0, 6, 0.05), N)], 3)
    q = np.array([[0.1, 0.2, 0.3], [0.4, 0.5, 0.6]])
    phase = 6 * N * q[:, 1]
    expected = model.sin_nm[1] * np.sin(phase) + model.cos_nm[1] * np.cos(phase)
    np.testing.assert_allclose(model.torque(q)[:, 1], expected)
    assert np.all(model.torque(q)[:, [0, 2]] == 0.0)
    again = RippleModel.from_mapping(model.to_mapping())
    np.testing.assert_array_equal(again.torque(q), model.torque(q))
    with pytest.raises(ConfigError, match='expected equal lengths'):
        RippleModel([1.0, 2.0], [0.0], [0.0])
