"""dobhsmic.core.small_math against Pinocchio, LAPACK and numpy."""

from __future__ import annotations

import numpy as np
import numpy.testing as npt
import pinocchio as pin
import pytest
from scipy.linalg import lapack

from dobhsmic.core.small_math import (
    cartesian_matrices_into,
    exp3_into,
    log3_into,
    spd_solve_into,
)


@pytest.mark.parametrize('angle', [0.0, 1e-9, 1e-5, 1e-3, 0.3, 2.0, np.pi - 0.02,
                                   np.pi - 1e-3, np.pi - 1e-7])
def test_log3_exp3_match_pinocchio(angle: float) -> None:
    rng = np.random.default_rng(int(angle * 1e6) % 1000)
    out, rot = np.empty(3), np.empty((3, 3))
    for _ in range(50):
        axis = rng.normal(size=3)
        w = axis / np.linalg.norm(axis) * angle
        r = pin.exp3(w)
        exp3_into(w, rot)
        npt.assert_allclose(rot, r, rtol=0, atol=1e-15)
        log3_into(r, out)
        # Near pi the log is ill-conditioned (error ~ eps / sin(angle)) in any implementation.
        tol = 1e-13 if angle < 2.5 else 1e-12 / max(np.sin(angle), 1e-5)
        npt.assert_allclose(out, pin.log3(r), rtol=0, atol=tol)


def test_spd_solve_matches_lapack() -> None:
    rng = np.random.default_rng(2)
    work, x = np.empty((6, 6)), np.empty((6, 7))
    for _ in range(50):
        a = rng.normal(size=(6, 6))
        a = a @ a.T + 0.5 * np.eye(6)
        b = rng.normal(size=(6, 7))
        assert spd_solve_into(a, b, work, x)
        npt.assert_allclose(x, lapack.dposv(a, b)[1], rtol=1e-12, atol=1e-13)
    assert not spd_solve_into(-np.eye(6), b, work, x)


@pytest.mark.parametrize('n', [6, 7])
def test_cartesian_matrices_match_numpy(n: int) -> None:
    rng = np.random.default_rng(n)
    m_x, c_x = np.empty((6, 6)), np.empty((6, 6))
    for _ in range(20):
        a = rng.normal(size=(n, n))
        m = a @ a.T + np.eye(n)
        c_r = rng.normal(size=(n, n))
        j_dot = rng.normal(size=(6, n))
        j_inv = rng.normal(size=(n, 6))
        cartesian_matrices_into(m, c_r, j_dot, j_inv, np.empty((n, 12 + n)), m_x, c_x)
        mj = m @ j_inv
        npt.assert_allclose(m_x, j_inv.T @ mj, rtol=1e-13, atol=1e-12)
        npt.assert_allclose(c_x, j_inv.T @ (c_r - mj @ j_dot) @ j_inv, rtol=1e-13, atol=1e-12)
