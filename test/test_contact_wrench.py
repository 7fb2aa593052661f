"""Point-contact wrench estimate (dobhsmic.core.contact_wrench)."""

import numpy as np
import pytest

from dobhsmic.core.contact_wrench import (
    PointContact,
    cross_matrix,
    observer_residual_std,
)
from dobhsmic.core.dynamics import RobotDynamics
from dobhsmic.core.errors import ConfigError
from dobhsmic.core.observer import MomentumObserver, ObserverConfig

Q0 = np.array([0.0, 0.4, 0.33, 0.0, 1.13, 0.0])


@pytest.fixture(scope='module')
def jacobians():
    dyn = RobotDynamics.from_urdf('description/rb03a1_like.urdf')
    rng = np.random.default_rng(0)
    return dyn, [dyn.jacobian(Q0 + rng.uniform(-0.3, 0.3, 6)) for _ in range(10)]


def test_cross_matrix_is_the_cross_product():
    c, f = np.array([0.1, -0.2, 0.3]), np.array([1.0, 2.0, -3.0])
    np.testing.assert_allclose(cross_matrix(c).dot(f), np.cross(c, f), atol=1e-15)


def test_a_force_through_the_point_is_recovered_exactly(jacobians):
    _, jacs = jacobians
    c = np.array([0.0, 0.01, 0.12])
    contact = PointContact(c, [0.01, 0.02, 0.01, 0.003, 0.003, 0.002])
    f = np.array([3.0, -1.0, -40.0])
    wrench = np.concatenate([f, np.cross(c, f)])
    for jac in jacs:
        np.testing.assert_allclose(contact.wrench(jac, jac.T.dot(wrench)), wrench, atol=1e-9)


def test_errors_no_contact_force_can_produce_are_rejected(jacobians):
    """Linear in r; an error with B^T W e = 0 leaves the estimate unchanged."""
    _, jacs = jacobians
    std = np.array([0.01, 0.02, 0.01, 0.003, 0.003, 0.002])
    contact = PointContact((0.0, 0.0, 0.0), std)
    rng = np.random.default_rng(1)
    for jac in jacs:
        b = jac.T.dot(contact.wrench_map)
        w = 1.0 / std ** 2
        r = rng.normal(size=6)
        z = rng.normal(size=6)
        proj = b.dot(np.linalg.solve((b.T * w).dot(b), (b.T * w)))
        e = z - proj.dot(z)
        np.testing.assert_allclose(contact.wrench(jac, r + e), contact.wrench(jac, r),
                                   atol=1e-9)
        g = rng.normal(size=3)
        np.testing.assert_allclose(contact.wrench(jac, r + b.dot(g)),
                                   contact.wrench(jac, r) + contact.wrench_map.dot(g),
                                   atol=1e-9)


def test_the_observer_publishes_the_point_contact_wrench(jacobians):
    dyn, _ = jacobians
    f = np.array([2.0, -1.0, -30.0])
    wrench = np.concatenate([f, np.zeros(3)])
    gains = np.full(6, 20.0)
    std = observer_residual_std([0.3, 0.4, 0.2, 0.05, 0.05, 0.03], gains, 1e-3)
    obs = MomentumObserver(dyn, ObserverConfig(gains, point_contact=PointContact((0, 0, 0),
                                                                                 std)))
    tau = dyn.gravity(Q0) - dyn.jacobian(Q0).T.dot(wrench)
    est = None
    for _ in range(2000):
        est = obs.update(Q0, np.zeros(6), tau)
    np.testing.assert_allclose(est.wrench_tool0, wrench, atol=1e-6)
    assert std[0] == pytest.approx(0.3 * np.sqrt(20.0 * 1e-3 / 2.0))


def test_invalid_contacts_are_refused(jacobians):
    dyn, _ = jacobians
    with pytest.raises(ConfigError, match='contact_point_tool0_m'):
        PointContact((0.0, 0.0))
    with pytest.raises(ConfigError, match='residual_std_nm: expected positive'):
        PointContact((0, 0, 0), [0.1, 0.0])
    with pytest.raises(ConfigError, match='expected 6 values'):
        MomentumObserver(dyn, ObserverConfig(np.ones(6),
                                             point_contact=PointContact((0, 0, 0), [1, 2])))
