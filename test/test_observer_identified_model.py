"""Observer options for an identified model: friction law, effort ripple, encoder velocity."""

import numpy as np
import pytest

from dobhsmic.core.dynamics import RobotDynamics
from dobhsmic.core.errors import ConfigError
from dobhsmic.core.friction import FrictionModel
from dobhsmic.core.identification.friction_law import FrictionLaw
from dobhsmic.core.identification.ripple import RippleModel
from dobhsmic.core.observer import MomentumObserver, ObserverConfig

DT = 1e-3
Q0 = np.array([0.0, 0.4, 0.33, 0.0, 1.13, 0.0])
FC = np.array([1.2, 1.5, 0.8, 0.25, 0.2, 0.12])
FV = np.array([2.0, 2.0, 1.2, 0.3, 0.25, 0.15])
STRIBECK = FrictionLaw(FC, 1.5 * FC, np.full(6, 0.01), FV, 1e-3)
K_I = np.array([1.0, 10.0, 5.0, 0.5, 1.0, 1.0])


@pytest.fixture(scope='module')
def dyn():
    return RobotDynamics.from_urdf('description/rb03a1_like.urdf')


def _slow_motion(dyn, speed, seconds, tau_ext, noise, seed=0):
    """Joint 1 at a constant low speed; effort = model + Stribeck friction - tau_ext."""
    rng = np.random.default_rng(seed)
    v = np.zeros(6)
    v[0] = speed
    for k in range(int(seconds / DT)):
        q = Q0 + v * k * DT
        tau = dyn.inverse_dynamics(q, v, np.zeros(6)) + STRIBECK.torque(v) - tau_ext
        yield q, v + rng.normal(scale=noise, size=6), tau


def _run(dyn, config, samples):
    obs = MomentumObserver(dyn, config)
    est = None
    for q, dq, tau in samples:
        est = obs.update(q, dq, tau)
    return est


def test_eq2_law_observer_equals_the_friction_model_observer(dyn):
    law = FrictionLaw.eq2(FV, FC)
    model = FrictionModel(viscous_nm_s_rad=FV, coulomb_nm=FC)
    samples = list(_slow_motion(dyn, 0.02, 0.5, np.zeros(6), 0.002))
    a = _run(dyn, ObserverConfig(K_I, friction=law), samples)
    b = _run(dyn, ObserverConfig(K_I, friction=model), samples)
    np.testing.assert_array_equal(a.r_nm, b.r_nm)


def test_effort_ripple_is_removed_from_the_measured_torque(dyn):
    ripple = RippleModel(6 * dyn.reduction_ratio, np.full(6, 0.3), np.full(6, -0.1))
    samples = list(_slow_motion(dyn, 0.02, 1.0, np.zeros(6), 0.0))
    rippled = [(q, dq, tau + ripple.torque(q)) for q, dq, tau in samples]
    clean = _run(dyn, ObserverConfig(K_I, friction=STRIBECK), samples)
    corrected = _run(dyn, ObserverConfig(K_I, friction=STRIBECK, effort_ripple=ripple), rippled)
    raw = _run(dyn, ObserverConfig(K_I, friction=STRIBECK), rippled)
    np.testing.assert_allclose(corrected.r_nm, clean.r_nm, atol=1e-9)
    assert np.abs(raw.r_nm - clean.r_nm).max() > 0.05


def test_encoder_velocity_removes_the_noise_bias_of_the_steep_friction(dyn):
    """3 mrad/s on joint 1 with 2 mrad/s of velocity noise.

    tanh(v / 1 mrad/s) of the noisy signal is biased low; the encoder difference over 10
    samples is not.
    """
    tau_ext = np.array([0.5, 0.0, 0.0, 0.0, 0.0, 0.0])
    samples = list(_slow_motion(dyn, 0.003, 8.0, tau_ext, 0.002))
    signal = _run(dyn, ObserverConfig(K_I, friction=STRIBECK), samples)
    encoder = _run(dyn, ObserverConfig(K_I, friction=STRIBECK, friction_velocity_window=10),
                   samples)
    assert abs(encoder.r_nm[0] - tau_ext[0]) < 0.01
    assert abs(signal.r_nm[0] - tau_ext[0]) > 0.1


def test_encoder_window_spans_the_samples_seen_and_resets(dyn):
    config = ObserverConfig(K_I, friction=STRIBECK, friction_velocity_window=5)
    obs = MomentumObserver(dyn, config)
    v = np.zeros(6)
    v[1] = 0.01
    dq_signal = v + 0.5  # a wrong velocity signal: only the first sample may use it
    for k in range(3):
        obs.update(Q0 + v * k * DT, dq_signal, np.zeros(6))
    np.testing.assert_allclose(obs._friction_velocity(Q0 + v * 3 * DT, dq_signal, DT), v,
                               atol=1e-12)
    obs.reset(Q0, v)
    np.testing.assert_array_equal(obs._friction_velocity(Q0, dq_signal, DT), dq_signal)


def test_encoder_window_uses_the_stamp_intervals_and_restarts_over_a_gap(dyn):
    """Jittered sample intervals (0.5-2 ms): the difference divides by the elapsed time."""
    obs = MomentumObserver(dyn, ObserverConfig(K_I, friction=STRIBECK,
                                               friction_velocity_window=4))
    v = np.zeros(6)
    v[2] = -0.02
    dq_signal = v + 0.3
    rng = np.random.default_rng(1)
    t_s = 0.0
    for _ in range(6):
        dt_s = float(rng.uniform(0.5e-3, 2e-3))
        t_s += dt_s
        obs.update(Q0 + v * t_s, dq_signal, np.zeros(6), dt_s=dt_s)
    dt_s = 1.7e-3
    np.testing.assert_allclose(obs._friction_velocity(Q0 + v * (t_s + dt_s), dq_signal, dt_s),
                               v, atol=1e-12)
    obs.restart_warm()
    np.testing.assert_array_equal(obs._friction_velocity(Q0, dq_signal, 0.05), dq_signal)


def test_invalid_options_are_config_errors():
    with pytest.raises(ConfigError, match='friction_velocity_window'):
        ObserverConfig(K_I, friction_velocity_window=-1)
    with pytest.raises(ConfigError, match='effort_ripple'):
        ObserverConfig(K_I, effort_ripple=object())
    with pytest.raises(ConfigError, match='friction: expected a friction law'):
        ObserverConfig(K_I, friction=object())
    with pytest.raises(ConfigError, match='expected 6 joints'):
        MomentumObserver(RobotDynamics.from_urdf('description/rb03a1_like.urdf'),
                         ObserverConfig(K_I, friction=FrictionLaw.eq2([1.0], [1.0])))


def test_the_builder_loads_an_identified_model_file(dyn, tmp_path):
    from dobhsmic.core.builder import (
        ControllerSettings,
        ObserverSettings,
        build_dynamics,
        build_observer,
    )
    from dobhsmic.core.identification.base_parameters import base_parameters, full_parameters
    from dobhsmic.core.identification.model_file import IdentifiedModel

    nominal_file = 'description/rb03a1_like_nominal_paper_like.urdf'
    nominal = RobotDynamics.from_urdf(nominal_file)
    base = base_parameters(nominal)
    ripple = RippleModel(6 * nominal.reduction_ratio, np.full(6, 0.2), np.zeros(6))
    model = IdentifiedModel(
        nominal.model_name, tuple(nominal.joint_names), STRIBECK, ('stribeck',) * 6,
        {}, FrictionLaw.eq2(FV, FC), ripple, (6,) * 6, (0.0,) * 6, base.base_names(),
        base.project(full_parameters(dyn)), np.zeros(base.rank), full_parameters(dyn))
    path = str(model.save(tmp_path / 'identified.yaml'))
    settings = ObserverSettings(model_file=nominal_file, identified_model_file=path,
                                friction_velocity_window=10)
    obs = build_observer(settings)
    assert obs.config.friction is not settings.friction
    assert obs.config.friction_velocity_window == 10
    assert obs.config.effort_ripple is not None
    q = Q0 + 0.1
    np.testing.assert_allclose(obs.dynamics.gravity(q), dyn.gravity(q), atol=1e-12)
    assert np.abs(nominal.gravity(q) - dyn.gravity(q)).max() > 0.05
    controller = build_dynamics(ControllerSettings(model_file=nominal_file,
                                                   identified_model_file=path))
    np.testing.assert_allclose(controller.mass_matrix(q), dyn.mass_matrix(q), atol=1e-12)
    plain = build_observer(ObserverSettings(model_file=nominal_file))
    assert plain.config.effort_ripple is None and plain.config.friction_velocity_window == 0
