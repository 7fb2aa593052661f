"""The general wrench transform and the paper's eq. 12."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
from numpy.testing import assert_allclose
import pinocchio as pin
import pytest

from dobhsmic.core.dynamics import RobotDynamics
from dobhsmic.core.errors import InputError, ModelError
from dobhsmic.core.wrench import (
    check_eq12_geometry,
    eq12_matrix,
    eq12_transform,
    tool0_T_ft_sensor,
    transform_wrench,
    wrench_transform_matrix,
)

ROOT = Path(__file__).resolve().parents[1]


def paper_eq12(theta: float, d: float) -> np.ndarray:
    """Eq. 12 exactly as printed in the paper (theta', D')."""
    c, s = math.cos(theta), math.sin(theta)
    return np.array([
        [c, s, 0, 0, 0, 0],
        [-s, c, 0, 0, 0, 0],
        [0, 0, 1, 0, 0, 0],
        [-d * s, d * c, 0, c, s, 0],
        [-d * c, -d * s, 0, -s, c, 0],
        [0, 0, 0, 0, 0, 1],
    ], dtype=float)


def random_pose(rng: np.random.Generator) -> np.ndarray:
    return np.asarray(pin.SE3(pin.exp3(rng.normal(size=3)), rng.normal(size=3)).homogeneous)


def test_eq12_reproduces_paper_matrix_entry_by_entry() -> None:
    ours = eq12_matrix(2 * math.pi / 3, 0.126)
    expected = paper_eq12(2 * math.pi / 3, 0.126)
    for i in range(6):
        for j in range(6):
            assert ours[i, j] == pytest.approx(expected[i, j], abs=1e-12), (i, j)
    # The numbers for theta' = 120 deg, D' = 0.126 m.
    c, s, d = -0.5, math.sqrt(3) / 2, 0.126
    assert_allclose(ours[3, :3], [-d * s, d * c, 0], atol=1e-12)
    assert_allclose(ours[4, :3], [-d * c, -d * s, 0], atol=1e-12)
    assert_allclose(ours[0, :2], [-0.5, 0.8660254037844386], atol=1e-12)
    assert_allclose(eq12_matrix(), expected, atol=1e-12)
    # Other angles and distances too: the construction is general, not a hard-coded table.
    for theta, dist in ((0.3, 0.05), (-1.0, 0.2)):
        assert_allclose(eq12_matrix(theta, dist), paper_eq12(theta, dist), atol=1e-12)


def test_transform_of_pure_force_and_pure_moment() -> None:
    # b is 0.2 m along x from a, same axes: a force fz at b gives a moment about a's origin.
    T = np.eye(4)
    T[0, 3] = 0.2
    w = transform_wrench([0, 0, 10.0, 0, 0, 0], T)
    assert_allclose(w, [0, 0, 10.0, 0, -2.0, 0], atol=1e-12)   # p x f = (0.2,0,0)x(0,0,10)
    w = transform_wrench([0, 0, 0, 1.0, 0, 0], T)
    assert_allclose(w, [0, 0, 0, 1.0, 0, 0], atol=1e-12)


def test_composition_inverse_and_power_invariance() -> None:
    rng = np.random.default_rng(0)
    for _ in range(10):
        T_ab, T_bc = random_pose(rng), random_pose(rng)
        assert_allclose(wrench_transform_matrix(T_ab @ T_bc),
                        wrench_transform_matrix(T_ab) @ wrench_transform_matrix(T_bc),
                        atol=1e-12)
        assert_allclose(wrench_transform_matrix(np.linalg.inv(T_ab)),
                        np.linalg.inv(wrench_transform_matrix(T_ab)), atol=1e-10)
        # The power of a wrench on a twist does not depend on the frame.
        twist_b = rng.normal(size=6)
        twist_a = pin.SE3(T_ab).action @ twist_b
        wrench_b = rng.normal(size=6)
        assert transform_wrench(wrench_b, T_ab) @ twist_a == pytest.approx(
            wrench_b @ twist_b, rel=1e-10)


def test_urdf_sensor_geometry_is_eq12() -> None:
    dyn = RobotDynamics.from_urdf(ROOT / 'description' / 'rb03a1_like.urdf')
    T = tool0_T_ft_sensor(dyn)
    check_eq12_geometry(T)
    assert_allclose(T, eq12_transform(), atol=1e-12)
    q = np.array([0.3, 0.5, -0.4, 1.0, 0.7, -2.0])
    assert_allclose(tool0_T_ft_sensor(dyn, q), T, atol=1e-12)
    assert_allclose(wrench_transform_matrix(T), eq12_matrix(), atol=1e-12)
    wrong = T.copy()
    wrong[2, 3] += 0.01
    with pytest.raises(ModelError, match='eq. 12'):
        check_eq12_geometry(wrong)
    with pytest.raises(ModelError):
        check_eq12_geometry(eq12_transform(theta_rad=-2 * math.pi / 3))


def test_invalid_transform_rejected() -> None:
    with pytest.raises(InputError, match='homogeneous'):
        wrench_transform_matrix(np.diag([1.0, 1.0, 2.0, 1.0]))
    with pytest.raises(InputError, match='shape'):
        wrench_transform_matrix(np.eye(3))
    with pytest.raises(InputError, match='finite'):
        wrench_transform_matrix(np.full((4, 4), np.nan))
    with pytest.raises(InputError):
        transform_wrench([1.0, 2.0], np.eye(4))
