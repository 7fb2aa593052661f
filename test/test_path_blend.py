"""dobhsmic.core.path_blend: a take-over starts at the old reference and ends on the new one."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from dobhsmic.core.path_blend import ReferenceBlend
from dobhsmic.core.timed_path import TimedPath
from dobhsmic.core.trajectory import CartesianReference, LinearSegment

DOWN = np.diag([1.0, -1.0, -1.0])


def _pose(x: float, y: float = 0.0, z: float = 0.25, yaw: float = 0.0) -> np.ndarray:
    pose = np.eye(4)
    pose[:3, :3] = np.asarray(pin.exp3(np.array([0.0, 0.0, yaw]))) @ DOWN
    pose[:3, 3] = (x, y, z)
    return pose


OLD = LinearSegment(_pose(0.30), _pose(0.35), speed_m_s=0.01, blend_s=0.5)
# The new path: 2 mm to the side, 1 mm lower, turned 0.02 rad, moving along y and turning.
NEW = TimedPath([0.0, 1.0, 2.0, 3.0], [_pose(0.31, 0.002, 0.249, 0.02),
                                       _pose(0.31, 0.012, 0.249, 0.03),
                                       _pose(0.31, 0.022, 0.249, 0.04),
                                       _pose(0.31, 0.032, 0.249, 0.05)])
TAU_B = 1.0     # take-over in the old path's cruise
T = 0.5


def _blended(tau: float, blend: ReferenceBlend) -> CartesianReference:
    return blend.apply(NEW.sample(tau - TAU_B), tau)


@pytest.fixture(scope='module')
def blend() -> ReferenceBlend:
    return ReferenceBlend.between(OLD.sample(TAU_B), NEW.sample(0.0), TAU_B, T)


def test_it_starts_at_the_old_pose_and_velocity(blend: ReferenceBlend) -> None:
    ref, old = _blended(TAU_B, blend), OLD.sample(TAU_B)
    np.testing.assert_allclose(ref.pose, old.pose, atol=1e-12)
    np.testing.assert_allclose(ref.twist_tool0, old.twist_tool0, atol=1e-12)


def test_it_ends_on_the_new_path(blend: ReferenceBlend) -> None:
    for tau in (TAU_B + T, TAU_B + T + 0.7):
        ref, new = _blended(tau, blend), NEW.sample(tau - TAU_B)
        np.testing.assert_array_equal(ref.pose, new.pose)
        np.testing.assert_array_equal(ref.twist_tool0, new.twist_tool0)
    # Just before the end the correction is tiny (cubic: zero value and slope at s = 1).
    near = _blended(TAU_B + T - 1e-4, blend)
    assert np.linalg.norm(near.pose[:3, 3] - NEW.sample(T - 1e-4).pose[:3, 3]) < 1e-9


@pytest.mark.parametrize('u', [0.05, 0.2, 0.37])
def test_twist_and_acceleration_are_the_derivatives_of_the_pose(blend: ReferenceBlend,
                                                                u: float) -> None:
    dt = 1e-5
    tau = TAU_B + u
    a, ref, b = (_blended(tau + k * dt, blend) for k in (-1, 0, 1))
    rot = ref.pose[:3, :3]
    v_fd = rot.T @ (b.pose[:3, 3] - a.pose[:3, 3]) / (2 * dt)
    w_fd = np.asarray(pin.log3(a.pose[:3, :3].T @ b.pose[:3, :3])) / (2 * dt)
    np.testing.assert_allclose(ref.twist_tool0[:3], v_fd, atol=1e-8)
    np.testing.assert_allclose(ref.twist_tool0[3:], w_fd, atol=1e-7)
    acc_fd = (b.twist_tool0 - a.twist_tool0) / (2 * dt)
    np.testing.assert_allclose(ref.accel_tool0[:3], acc_fd[:3], atol=1e-6)
    # Angular acceleration: first order in the rotation correction (<= 0.02 rad here).
    np.testing.assert_allclose(ref.accel_tool0[3:], acc_fd[3:], atol=2e-3)


def test_blend_length_is_checked() -> None:
    from dobhsmic.core.errors import DobhsmicError

    with pytest.raises(DobhsmicError, match='blend_s'):
        ReferenceBlend.between(OLD.sample(0.0), NEW.sample(0.0), 0.0, 0.0)
