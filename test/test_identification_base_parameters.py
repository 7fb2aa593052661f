"""Joint-torque regressor and base parameters (dobhsmic.core.identification.base_parameters)."""

import numpy as np
import pinocchio as pin
import pytest

from dobhsmic.core.dynamics import RobotDynamics
from dobhsmic.core.errors import InputError
from dobhsmic.core.identification.base_parameters import (
    base_parameters,
    full_parameters,
    pseudo_inertia_eigenvalues,
    torque_regressor,
    with_full_parameters,
)


@pytest.fixture(scope='module')
def models():
    true = RobotDynamics.from_urdf('description/rb03a1_like.urdf')
    nominal = RobotDynamics.from_urdf('description/rb03a1_like_nominal_paper_like.urdf')
    return true, nominal, base_parameters(nominal)


def _motions(dyn, count, seed):
    rng = np.random.default_rng(seed)
    for _ in range(count):
        yield (rng.uniform(dyn.lower_rad, dyn.upper_rad), rng.normal(size=dyn.n),
               rng.normal(size=dyn.n))


def test_regressor_times_parameters_is_inverse_dynamics_with_armature(models):
    true, _, _ = models
    theta = full_parameters(true)
    raw = pin.buildModelFromUrdf('description/rb03a1_like.urdf')   # independent reference
    raw.armature[:] = true.armature_kg_m2
    data = raw.createData()
    for q, dq, ddq in _motions(true, 20, 1):
        tau = pin.rnea(raw, data, q, dq, ddq)
        np.testing.assert_allclose(torque_regressor(true, q, dq, ddq).dot(theta), tau,
                                   atol=1e-10)
        np.testing.assert_allclose(true.inverse_dynamics(q, dq, ddq), tau, atol=1e-10)
        # M ddq + C dq + G of the package's own dynamics, armature included.
        np.testing.assert_allclose(true.mass_matrix(q).dot(ddq)
                                   + true.coriolis_matrix(q, dq).dot(dq) + true.gravity(q),
                                   tau, atol=1e-10)


def test_base_parameters_give_the_same_torque_for_every_motion(models):
    true, nominal, base = models
    # A 6R arm with a vertical first axis: 36 rigid-body base parameters + 4 separable
    # armatures (joints 3-6; those of joints 1 and 2 fold into Izz combinations).
    assert base.rank == 40 and base.size == 66
    for model in (true, nominal):
        theta = full_parameters(model)
        beta = base.project(theta)
        for q, dq, ddq in _motions(true, 20, 2):
            y = torque_regressor(model, q, dq, ddq)
            np.testing.assert_allclose(base.base_regressor(y).dot(beta), y.dot(theta),
                                       atol=1e-10)
    assert len(base.base_names()) == 40
    with pytest.raises(InputError, match='66 parameters'):
        base.project(np.zeros(5))


def test_full_from_base_is_the_smallest_change_with_the_target_base(models):
    true, nominal, base = models
    target = base.project(full_parameters(true))
    prior = full_parameters(nominal)
    scale = np.maximum(np.abs(prior), 1e-3)
    theta = base.full_from_base(target, prior, scale)
    np.testing.assert_allclose(base.project(theta), target, atol=1e-12)
    # Any other solution (prior + change + null-space move) is farther from the prior.
    p = base.matrix()
    null = np.linalg.svd(p)[2][base.rank:]
    rng = np.random.default_rng(3)
    cost = np.sum(((theta - prior) / scale) ** 2)
    for _ in range(10):
        other = theta + null.T.dot(rng.normal(size=null.shape[0])) * 1e-3
        np.testing.assert_allclose(base.project(other), target, atol=1e-9)
        assert np.sum(((other - prior) / scale) ** 2) >= cost - 1e-12


def test_a_model_with_other_parameters_has_their_dynamics(models):
    true, nominal, _ = models
    copy = with_full_parameters(nominal, full_parameters(true))
    np.testing.assert_array_equal(full_parameters(copy), full_parameters(true))
    for q, dq, ddq in _motions(true, 5, 4):
        np.testing.assert_allclose(copy.inverse_dynamics(q, dq, ddq),
                                   true.inverse_dynamics(q, dq, ddq), atol=1e-10)
        np.testing.assert_allclose(copy.frame_pose(q), nominal.frame_pose(q), atol=1e-15)
    assert copy.tool_frame == nominal.tool_frame
    np.testing.assert_array_equal(copy.reduction_ratio, nominal.reduction_ratio)


def test_pseudo_inertia_of_a_physical_body_is_positive(models):
    true, _, _ = models
    theta = full_parameters(true)
    for b in range(6):
        assert pseudo_inertia_eigenvalues(theta[10 * b:10 * b + 10]).min() > 0.0
    bad = theta[:10].copy()
    bad[0] = -1.0
    assert pseudo_inertia_eigenvalues(bad).min() < 0.0
