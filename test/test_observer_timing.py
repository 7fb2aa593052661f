"""MomentumObserver with stamp timing: exact law for irregular periods, warm restart."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from numpy.testing import assert_allclose
import pytest

from dobhsmic.core.dynamics import RobotDynamics
from dobhsmic.core.errors import InputError
from dobhsmic.core.friction import FrictionModel
from dobhsmic.core.observer import MomentumObserver, ObserverConfig

ROOT = Path(__file__).resolve().parents[1]
URDF = ROOT / 'description' / 'rb03a1_like.urdf'
Q0 = np.deg2rad([0.0, 30.0, -30.0, 0.0, 90.0, 0.0])
GAINS = np.array([1.0, 10.0, 5.0, 0.5, 1.0, 0.01]) * 10.0
WRENCH = np.array([3.0, -2.0, -30.0, 0.4, 0.2, -0.1])


@pytest.fixture(scope='module')
def dyn() -> RobotDynamics:
    return RobotDynamics.from_urdf(URDF)


def observer(dyn: RobotDynamics) -> MomentumObserver:
    return MomentumObserver(dyn, ObserverConfig(gains_per_s=GAINS, dt_s=0.001,
                                                friction=FrictionModel.zero()))


def static_tau(dyn: RobotDynamics, wrench: np.ndarray) -> np.ndarray:
    return dyn.gravity(Q0) - dyn.jacobian(Q0).T @ wrench


def test_irregular_sample_periods_follow_the_first_order_law_exactly(dyn) -> None:
    obs = observer(dyn)
    tau = static_tau(dyn, WRENCH)
    obs.reset(Q0, np.zeros(6), tau)
    tau_ext = dyn.jacobian(Q0).T @ WRENCH
    t = 0.0
    for dt in (0.001, 0.002, 0.001, 0.005, 0.0005, 0.001, 0.03, 0.001):  # missed samples
        t += dt
        est = obs.update(Q0, np.zeros(6), tau, dt_s=dt)
        assert_allclose(est.r_nm, tau_ext * (1 - np.exp(-GAINS * t)), rtol=1e-9, atol=1e-12)
    # Assuming 1 ms per sample instead would lag the law (what a fixed period did).
    fixed = observer(dyn)
    fixed.reset(Q0, np.zeros(6), tau)
    for _ in range(8):
        est_fixed = fixed.update(Q0, np.zeros(6), tau)
    assert np.abs(est_fixed.r_nm - est.r_nm).max() > 0.1


def test_nominal_dt_is_the_default(dyn: RobotDynamics) -> None:
    a, b = observer(dyn), observer(dyn)
    tau = static_tau(dyn, WRENCH)
    for _ in range(5):
        ea = a.update(Q0, np.zeros(6), tau)
        eb = b.update(Q0, np.zeros(6), tau, dt_s=0.001)
    assert_allclose(ea.r_nm, eb.r_nm, rtol=0, atol=0)


def test_warm_restart_keeps_the_residual_over_a_gap(dyn: RobotDynamics) -> None:
    obs = observer(dyn)
    tau = static_tau(dyn, WRENCH)
    obs.reset(Q0, np.zeros(6), tau)
    for _ in range(300):
        before = obs.update(Q0, np.zeros(6), tau)
    obs.restart_warm()
    # A 2 s gap: the residual (and so the estimate) is carried over unchanged, not reset ...
    est = obs.update(Q0, np.zeros(6), tau, dt_s=2.0)
    assert_allclose(est.r_nm, before.r_nm, rtol=0, atol=0)
    assert_allclose(est.wrench_tool0, before.wrench_tool0, rtol=0, atol=1e-12)
    # ... and the first-order law goes on from it: r+ = a r + (1 - a) tau_ext.
    a = np.exp(-GAINS * 0.001)
    tau_ext = dyn.jacobian(Q0).T @ WRENCH
    nxt = obs.update(Q0, np.zeros(6), tau)
    assert_allclose(nxt.r_nm, a * before.r_nm + (1 - a) * tau_ext, rtol=1e-9, atol=1e-12)
    # A cold restart (reset) would have dropped it to 0: a spurious -30 N -> 0 N step.
    assert abs(before.wrench_tool0[2]) > 25.0


def test_invalid_period_is_rejected(dyn: RobotDynamics) -> None:
    obs = observer(dyn)
    tau = static_tau(dyn, WRENCH)
    obs.update(Q0, np.zeros(6), tau)
    with pytest.raises(InputError, match='dt_s'):
        obs.update(Q0, np.zeros(6), tau, dt_s=-0.001)
