"""One general wrench transform between frames, and the paper's eq. 12 built from it.

A wrench ``[f; m]`` about the origin of frame b, in b's axes, is the same physical load as
``[f_a; m_a]`` about a's origin in a's axes, with ``T_a_b = (R, p)`` (frame b in frame a):

    f_a = R f_b
    m_a = R m_b + p x (R f_b)

i.e. the 6x6 matrix ``[[R, 0], [skew(p) R, R]]`` (the transpose of the adjoint of
``T_b_a``). Eq. 12 (sensor -> end frame) is this matrix for ``T_end_sensor`` with
``R = Rz(-theta')`` and ``p = (0, 0, -D')``: the sensor sits D' behind the end-frame origin on
the common Z axis and its X axis is turned by theta' = 120 degrees from the end frame's X.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike, NDArray

from dobhsmic.core.errors import InputError, ModelError, as_matrix, as_vector

if TYPE_CHECKING:
    from dobhsmic.core.dynamics import RobotDynamics

Array = NDArray[np.float64]

EQ12_THETA_RAD = 2.0 * math.pi / 3.0
EQ12_DISTANCE_M = 0.126


def skew(v: ArrayLike) -> Array:
    """Cross-product matrix: ``skew(a) @ b == cross(a, b)``."""
    x, y, z = (float(c) for c in np.asarray(v, dtype=np.float64).reshape(3))
    return np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])


def _check_pose(name: str, T: ArrayLike) -> Array:
    pose = as_matrix(name, T, (4, 4), error=InputError)
    rot = pose[:3, :3]
    if (not np.allclose(rot.T @ rot, np.eye(3), atol=1e-9)
            or not np.allclose(pose[3], [0.0, 0.0, 0.0, 1.0])
            or np.linalg.det(rot) < 0.0):
        raise InputError(f'{name}: expected a homogeneous transform with a rotation block, '
                         f'got {pose.tolist()}')
    return pose


def wrench_transform_matrix(T_a_b: ArrayLike) -> Array:
    """6x6 map from a wrench about b's origin in b's axes to one about a's origin in a's axes.

    Args:
        T_a_b: Pose of frame b in frame a (4, 4).

    Returns:
        ``[[R, 0], [skew(p) R, R]]`` (6, 6).

    Raises:
        InputError: When ``T_a_b`` is not a homogeneous transform.
    """
    pose = _check_pose('T_a_b', T_a_b)
    rot = pose[:3, :3]
    out = np.zeros((6, 6))
    out[:3, :3] = rot
    out[3:, 3:] = rot
    out[3:, :3] = skew(pose[:3, 3]) @ rot
    return out


def transform_wrench(wrench_b: ArrayLike, T_a_b: ArrayLike) -> Array:
    """Express a wrench about b's origin in b's axes about a's origin in a's axes.

    Args:
        wrench_b: ``[fx, fy, fz, mx, my, mz]`` in frame b.
        T_a_b: Pose of frame b in frame a (4, 4).

    Returns:
        The wrench in frame a (6,).
    """
    w = as_vector('wrench_b', wrench_b, 6, error=InputError)
    return np.asarray(wrench_transform_matrix(T_a_b) @ w)


def rot_z(angle_rad: float) -> Array:
    """Rotation matrix about Z (3, 3)."""
    c, s = math.cos(angle_rad), math.sin(angle_rad)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def eq12_transform(theta_rad: float = EQ12_THETA_RAD,
                   distance_m: float = EQ12_DISTANCE_M) -> Array:
    """``T_end_sensor`` of the paper's Fig. 4: ``R = Rz(-theta)``, ``p = (0, 0, -D)`` (4, 4)."""
    pose = np.eye(4)
    pose[:3, :3] = rot_z(-theta_rad)
    pose[2, 3] = -distance_m
    return pose


def eq12_matrix(theta_rad: float = EQ12_THETA_RAD,
                distance_m: float = EQ12_DISTANCE_M) -> Array:
    """The paper's eq. 12 (sensor wrench -> end-frame wrench), from the general transform.

    Args:
        theta_rad: Angle theta' between the X axes (120 degrees in the paper).
        distance_m: Distance D' between the origins (0.126 m in the paper).

    Returns:
        The 6x6 matrix of eq. 12.
    """
    return wrench_transform_matrix(eq12_transform(theta_rad, distance_m))


def tool0_T_ft_sensor(dynamics: RobotDynamics, q: ArrayLike | None = None,
                      *, tool_frame: str = 'tool0', sensor_frame: str = 'ft_sensor') -> Array:
    """``T_tool0_ft_sensor = frame_pose(tool0)^-1 frame_pose(ft_sensor)`` from the model.

    Args:
        dynamics: A model holding both frames.
        q: Configuration (the result is the same for any q on a rigid tool; neutral if None).
        tool_frame: End frame name.
        sensor_frame: Sensor frame name.

    Returns:
        The pose of the sensor frame in the end frame (4, 4).
    """
    q_arr = np.zeros(dynamics.n) if q is None else as_vector('q', q, dynamics.n,
                                                             error=InputError)
    base_T_tool = dynamics.frame_pose(q_arr, tool_frame)
    base_T_sensor = dynamics.frame_pose(q_arr, sensor_frame)
    return np.asarray(np.linalg.inv(base_T_tool) @ base_T_sensor)


def check_eq12_geometry(T_tool0_sensor: ArrayLike, theta_rad: float = EQ12_THETA_RAD,
                        distance_m: float = EQ12_DISTANCE_M, atol: float = 1e-9) -> None:
    """Raise :class:`ModelError` unless ``T_tool0_sensor`` is eq. 12's geometry.

    Args:
        T_tool0_sensor: Pose of the sensor in the end frame (4, 4).
        theta_rad: Expected theta'.
        distance_m: Expected D'.
        atol: Absolute tolerance on every matrix entry.

    Raises:
        ModelError: When the transform differs from :func:`eq12_transform`.
    """
    pose = _check_pose('T_tool0_sensor', T_tool0_sensor)
    expected = eq12_transform(theta_rad, distance_m)
    if not np.allclose(pose, expected, atol=atol, rtol=0.0):
        raise ModelError(f'T_tool0_ft_sensor: expected {expected.round(6).tolist()} '
                         f'(eq. 12, theta={theta_rad}, D={distance_m}), got '
                         f'{pose.round(6).tolist()}')
