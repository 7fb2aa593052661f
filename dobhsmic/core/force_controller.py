"""The interface of the force controllers (HSMIC, the impedance baseline, proportional).

What every controller reads each cycle (:class:`CartesianState`, :class:`ReferenceLike`,
:class:`CartesianModel`), what it returns (:class:`ControllerStep`) and its protocol
(:class:`ForceController`); the tool0 pose error and offset the pipeline and the controllers
share (:func:`pose_error_tool0`, :func:`apply_offset_tool0`; frames and signs:
:mod:`dobhsmic.core.hsmic`), and the checks of a wrench input and a new desired wrench.
"""

from __future__ import annotations

import dataclasses
import math
from typing import NamedTuple, Protocol, runtime_checkable

import numpy as np
from numpy.typing import ArrayLike, NDArray
import pinocchio as pin

from dobhsmic.core.config import ControllerConfig
from dobhsmic.core.errors import InputError

Array = NDArray[np.float64]


class CartesianState(NamedTuple):
    """Measured tool0 state.

    Attributes:
        pose: ``base_T_tool0`` (4, 4), from forward kinematics of the measured q.
        twist_tool0: ``J_local dq`` (6,), [v (m/s), w (rad/s)] in tool0.
    """

    pose: Array
    twist_tool0: Array


class CartesianModel(Protocol):
    """What the controllers read from :class:`dobhsmic.core.dynamics.CartesianDynamics`."""

    @property
    def M_x(self) -> Array:
        """Cartesian inertia (6, 6), SI."""
        ...

    @property
    def C_x(self) -> Array:
        """Cartesian Coriolis matrix (6, 6), SI."""
        ...


class ReferenceLike(Protocol):
    """What the controllers read from :class:`dobhsmic.core.trajectory.CartesianReference`."""

    @property
    def pose(self) -> Array:
        """Desired ``base_T_tool0`` (4, 4)."""
        ...

    @property
    def twist_tool0(self) -> Array:
        """Desired twist (6,) in tool0."""
        ...

    @property
    def accel_tool0(self) -> Array:
        """Time derivative of the desired twist (6,)."""
        ...


class ControllerStep(NamedTuple):
    """Result of one controller update.

    Attributes:
        delta_tool0: X_A of this cycle (6,), SI (m, rad), tool0 frame.
        force_error_n: Generalised force error ``e_f = (I - S) F_d - F_hat`` (6,), N and N m
            (for fz: desired minus estimated).
        s: Sliding variable (6,), controller units (zero for non-sliding controllers).
        z: Compensator state (6,), controller units (zero for non-sliding controllers).
        phase: ``'waiting'``, ``'ramp'`` or ``'active'``.
    """

    delta_tool0: Array
    force_error_n: Array
    s: Array
    z: Array
    phase: str


@runtime_checkable
class ForceController(Protocol):
    """One interface for HSMIC, the impedance baseline and the proportional controller."""

    config: ControllerConfig

    def reset(self) -> None:
        """Return every state to its start value (phase restarts from waiting)."""

    def set_desired_wrench(self, wrench_tool0: ArrayLike) -> None:
        """Change F_d from the next cycle on, keeping every state (no restart transient)."""

    def update(self, t_s: float, measured: CartesianState, reference: ReferenceLike,
               wrench_tool0: Array, dyn: CartesianModel) -> ControllerStep:
        """Compute this cycle's pose adjustment.

        Args:
            t_s: Time since motion start.
            measured: Measured tool0 pose and twist.
            reference: Desired tool0 pose, twist and acceleration.
            wrench_tool0: Estimated (or measured) external wrench ON the robot in tool0.
            dyn: Cartesian dynamics of this cycle (M_x, C_x in SI).

        Returns:
            The adjustment and diagnostics.
        """
        ...


def pose_error_tool0(pose_desired: Array, pose: Array) -> Array:
    """Pose error of ``pose`` relative to ``pose_desired`` in the desired tool0 axes (SI).

    Args:
        pose_desired: ``base_T_tool0_desired`` (4, 4).
        pose: ``base_T_tool0`` (4, 4).

    Returns:
        ``[R_d^T (p - p_d), log3(R_d^T R)]`` (6,), m and rad.
    """
    rdt = pose_desired[:3, :3].T
    out = np.empty(6)
    out[:3] = rdt.dot(pose[:3, 3] - pose_desired[:3, 3])
    out[3:] = pin.log3(rdt.dot(pose[:3, :3]))
    return out


def apply_offset_tool0(pose: Array, offset_tool0: Array) -> Array:
    """Inverse of :func:`pose_error_tool0`: ``pose (+) offset`` with the offset in tool0.

    Args:
        pose: ``base_T_tool0`` (4, 4) to displace.
        offset_tool0: ``[dp (m), rotation vector (rad)]`` in the axes of ``pose``.

    Returns:
        The displaced pose; ``pose_error_tool0(pose, result) == offset_tool0``.
    """
    out = np.empty((4, 4))
    r = pose[:3, :3]
    out[:3, 3] = pose[:3, 3] + r.dot(offset_tool0[:3])
    out[:3, :3] = r.dot(pin.exp3(np.ascontiguousarray(offset_tool0[3:])))
    out[3] = pose[3]
    return out


def check_wrench(wrench_tool0: Array) -> Array:
    """Return the wrench as a finite (6,) float array or raise :class:`InputError`.

    Finiteness is tested on the squared norm (cheap; a wrench above 1e150 counts as
    non-finite).
    """
    w = np.asarray(wrench_tool0, dtype=float)
    if w.shape != (6,) or not math.isfinite(float(w.dot(w))):
        raise InputError(f'wrench_tool0: expected 6 finite numbers, got {w.tolist()}')
    return w


def with_desired_wrench(config: ControllerConfig, wrench_tool0: ArrayLike) -> ControllerConfig:
    """``config`` with another F_d (validated like any configuration).

    Args:
        config: The controller configuration.
        wrench_tool0: The new desired wrench ON the robot in tool0 (6,), N and N m.

    Returns:
        The new configuration.

    Raises:
        ConfigError: When the wrench is not 6 finite numbers.
    """
    return dataclasses.replace(config, desired_wrench_tool0=tuple(
        np.asarray(wrench_tool0, dtype=float).reshape(-1).tolist()))
