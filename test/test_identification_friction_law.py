"""The identified friction law (dobhsmic.core.identification.friction_law)."""

import numpy as np
import pytest

from dobhsmic.core.errors import ConfigError
from dobhsmic.core.friction import FrictionModel, stribeck_friction
from dobhsmic.core.identification.friction_law import FrictionLaw

FC = np.array([1.2, 1.5, 0.8])
FV = np.array([2.0, 2.0, 1.2])


def test_eq2_law_is_the_observer_friction_bit_for_bit():
    law = FrictionLaw.eq2(FV, FC, 1e-3)
    model = FrictionModel(viscous_nm_s_rad=list(FV) * 2, coulomb_nm=list(FC) * 2)
    rng = np.random.default_rng(1)
    for _ in range(50):
        dq = rng.normal(scale=0.01, size=3)
        assert np.array_equal(law.torque(dq), model.torque(np.tile(dq, 2))[:3])
    assert not law.has_stribeck.any()


def test_stribeck_law_equals_the_simulator_friction_and_is_odd():
    law = FrictionLaw(FC, 1.5 * FC, np.full(3, 0.01), FV, 1e-3)
    v = np.linspace(-0.2, 0.2, 401)
    for j in range(3):
        np.testing.assert_allclose(law.joint_torque(j, v),
                                   stribeck_friction(v, FC[j], FV[j], 1.5, 0.01, 1e-3),
                                   rtol=1e-14, atol=1e-15)
        np.testing.assert_allclose(law.joint_torque(j, -v), -law.joint_torque(j, v))
    # The static peak is reached near v_s / 3, the Coulomb level far above v_s.
    assert law.joint_torque(0, 0.004) == pytest.approx(1.2 * (1 + 0.5 * np.exp(-0.16)) * np.tanh(4)
                                                       + 2.0 * 0.004)
    np.testing.assert_allclose(law.torque(np.full(3, 1e-4)),
                               [law.joint_torque(j, 1e-4) for j in range(3)])


def test_mapping_round_trip_and_validation():
    law = FrictionLaw(FC, 1.4 * FC, np.full(3, 0.02), FV, 2e-3)
    again = FrictionLaw.from_mapping(law.to_mapping())
    v = np.array([0.003, -0.02, 0.5])
    np.testing.assert_array_equal(again.torque(v), law.torque(v))
    with pytest.raises(ConfigError, match='expected keys'):
        FrictionLaw.from_mapping({'coulomb_nm': [1.0]})
    with pytest.raises(ConfigError, match='stribeck_velocity_rad_s: expected values > 0'):
        FrictionLaw(FC, FC, np.zeros(3), FV)
    with pytest.raises(ConfigError, match='static_nm: expected 3 numbers'):
        FrictionLaw(FC, FC[:2], np.ones(3), FV)
