"""dobhsmic.core.timed_path: stamped poses as a trajectory (finite-difference properties)."""

import numpy as np
import pinocchio as pin
import pytest

from dobhsmic.core.errors import InputError
from dobhsmic.core.timed_path import TimedPath


def _pose(x: float, y: float, z: float, yaw: float = 0.0) -> np.ndarray:
    pose = np.eye(4)
    pose[:3, :3] = pin.rpy.rpyToMatrix(np.pi, 0.0, yaw)
    pose[:3, 3] = (x, y, z)
    return pose


def _path(interpolation: str) -> TimedPath:
    times = [10.0, 10.5, 11.5, 12.0, 13.0]          # absolute stamps, uneven steps
    poses = [_pose(0.30, 0.0, 0.25), _pose(0.31, 0.002, 0.25, 0.02),
             _pose(0.33, 0.0, 0.249, 0.05), _pose(0.34, -0.003, 0.249, 0.04),
             _pose(0.36, 0.0, 0.25, 0.0)]
    return TimedPath(times, poses, interpolation=interpolation)


@pytest.mark.parametrize('interpolation', ['cubic', 'linear'])
def test_poses_are_hit_at_their_stamps_and_ends_are_at_rest(interpolation: str) -> None:
    path = _path(interpolation)
    assert path.duration_s == pytest.approx(3.0)
    for t, pose in zip(path.times_s, path.poses):
        np.testing.assert_allclose(path.sample(float(t)).pose, pose, atol=1e-12)
    for t in (-1.0, 0.0, 3.0, 5.0):
        ref = path.sample(t)
        np.testing.assert_array_equal(ref.twist_tool0, np.zeros(6))


@pytest.mark.parametrize('interpolation', ['cubic', 'linear'])
def test_twist_and_accel_are_the_derivatives_of_the_pose(interpolation: str) -> None:
    """twist_tool0 = [R^T p_dot, omega_body] and accel = d/dt twist, by central differences."""
    path = _path(interpolation)
    h = 1e-6
    for t in (0.2, 0.7, 1.3, 2.2, 2.6):
        ref, before, after = path.sample(t), path.sample(t - h), path.sample(t + h)
        r = ref.pose[:3, :3]
        p_dot = (after.pose[:3, 3] - before.pose[:3, 3]) / (2 * h)
        omega = pin.log3(before.pose[:3, :3].T @ after.pose[:3, :3]) / (2 * h)
        np.testing.assert_allclose(ref.twist_tool0[:3], r.T @ p_dot, atol=1e-7)
        np.testing.assert_allclose(ref.twist_tool0[3:], omega, atol=1e-7)
        accel = (after.twist_tool0 - before.twist_tool0) / (2 * h)
        np.testing.assert_allclose(ref.accel_tool0, accel, atol=1e-5)


def test_cubic_velocity_is_continuous_at_the_stamps() -> None:
    path = _path('cubic')
    for t in path.times_s[1:-1]:
        left = path.sample(float(t) - 1e-9).twist_tool0[:3]
        right = path.sample(float(t) + 1e-9).twist_tool0[:3]
        np.testing.assert_allclose(left, right, atol=1e-6)


def test_stream_extends_and_rejects_stale_stamps() -> None:
    path = TimedPath([5.0], [_pose(0.3, 0.0, 0.25)], interpolation='linear')
    path.extend(5.5, _pose(0.305, 0.0, 0.25))
    path.extend(6.0, _pose(0.31, 0.0, 0.25))
    ref = path.sample(0.25)
    np.testing.assert_allclose(ref.pose[:3, 3], [0.3025, 0.0, 0.25], atol=1e-12)
    np.testing.assert_allclose(ref.pose[:3, :3] @ ref.twist_tool0[:3], [0.01, 0, 0], atol=1e-12)
    with pytest.raises(InputError, match='after the last setpoint'):
        path.extend(6.0, _pose(0.32, 0.0, 0.25))
    with pytest.raises(InputError, match='strictly increasing'):
        TimedPath([0.0, 0.0], [_pose(0.3, 0, 0.2), _pose(0.31, 0, 0.2)])
