"""The reference F/T sensor: raw reading in ``ft_sensor`` -> external wrench in ``tool0``.

The sensor sits between the flange and the flange shaft (paper Fig. 2). Its raw reading is
the wrench the shaft side exerts on the robot side, in the ``ft_sensor`` frame, with the
moment about the sensor origin (DESIGN.md section 4 sign convention: the wrench acting ON the
robot). It therefore contains the weight of the shaft (the payload beyond the measuring
plane) besides the contact wrench. :meth:`FtSensorAdapter.to_tool0`:

1. subtracts the payload's gravity wrench: force ``m g_sensor`` with
   ``g_sensor = base_R_sensor^T [0, 0, -g]``, moment ``c x (m g_sensor)`` with ``c`` the
   payload centre of mass in the sensor frame;
2. applies eq. 12 (:func:`dobhsmic.core.wrench.eq12_matrix`: rotation by theta' and moment
   transfer over D') to obtain the external wrench about the ``tool0`` origin in ``tool0``.

Static, with no contact, the result is zero; pressing the tool onto a workpiece gives
``fz < 0``. Used by the controller node (experiment 2), the bag analyser and the in-process
runner alike; the per-reading conversion is a compiled kernel (:mod:`dobhsmic.core.jit`).
"""

from __future__ import annotations

from dataclasses import dataclass, field
import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from dobhsmic.core.errors import (
    ConfigError,
    InputError,
    as_matrix,
    as_vector,
    check_vector,
    require,
)
from dobhsmic.core.jit import njit
from dobhsmic.core.wrench import EQ12_DISTANCE_M, EQ12_THETA_RAD, eq12_matrix

Array = NDArray[np.float64]
STANDARD_GRAVITY_M_S2 = 9.81  # as the MJCF and Pinocchio models
# Flange shaft of the shipped tool (config/robot/rb03a1_like.yaml): 0.15 kg, 0.126 m long,
# centre of mass halfway between the sensor origin and tool0 along the common Z axis.
DEFAULT_PAYLOAD_MASS_KG = 0.15
DEFAULT_PAYLOAD_COM_SENSOR_M = (0.0, 0.0, 0.063)


@dataclass(frozen=True)
class FtSensorAdapter:
    """Converts raw F/T readings into the external wrench in ``tool0``.

    Attributes:
        theta_rad: Angle theta' between the X axes of the sensor and end frames (eq. 12).
        distance_m: D', distance from the sensor origin to ``tool0`` along Z (eq. 12).
        payload_mass_kg: Mass beyond the measuring plane (the flange shaft), >= 0.
        payload_com_sensor_m: Its centre of mass in the ``ft_sensor`` frame.
        gravity_m_s2: Magnitude of gravity (acts along -Z of ``base_link``).
    """

    theta_rad: float = EQ12_THETA_RAD
    distance_m: float = EQ12_DISTANCE_M
    payload_mass_kg: float = DEFAULT_PAYLOAD_MASS_KG
    payload_com_sensor_m: tuple[float, float, float] = DEFAULT_PAYLOAD_COM_SENSOR_M
    gravity_m_s2: float = STANDARD_GRAVITY_M_S2
    _eq12: Array = field(init=False, repr=False, compare=False)
    _com: Array = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        for name in ('theta_rad', 'distance_m', 'payload_mass_kg', 'gravity_m_s2'):
            value = getattr(self, name)
            require(isinstance(value, (int, float)) and math.isfinite(value), ConfigError,
                    f'{name}: expected a finite number, got {value!r}')
            object.__setattr__(self, name, float(value))
        require(self.distance_m >= 0.0, ConfigError,
                f'distance_m: expected >= 0, got {self.distance_m}')
        require(self.payload_mass_kg >= 0.0, ConfigError,
                f'payload_mass_kg: expected >= 0, got {self.payload_mass_kg}')
        require(self.gravity_m_s2 >= 0.0, ConfigError,
                f'gravity_m_s2: expected >= 0, got {self.gravity_m_s2}')
        com = as_vector('payload_com_sensor_m', self.payload_com_sensor_m, 3)
        object.__setattr__(self, 'payload_com_sensor_m',
                           (float(com[0]), float(com[1]), float(com[2])))
        object.__setattr__(self, '_eq12', np.ascontiguousarray(
            eq12_matrix(theta_rad=self.theta_rad, distance_m=self.distance_m), dtype=float))
        object.__setattr__(self, '_com', np.array(self.payload_com_sensor_m, dtype=float))

    @property
    def eq12(self) -> Array:
        """The 6x6 eq. 12 matrix (sensor wrench -> end-frame wrench)."""
        return self._eq12.copy()

    def payload_wrench_sensor(self, base_R_sensor: ArrayLike) -> Array:
        """Return the payload's gravity wrench on the robot, in ``ft_sensor`` (moment about it).

        Args:
            base_R_sensor: 3x3 rotation of the sensor frame in ``base_link``.

        Returns:
            ``[fx, fy, fz, mx, my, mz]``.
        """
        rot = as_matrix('base_R_sensor', base_R_sensor, (3, 3), error=InputError)
        g_sensor = rot.T @ np.array([0.0, 0.0, -self.gravity_m_s2])
        force = self.payload_mass_kg * g_sensor
        moment = np.cross(np.asarray(self.payload_com_sensor_m), force)
        return np.concatenate([force, moment])

    def to_tool0(self, wrench_sensor_raw: ArrayLike, base_R_sensor: ArrayLike) -> Array:
        """Return the external wrench in ``tool0`` from one raw reading.

        One compiled kernel (:func:`ft_to_tool0_into`, the arithmetic of
        :meth:`payload_wrench_sensor` and eq. 12; it runs every control cycle).

        Args:
            wrench_sensor_raw: Raw ``[fx, fy, fz, mx, my, mz]`` in ``ft_sensor``.
            base_R_sensor: 3x3 rotation of the sensor frame in ``base_link`` (from FK).

        Returns:
            The external wrench on the robot about ``tool0``, in ``tool0`` axes.

        Raises:
            InputError: On a wrong size or non-finite values.
        """
        raw = check_vector('wrench_sensor_raw', wrench_sensor_raw, 6)
        rot = base_R_sensor
        if type(rot) is not np.ndarray or rot.shape != (3, 3) or rot.dtype != np.float64:
            rot = as_matrix('base_R_sensor', base_R_sensor, (3, 3), error=InputError)
        out = np.empty(6)
        ft_to_tool0_into(self._eq12, raw, rot, self.payload_mass_kg, self.gravity_m_s2,
                         self._com, out)
        return out

    def to_tool0_series(self, wrench_sensor_raw: ArrayLike, base_R_sensor: ArrayLike) -> Array:
        """Vectorised :meth:`to_tool0` over N samples.

        Args:
            wrench_sensor_raw: ``(N, 6)`` raw readings.
            base_R_sensor: ``(N, 3, 3)`` rotations.

        Returns:
            ``(N, 6)`` wrenches in ``tool0``.
        """
        raw = np.asarray(wrench_sensor_raw, dtype=float)
        rot = np.asarray(base_R_sensor, dtype=float)
        require(raw.ndim == 2 and raw.shape[1] == 6, InputError,
                f'wrench_sensor_raw: expected shape (N, 6), got {raw.shape}')
        require(rot.shape == (raw.shape[0], 3, 3), InputError,
                f'base_R_sensor: expected shape ({raw.shape[0]}, 3, 3), got {rot.shape}')
        g_sensor = np.einsum('nji,j->ni', rot, np.array([0.0, 0.0, -self.gravity_m_s2]))
        force = self.payload_mass_kg * g_sensor
        moment = np.cross(np.asarray(self.payload_com_sensor_m)[None, :], force)
        ext = raw - np.concatenate([force, moment], axis=1)
        out: Array = ext @ self._eq12.T
        return out


@njit('void(float64[:, ::1], float64[:], float64[:, :], float64, float64, float64[::1], '
      'float64[::1])')
def ft_to_tool0_into(eq12: Array, raw: Array, rot: Array, mass_kg: float, gravity_m_s2: float,
                     com_m: Array, out: Array) -> None:
    """``eq12 (raw - [m g_s, c x m g_s])`` with ``g_s = R^T [0, 0, -g]`` into ``out`` (6,).

    Args:
        eq12: The eq. 12 matrix (6, 6).
        raw: Raw reading (6,), ``ft_sensor`` frame.
        rot: ``base_R_sensor`` (3, 3).
        mass_kg: Payload mass.
        gravity_m_s2: Gravity magnitude.
        com_m: Payload centre of mass in the sensor frame (3,).
        out: Written: the wrench in ``tool0`` (6,).
    """
    g = -gravity_m_s2
    f0 = mass_kg * (rot[2, 0] * g)
    f1 = mass_kg * (rot[2, 1] * g)
    f2 = mass_kg * (rot[2, 2] * g)
    c0, c1, c2 = com_m[0], com_m[1], com_m[2]
    ext = (raw[0] - f0, raw[1] - f1, raw[2] - f2, raw[3] - (c1 * f2 - c2 * f1),
           raw[4] - (c2 * f0 - c0 * f2), raw[5] - (c0 * f1 - c1 * f0))
    for i in range(6):
        v = 0.0
        for j in range(6):
            v += eq12[i, j] * ext[j]
        out[i] = v

