"""The identified-model file (model_file) and the procedure settings (settings)."""

import numpy as np
import pytest

from dobhsmic.core.dynamics import RobotDynamics
from dobhsmic.core.errors import ConfigError, ModelError
from dobhsmic.core.identification.base_parameters import base_parameters, full_parameters
from dobhsmic.core.identification.friction_law import FrictionLaw
from dobhsmic.core.identification.model_file import IdentifiedModel
from dobhsmic.core.identification.ripple import RippleModel
from dobhsmic.core.identification.settings import IdentificationSettings


@pytest.fixture(scope='module')
def models():
    true = RobotDynamics.from_urdf('description/rb03a1_like.urdf')
    nominal = RobotDynamics.from_urdf('description/rb03a1_like_nominal_paper_like.urdf')
    return true, nominal


def _identified(true, nominal):
    base = base_parameters(nominal)
    beta = base.project(full_parameters(true))
    law = FrictionLaw(np.full(6, 1.0), np.full(6, 1.5), np.full(6, 0.01), np.full(6, 2.0))
    return IdentifiedModel(
        nominal.model_name, tuple(nominal.joint_names), law, ('stribeck',) * 6,
        {'coulomb_nm': [0.01] * 6}, FrictionLaw.eq2(np.full(6, 2.0), np.full(6, 1.2)),
        RippleModel(6 * nominal.reduction_ratio, np.full(6, 0.1), np.zeros(6)), (6,) * 6,
        (0.001,) * 6, base.base_names(), beta, np.full(base.rank, 1e-3),
        full_parameters(true), {'note': np.float64(1.5), 'list': np.arange(3)})


def test_dynamics_of_the_file_is_the_model_it_describes(models):
    true, nominal = models
    ident = _identified(true, nominal).dynamics(nominal)
    rng = np.random.default_rng(0)
    for _ in range(10):
        q, dq = rng.uniform(-1, 1, 6), rng.normal(size=6)
        np.testing.assert_allclose(ident.mass_matrix(q), true.mass_matrix(q), atol=1e-12)
        np.testing.assert_allclose(ident.gravity(q), true.gravity(q), atol=1e-12)
        np.testing.assert_allclose(ident.coriolis_matrix(q, dq), true.coriolis_matrix(q, dq),
                                   atol=1e-12)
        np.testing.assert_allclose(ident.jacobian(q), nominal.jacobian(q), atol=1e-15)
    # The nominal model is left untouched.
    np.testing.assert_array_equal(full_parameters(nominal), full_parameters(
        RobotDynamics.from_urdf('description/rb03a1_like_nominal_paper_like.urdf')))


def test_round_trip_through_yaml(models, tmp_path):
    true, nominal = models
    model = _identified(true, nominal)
    path = model.save(tmp_path / 'sub' / 'identified.yaml')
    again = IdentifiedModel.load(path)
    assert again.joint_names == model.joint_names and again.friction_laws == model.friction_laws
    np.testing.assert_array_equal(again.parameters, model.parameters)
    np.testing.assert_array_equal(again.base_values, model.base_values)
    dq = np.linspace(-0.05, 0.05, 6)
    np.testing.assert_array_equal(again.friction.torque(dq), model.friction.torque(dq))
    np.testing.assert_array_equal(again.ripple.torque(dq), model.ripple.torque(dq))
    assert again.info == {'note': 1.5, 'list': [0, 1, 2]}


def test_mismatches_are_refused(models, tmp_path):
    true, nominal = models
    model = _identified(true, nominal)
    other = nominal.with_inertial_parameters(*nominal.inertial_parameters())   # a copy
    model.dynamics(other)
    with pytest.raises(ModelError, match='expected joints'):
        IdentifiedModel(**{**model.__dict__, 'joint_names': ('a',) * 6}).dynamics(nominal)
    bad = tmp_path / 'bad.yaml'
    bad.write_text('format: something_else\n', encoding='utf-8')
    with pytest.raises(ConfigError, match="expected format 'dobhsmic_identified_model'"):
        IdentifiedModel.load(bad)
    with pytest.raises(ConfigError, match='expected 66 inertial parameters'):
        IdentifiedModel(**{**model.__dict__, 'parameters': np.zeros(3)})


def test_settings_from_a_nested_mapping():
    settings = IdentificationSettings.from_mapping({
        'sweep': {'speeds_rad_s': [0.002, 0.01, 0.05]},
        'limits': {'speed_fraction': 0.3, 'workspace': {'lower_m': [-1, -1, 0.1],
                                                        'upper_m': [1, 1, 1.5]}},
        'joints': [0, 1], 'ripple_order': 6})
    assert settings.sweep.speeds_rad_s == (0.002, 0.01, 0.05)
    assert settings.limits.workspace is not None and settings.limits.workspace.lower_m[2] == 0.1
    assert settings.swept_joints(6) == (0, 1) and settings.ripple_order == 6
    assert IdentificationSettings().swept_joints(7) == tuple(range(7))
    with pytest.raises(ConfigError, match="got 'nonsense'"):
        IdentificationSettings.from_mapping({'nonsense': 1})
    with pytest.raises(ConfigError, match=r"identification.sweep: expected keys among .*"
                       r"\['speed'\]"):
        IdentificationSettings.from_mapping({'sweep': {'speed': 1}})
    with pytest.raises(ConfigError, match='expected indices below 6'):
        IdentificationSettings(joints=(7,)).swept_joints(6)
