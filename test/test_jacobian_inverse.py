"""The damped Jacobian inverse: fast path, damped formula, diagnostics, redundant arms."""

from __future__ import annotations

import numpy as np
from numpy.testing import assert_allclose
import pytest

from dobhsmic.core.errors import ModelError
from dobhsmic.core.jacobian_inverse import (
    damped_inverse,
    damping_for,
    invert_jacobian,
    singular_value_extremes,
)

THRESHOLD = 0.02


def _with_singular_values(rng: np.random.Generator, values: list[float],
                          n: int = 6) -> np.ndarray:
    """A 6 x n matrix with the given singular values and random singular vectors."""
    u, _ = np.linalg.qr(rng.normal(size=(6, 6)))
    v, _ = np.linalg.qr(rng.normal(size=(n, n)))
    s = np.zeros((6, n))
    s[np.arange(6), np.arange(6)] = values
    return np.asarray(u @ s @ v.T)


def test_fast_path_is_the_exact_inverse_with_lazy_singular_values() -> None:
    rng = np.random.default_rng(1)
    jac = _with_singular_values(rng, [2.0, 1.5, 1.0, 0.8, 0.5, 0.3])
    inv = invert_jacobian(jac, 1e-4, THRESHOLD)
    assert inv._sv is None                               # nothing computed yet
    assert_allclose(inv.J_inv @ jac, np.eye(6), atol=1e-12)
    assert_allclose(inv.J_inv_T, inv.J_inv.T, rtol=0, atol=0)
    assert inv.damping_applied == 0.0
    assert inv.sigma_min == pytest.approx(0.3, rel=1e-12)
    assert inv.condition_number == pytest.approx(2.0 / 0.3, rel=1e-12)


def test_fast_path_agrees_with_the_damped_formula_away_from_singularities() -> None:
    rng = np.random.default_rng(2)
    for _ in range(20):
        jac = _with_singular_values(rng, list(rng.uniform(0.1, 3.0, 6)))
        fast, ref = invert_jacobian(jac, 1e-4, THRESHOLD), damped_inverse(jac, 1e-4, THRESHOLD)
        assert ref.damping_applied == 0.0
        assert_allclose(fast.J_inv, ref.J_inv, rtol=1e-10, atol=1e-12)
        tau = rng.normal(size=6)
        assert_allclose(fast.wrench_from_joint_torque(tau), np.linalg.solve(jac.T, tau),
                        rtol=1e-10, atol=1e-12)


@pytest.mark.parametrize('sigma', [0.0, 1e-4, 0.01, 0.019])
def test_near_a_singularity_the_damping_follows_the_formula(sigma: float) -> None:
    rng = np.random.default_rng(3)
    jac = _with_singular_values(rng, [2.0, 1.5, 1.0, 0.8, 0.5, sigma])
    inv = invert_jacobian(jac, 1e-4, THRESHOLD)
    lam_sq = 1e-4 * (1.0 - (sigma / THRESHOLD) ** 2)
    assert inv.damping_applied == pytest.approx(lam_sq, rel=1e-6, abs=1e-15)
    expected = np.linalg.solve(jac @ jac.T + lam_sq * np.eye(6), jac)
    assert_allclose(inv.J_inv_T, expected, rtol=1e-7, atol=1e-9)
    assert np.abs(inv.J_inv).max() <= 1.0 / (2.0 * np.sqrt(lam_sq)) * (1 + 1e-6)


def test_damping_zero_at_an_exact_singularity_is_a_model_error() -> None:
    jac = _with_singular_values(np.random.default_rng(4), [2.0, 1.5, 1.0, 0.8, 0.5, 0.0])
    with pytest.raises(ModelError, match='damping'):
        invert_jacobian(jac, 0.0, THRESHOLD)


def test_redundant_arm_takes_the_damped_right_inverse() -> None:
    rng = np.random.default_rng(5)
    jac = _with_singular_values(rng, [2.0, 1.5, 1.0, 0.8, 0.5, 0.3], n=7)
    inv = invert_jacobian(jac, 1e-4, THRESHOLD)
    assert inv.J_inv.shape == (7, 6) and inv.J_inv_T.shape == (6, 7)
    assert_allclose(jac @ inv.J_inv, np.eye(6), atol=1e-12)          # right inverse
    assert_allclose(inv.J_inv, np.linalg.pinv(jac), atol=1e-12)     # the minimum-norm one
    assert inv.damping_applied == 0.0 and inv.sigma_min == pytest.approx(0.3, rel=1e-12)


def test_damping_schedule_is_continuous_and_bounded() -> None:
    sig = np.linspace(0.0, 2 * THRESHOLD, 401)
    lam = np.array([damping_for(float(s), 1e-4, THRESHOLD) for s in sig])
    assert lam[0] == 1e-4 and np.all(lam[sig >= THRESHOLD] == 0.0)
    assert np.all(np.diff(lam) <= 0.0) and np.abs(np.diff(lam)).max() < 1e-6
    s_min, s_max = singular_value_extremes(np.diag([3.0, 1.0, 2.0, 0.5, 4.0, 0.25]))
    assert (s_min, s_max) == pytest.approx((0.25, 4.0), rel=1e-12)
