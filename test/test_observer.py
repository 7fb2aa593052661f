"""Momentum observer (eqs. 7-11) against a simulated arm with the true model."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import numpy as np
from numpy.testing import assert_allclose
import pytest

from dobhsmic.core.dynamics import RobotDynamics
from dobhsmic.core.errors import ConfigError, InputError
from dobhsmic.core.friction import FrictionModel
from dobhsmic.core.observer import (
    MomentumObserver,
    ObserverConfig,
    TorqueCompensation,
    compensation_increment,
    naive_wrench,
)
from dobhsmic.core.settings import parse

ROOT = Path(__file__).resolve().parents[1]
URDF = ROOT / 'description' / 'rb03a1_like.urdf'
Q0 = np.array([0.2, 0.4, -0.5, 0.3, 0.9, 0.1])
GAINS = np.array([40.0, 50.0, 60.0, 45.0, 55.0, 65.0])
# A wide smooth-sign band keeps the simulated friction non-stiff for RK4 at 0.25 ms.
FRICTION = FrictionModel([2.0, 2.0, 1.2, 0.3, 0.25, 0.15], [1.2, 1.5, 0.8, 0.25, 0.2, 0.12],
                         sign_velocity_rad_s=0.1)
DT = 1e-3
SUBSTEPS = 4


@pytest.fixture(scope='module')
def dyn() -> RobotDynamics:
    return RobotDynamics.from_urdf(URDF)


class Log:
    def __init__(self) -> None:
        self.t: list[float] = []
        self.r: list[np.ndarray] = []
        self.r_ref: list[np.ndarray] = []
        self.tau_ext: list[np.ndarray] = []
        self.wrench: list[np.ndarray] = []
        self.naive: list[np.ndarray] = []
        self.q: list[np.ndarray] = []
        self.dq: list[np.ndarray] = []


def simulate(dyn: RobotDynamics, observer: MomentumObserver, duration_s: float,
             wrench_of_t: Callable[[float], np.ndarray],
             q_ref_of_t: Callable[[float], np.ndarray]) -> Log:
    """RK4 of the true joint dynamics; the first-order law r_ref is integrated beside it.

    State: q, dq and r_ref with r_ref_dot = K_I (tau_ext(t) - r_ref). Applied torque:
    gravity compensation + joint PD around q_ref(t) (continuous in time).
    """
    m0 = np.diag(dyn.mass_matrix(Q0))
    omega = 120.0
    kp, kd = m0 * omega**2, 2.0 * m0 * omega

    def applied(t: float, q: np.ndarray, dq: np.ndarray) -> np.ndarray:
        return dyn.gravity(q) + kp * (q_ref_of_t(t) - q) - kd * dq

    def deriv(t: float, x: np.ndarray, wrench: np.ndarray) -> np.ndarray:
        q, dq, r_ref = x[:6], x[6:12], x[12:]
        terms = dyn.terms(q, dq, kinematics=False)
        tau_ext = terms.J.T @ wrench
        rhs = applied(t, q, dq) + tau_ext - terms.C_r @ dq - terms.G - FRICTION.torque(dq)
        ddq = np.linalg.solve(terms.M, rhs)
        return np.concatenate([dq, ddq, GAINS * (tau_ext - r_ref)])

    x = np.concatenate([q_ref_of_t(0.0), np.zeros(12)])
    log = Log()
    h = DT / SUBSTEPS
    n_samples = int(round(duration_s / DT))
    for k in range(n_samples + 1):
        t = k * DT
        q, dq = x[:6], x[6:12]
        wrench = wrench_of_t(t)
        est = observer.update(q.copy(), dq.copy(), applied(t, q, dq))
        log.t.append(t)
        log.r.append(est.r_nm)
        log.r_ref.append(x[12:].copy())
        log.tau_ext.append(dyn.jacobian(q).T @ wrench)
        log.wrench.append(est.wrench_tool0)
        log.naive.append(est.naive_wrench_tool0)
        log.q.append(q.copy())
        log.dq.append(dq.copy())
        if k == n_samples:
            break
        for j in range(SUBSTEPS):
            ts = t + j * h
            k1 = deriv(ts, x, wrench)
            k2 = deriv(ts + h / 2, x + h / 2 * k1, wrench)
            k3 = deriv(ts + h / 2, x + h / 2 * k2, wrench)
            k4 = deriv(ts + h, x + h * k3, wrench)
            x = x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return log


def make_observer(dyn: RobotDynamics, **kwargs: object) -> MomentumObserver:
    config = ObserverConfig(gains_per_s=GAINS, dt_s=DT, friction=FRICTION)
    return MomentumObserver(dyn, config, **kwargs)  # type: ignore[arg-type]


def test_step_response_follows_first_order_law(dyn: RobotDynamics) -> None:
    f0 = np.array([5.0, -4.0, -20.0, 0.5, -0.4, 0.6])
    f1 = np.array([-8.0, 10.0, -35.0, -0.6, 0.8, -0.9])
    t_step = 0.3

    def wrench(t: float) -> np.ndarray:
        return f0 if t < t_step - 1e-9 else f1

    observer = make_observer(dyn)
    log = simulate(dyn, observer, 1.2, wrench, lambda t: Q0)
    r, r_ref, tau_ext = np.array(log.r), np.array(log.r_ref), np.array(log.tau_ext)
    k_step = int(round(t_step / DT))
    size_0 = np.abs(tau_ext[0])
    size_1 = np.abs(tau_ext[k_step] - tau_ext[k_step - 1])
    assert size_0.min() > 0.3 and size_1.min() > 0.3       # every joint sees a real step
    # r_i follows r_dot = K_I (tau_ext - r) within 1 % of the step, over both responses.
    err_0 = np.abs(r[:k_step] - r_ref[:k_step]).max(axis=0)
    err_1 = np.abs(r[k_step:] - r_ref[k_step:]).max(axis=0)
    assert np.all(err_0 <= 0.01 * size_0), err_0 / size_0
    assert np.all(err_1 <= 0.01 * size_1), err_1 / size_1
    # The comparison is meaningful: the lag of the law is large against the 1 % band.
    lag = np.abs(r_ref[k_step:] - tau_ext[k_step:]).max(axis=0)
    assert np.all(lag > 0.5 * size_1)
    # Converged: the wrench estimate equals the applied wrench, the residual tau_ext.
    assert_allclose(log.wrench[-1], f1, atol=1e-6, rtol=0)
    assert_allclose(r[-1], tau_ext[-1], atol=1e-6, rtol=0)
    assert_allclose(log.wrench[k_step - 1], f0, atol=1e-4, rtol=0)
    # At rest the naive estimate agrees too (same model), with the same sign convention.
    assert_allclose(log.naive[-1], f1, atol=1e-5, rtol=0)


def test_zero_wrench_in_free_motion_stays_zero(dyn: RobotDynamics) -> None:
    amp = np.array([0.3, 0.2, 0.25, 0.4, 0.3, 0.5])

    def q_ref(t: float) -> np.ndarray:          # starts with zero velocity and acceleration
        return Q0 + amp * (1.0 - np.cos(2 * np.pi * 0.8 * t)) ** 2 / 4.0

    observer = make_observer(dyn)
    log = simulate(dyn, observer, 0.6, lambda t: np.zeros(6), q_ref)
    dq = np.array(log.dq)
    assert np.abs(dq).max() > 0.5                   # it really moves
    r = np.array(log.r)
    # Only the trapezoidal quadrature of beta over 1 ms remains (motion torques are ~10 N m).
    assert np.abs(r).max() < 1e-4, np.abs(r).max(axis=0)
    assert np.abs(np.array(log.wrench)).max() < 1e-3
    # The naive estimate misses M ddq and is far from zero in the same motion.
    assert np.abs(np.array(log.naive)).max() > 1.0


def static_inputs(dyn: RobotDynamics, wrench: np.ndarray,
                  model_error: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Arm at rest at Q0 under an external wrench: tau = G - J^T F - model error."""
    tau = dyn.gravity(Q0) - dyn.jacobian(Q0).T @ wrench - model_error
    return Q0.copy(), np.zeros(6), tau


def run_static(observer: MomentumObserver, inputs: tuple[np.ndarray, ...], n: int) -> object:
    est = None
    for _ in range(n):
        est = observer.update(*inputs)
    return est


def test_discrete_law_is_exact_for_a_static_step(dyn: RobotDynamics) -> None:
    wrench = np.array([3.0, -2.0, -30.0, 0.4, 0.2, -0.1])
    inputs = static_inputs(dyn, wrench, np.zeros(6))
    observer = make_observer(dyn)
    observer.reset(Q0, np.zeros(6), inputs[2])
    assert_allclose(observer.p_hat, np.zeros(6))
    tau_ext = dyn.jacobian(Q0).T @ wrench
    for k in range(1, 40):
        est = observer.update(*inputs)
        assert_allclose(est.r_nm, tau_ext * (1 - np.exp(-GAINS * k * DT)), rtol=1e-9,
                        atol=1e-12)
    observer.reset(Q0, np.zeros(6))
    assert_allclose(observer.r_nm, np.zeros(6))


def test_compensation_sign_and_naive(dyn: RobotDynamics) -> None:
    wrench = np.array([3.0, -2.0, -30.0, 0.4, 0.2, -0.1])
    model_error = np.array([0.5, -1.0, 0.7, 0.05, -0.03, 0.02])
    inputs = static_inputs(dyn, wrench, model_error)
    tau_ext = dyn.jacobian(Q0).T @ wrench
    plain = make_observer(dyn)
    est = run_static(plain, inputs, 2000)
    assert_allclose(est.r_nm, tau_ext + model_error, atol=1e-6)    # type: ignore[attr-defined]
    comp = make_observer(dyn, compensation=TorqueCompensation.constant(model_error))
    est = run_static(comp, inputs, 2000)
    assert_allclose(est.r_nm, tau_ext, atol=1e-6)                  # type: ignore[attr-defined]
    assert_allclose(est.wrench_tool0, wrench, atol=1e-6)           # type: ignore[attr-defined]
    assert_allclose(est.tau_compensation_nm, model_error)          # type: ignore[attr-defined]
    # The naive estimate: J^-T (G + tau_f + C_r dq - tau), no compensation, at rest = F + err.
    naive_expected = np.linalg.solve(dyn.jacobian(Q0).T, tau_ext + model_error)
    assert_allclose(est.naive_wrench_tool0, naive_expected, atol=1e-9)  # type: ignore
    assert_allclose(naive_wrench(dyn, *inputs, FRICTION), naive_expected, atol=1e-9)
    # One accumulate step with the sensor difference removes the error.
    increment = compensation_increment(dyn, Q0[None, :], np.linalg.solve(
        dyn.jacobian(Q0).T, tau_ext + model_error)[None, :], wrench[None, :])
    table = TorqueCompensation.zeros_along(np.stack([Q0, Q0 + 0.1])).accumulate(
        Q0[None, :], increment)
    assert_allclose(table.torque(Q0), model_error, atol=1e-9)


def test_compensation_table_lookup() -> None:
    rng = np.random.default_rng(1)
    start, end = rng.normal(size=6), rng.normal(size=6)
    s = np.linspace(0.0, 1.0, 11)
    q_samples = start + s[:, None] * (end - start)
    tau = np.outer(s, np.arange(1.0, 7.0))             # linear along the path
    table = TorqueCompensation(q_samples, tau)
    # On the path: exact linear interpolation, also between samples.
    for frac in (0.0, 0.05, 0.37, 0.5, 0.999, 1.0):
        q = start + frac * (end - start)
        assert_allclose(table.torque(q), frac * np.arange(1.0, 7.0), atol=1e-12)
    # Off the path: the closest point of the polyline is used.
    normal = rng.normal(size=6)
    normal -= normal @ (end - start) / ((end - start) @ (end - start)) * (end - start)
    q = start + 0.42 * (end - start) + 0.01 * normal / np.linalg.norm(normal)
    assert_allclose(table.torque(q), 0.42 * np.arange(1.0, 7.0), atol=1e-12)
    # Beyond the ends: clamped to the end samples.
    assert_allclose(table.torque(end + (end - start)), tau[-1], atol=1e-12)
    nearest = TorqueCompensation(q_samples, tau, mode='nearest')
    assert_allclose(nearest.torque(start + 0.42 * (end - start)), tau[4], atol=1e-12)
    const = TorqueCompensation.constant([1, 2, 3, 4, 5, 6])
    assert_allclose(const.torque(rng.normal(size=6)), [1, 2, 3, 4, 5, 6])
    assert const.is_constant and len(table) == 11


def test_compensation_windowed_search_matches_global() -> None:
    t = np.linspace(0.0, 4 * np.pi, 400)
    q_samples = np.stack([np.sin(t), np.cos(t), 0.1 * t, np.sin(2 * t), 0.3 * t, np.cos(3 * t)],
                         axis=1)
    tau = np.stack([t, -t, t**2, np.sin(t), np.cos(t), np.ones_like(t)], axis=1)
    table = TorqueCompensation(q_samples, tau, window=4)
    rng = np.random.default_rng(2)
    # Follow the path forwards, then jump to far-away points: same answers as global search.
    queries = [q_samples[i] + 1e-3 * rng.normal(size=6) for i in range(0, 400, 3)]
    queries += [q_samples[i] + 1e-3 * rng.normal(size=6) for i in (350, 10, 200, 5)]
    for q in queries:
        local = table.torque(q)
        table_global = TorqueCompensation(q_samples, tau, window=10000)
        assert_allclose(local, table_global.torque(q), atol=1e-12)


def test_compensation_files_and_accumulate(tmp_path: Path) -> None:
    q_samples = np.stack([np.zeros(6), np.ones(6), 2 * np.ones(6)])
    tau = np.array([[0.0] * 6, [1.0] * 6, [4.0] * 6])
    table = TorqueCompensation(q_samples, tau)
    path = table.save(tmp_path / 'comp.npz')
    loaded = TorqueCompensation.load(path)
    assert_allclose(loaded.q_samples_rad, q_samples)
    assert_allclose(loaded.tau_nm, tau)
    assert loaded.mode == 'interpolate'
    yaml_path = tmp_path / 'comp.yaml'
    yaml_path.write_text('q_samples_rad: [[0,0,0,0,0,0],[1,1,1,1,1,1]]\n'
                         'tau_nm: [[0,0,0,0,0,0],[2,2,2,2,2,2]]\n')
    from_yaml = TorqueCompensation.load(yaml_path)
    assert_allclose(from_yaml.torque(np.full(6, 0.25)), np.full(6, 0.5), atol=1e-12)
    const_path = tmp_path / 'const.yaml'
    const_path.write_text('constant_nm: [1, 2, 3, 4, 5, 6]\n')
    assert_allclose(TorqueCompensation.from_yaml(const_path).torque(np.zeros(6)),
                    [1, 2, 3, 4, 5, 6])
    # accumulate: new samples, old lookup + delta.
    new_q = np.stack([np.full(6, 0.5), np.full(6, 1.5)])
    acc = table.accumulate(new_q, np.array([[1.0] * 6, [-1.0] * 6]))
    assert_allclose(acc.q_samples_rad, new_q)
    assert_allclose(acc.tau_nm, [[1.5] * 6, [1.5] * 6], atol=1e-12)
    assert_allclose(table.tau_nm, tau)                   # the original is unchanged
    acc2 = acc.accumulate(new_q, np.full(6, 0.5))
    assert_allclose(acc2.tau_nm, [[2.0] * 6, [2.0] * 6], atol=1e-12)
    with pytest.raises(ConfigError, match='shape'):
        TorqueCompensation(q_samples, tau[:2])
    with pytest.raises(ConfigError, match='mode'):
        TorqueCompensation(q_samples, tau, mode='cubic')
    with pytest.raises(ConfigError, match='unknown'):
        TorqueCompensation.from_mapping({'constant': [0] * 6})
    with pytest.raises(ConfigError):
        TorqueCompensation.load(tmp_path / 'missing.npz')


def test_invalid_configs_rejected() -> None:
    with pytest.raises(ConfigError, match='gains_per_s: expected 6'):   # n from the model
        MomentumObserver(RobotDynamics.from_urdf(URDF), ObserverConfig(gains_per_s=[1.0, 2.0]))
    with pytest.raises(ConfigError, match='> 0'):
        ObserverConfig(gains_per_s=[1.0, 10.0, 5.0, 0.5, 0.0, 0.01])
    with pytest.raises(ConfigError, match='finite'):
        ObserverConfig(gains_per_s=[1.0, np.nan, 5.0, 0.5, 1.0, 0.01])
    with pytest.raises(ConfigError, match='dt_s'):
        ObserverConfig(gains_per_s=GAINS, dt_s=0.0)
    with pytest.raises(ConfigError, match='jacobian_damping'):
        ObserverConfig(gains_per_s=GAINS, jacobian_damping=-1e-3)
    with pytest.raises(ConfigError, match='friction'):
        ObserverConfig(gains_per_s=GAINS, friction={'coulomb_nm': 1})  # type: ignore[arg-type]
    with pytest.raises(ConfigError, match='gain: expected one of gains_per_s'):
        parse(ObserverConfig, {'gains_per_s': GAINS.tolist(), 'gain': 1})
    with pytest.raises(ConfigError, match='gains_per_s'):
        parse(ObserverConfig, {'dt_s': 0.001})
    cfg = parse(ObserverConfig, {
        'gains_per_s': [1, 10, 5, 0.5, 1, 0.01], 'dt_s': 0.002,
        'friction.viscous_nm_s_rad': [1.0] * 6, 'friction.coulomb_nm': [0.5] * 6})
    assert_allclose(cfg.gains, np.array([1, 10, 5, 0.5, 1, 0.01]))
    assert cfg.dt_s == 0.002
    assert_allclose(cfg.friction.coulomb, np.full(6, 0.5))
    nested = parse(ObserverConfig, {'gains_per_s': 2.0, 'friction': {
        'viscous_nm_s_rad': [1.0] * 6, 'coulomb_nm': [0.5] * 6, 'sign_velocity_rad_s': 0.01}})
    assert nested.friction.sign_velocity_rad_s == 0.01
    assert_allclose(nested.gains, [2.0])            # one value: every joint of the model
    assert_allclose(MomentumObserver(RobotDynamics.from_urdf(URDF), nested)._gains,
                    np.full(6, 2.0))
    with pytest.raises(ConfigError):
        MomentumObserver(RobotDynamics.from_urdf(URDF), {'gains_per_s': 1})  # type: ignore


def test_invalid_inputs_rejected(dyn: RobotDynamics) -> None:
    observer = make_observer(dyn)
    with pytest.raises(InputError, match='tau_measured_nm'):
        observer.update(Q0, np.zeros(6), np.array([0, 0, np.nan, 0, 0, 0.0]))
    with pytest.raises(InputError, match='dq'):
        observer.update(Q0, np.zeros(5), np.zeros(6))
    with pytest.raises(InputError, match='q'):
        observer.reset([0.0] * 7, np.zeros(6))
    assert not observer.initialized
    est = observer.update(list(Q0), [0.0] * 6, [0.0] * 6)     # lists are accepted
    assert_allclose(est.r_nm, np.zeros(6))


def test_update_from_terms_equals_update(dyn: RobotDynamics) -> None:
    config = ObserverConfig(gains_per_s=GAINS, friction=FRICTION)
    a, b = MomentumObserver(dyn, config), MomentumObserver(dyn, config)
    rng = np.random.default_rng(37)
    for k in range(50):
        q = Q0 + 0.01 * np.sin(0.02 * k + np.arange(6))
        dq = 0.1 * np.cos(0.02 * k + np.arange(6))
        tau = dyn.gravity(q) + rng.normal(scale=0.2, size=6)
        est_a = a.update(q, dq, tau)
        est_b = b.update_from_terms(dyn.terms(q, dq), tau)    # with kinematics: unused here
        for x, y in zip(est_a, est_b):
            np.testing.assert_array_equal(x, y)
    assert np.abs(est_a.r_nm).max() > 0.0
