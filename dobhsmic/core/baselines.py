"""Baseline force controllers (:class:`dobhsmic.core.force_controller.ForceController`).

:class:`ImpedanceController` is the paper's "ordinary impedance controller" (Table 6): the
hybrid impedance model of eq. 15 / eq. 16,

    M_d e_I_ddot + C_d e_I_dot + K_d e = -e_f,   e_f = (I - S) F_d - F_hat,

implemented as an admittance (position-based impedance control): the model is integrated
(semi-implicit Euler) on the controller's own commanded offset ``o`` relative to the reference
and its velocity ``w``, i.e. ``e = S o`` and ``e_I_dot = w`` (plus ``xdot_d - v_ff`` in the
paper-literal mode). Only the force enters from measurements, which keeps the noisy measured
velocity out of the loop. Along a force-controlled axis this is eq. 14,
``M_d x'' + C_d x' = F_hat - F_d`` (on-robot signs; the tool moves into the workpiece while
|F| is too small): steady state ``F_hat = F_d`` against a stiff environment, and in free
space a first-order velocity response with time constant ``M_d / C_d`` towards
``(F_hat - F_d) / C_d``. Along impedance axes the steady state is ``K_d e = F_hat``.

:class:`ProportionalForceController` commands an adjustment velocity ``kp (F_hat - F_d)`` per
axis (zero where ``kp = 0``); it records the planning trajectory of experiment 4 with the F/T
sensor as input.

Both use the gain set's translation unit, the start-up phases and adjustment limits of
:class:`dobhsmic.core.config.StartupConfig` exactly as HSMIC does.

:class:`NoController` is controller type ``none`` (experiment 1): no adjustment at all.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from dobhsmic.core.config import ControllerConfig
from dobhsmic.core.force_controller import (
    CartesianModel,
    CartesianState,
    ControllerStep,
    ReferenceLike,
    check_wrench,
    with_desired_wrench,
)

Array = NDArray[np.float64]


class ImpedanceController:
    """Hybrid impedance admittance of eqs. 13-16 (see the module docstring).

    Args:
        config: Controller configuration (its gain set's ``impedance`` gains are used).
    """

    def __init__(self, config: ControllerConfig) -> None:
        self.config = config
        g = config.gain_set.impedance_gains
        self._u = config.gain_set.unit_scale()
        self._S = np.array(g.selection)
        self._m_d = np.array(g.m_d)
        self._c_d = np.array(g.c_d)
        self._k_d = np.array(g.k_d)
        self._ff = np.ones(6) if config.force_dims_feedforward else self._S
        self._fd_eff = (1.0 - self._S) * np.array(config.desired_wrench_tool0)
        self._limit = config.startup.speed_limit_si() * self._u
        self._dt = config.dt_s
        self.offset = np.zeros(6)
        self.w = np.zeros(6)

    def reset(self) -> None:
        """Zero the admittance states (offset and its velocity)."""
        self.offset = np.zeros(6)
        self.w = np.zeros(6)

    def set_desired_wrench(self, wrench_tool0: ArrayLike) -> None:
        """Change F_d from the next cycle on; the admittance states are kept.

        Args:
            wrench_tool0: Desired wrench ON the robot in tool0 (6,), N and N m.
        """
        self.config = with_desired_wrench(self.config, wrench_tool0)
        self._fd_eff = (1.0 - self._S) * np.array(self.config.desired_wrench_tool0)

    def update(self, t_s: float, measured: CartesianState, reference: ReferenceLike,
               wrench_tool0: Array, dyn: CartesianModel) -> ControllerStep:
        """One cycle of the admittance.

        Args:
            t_s: Time since motion start.
            measured: Measured tool0 state (unused: the model runs on its own states).
            reference: Desired tool0 pose, twist and acceleration.
            wrench_tool0: External wrench ON the robot in tool0 (N, N m).
            dyn: Cartesian dynamics (unused).

        Returns:
            X_A in SI (tool0) and diagnostics (s and z are zero).
        """
        f_hat = check_wrench(wrench_tool0)
        e_f = self._fd_eff - f_hat
        phase, ramp = self.config.startup.phase(t_s)
        if phase == 'waiting':
            self.reset()
            return ControllerStep(np.zeros(6), e_f, np.zeros(6), np.zeros(6), phase)
        xd_ref = self._u * reference.twist_tool0
        bias = xd_ref - self._ff * xd_ref      # e_I_dot = w + xdot_d - v_ff
        e = self._S * self.offset
        acc = (-e_f - self._c_d * (self.w + bias) - self._k_d * e) / self._m_d
        limit = ramp * self._limit
        w_new = np.clip(self.w + self._dt * acc, -limit, limit)
        self.w = w_new
        self.offset = self.offset + self._dt * w_new
        delta = w_new * self._dt / self._u
        return ControllerStep(delta, e_f, np.zeros(6), np.zeros(6), phase)


class ProportionalForceController:
    """Adjustment velocity ``kp (F_hat - F_d)`` per axis (see the module docstring).

    Args:
        config: Controller configuration (its gain set's ``proportional`` gains are used).
    """

    def __init__(self, config: ControllerConfig) -> None:
        self.config = config
        self._u = config.gain_set.unit_scale()
        self._kp = np.array(config.gain_set.proportional.kp)
        self._fd = np.array(config.desired_wrench_tool0)
        self._limit = config.startup.speed_limit_si() * self._u
        self._dt = config.dt_s

    def reset(self) -> None:
        """Stateless: nothing to reset."""

    def set_desired_wrench(self, wrench_tool0: ArrayLike) -> None:
        """Change F_d from the next cycle on.

        Args:
            wrench_tool0: Desired wrench ON the robot in tool0 (6,), N and N m.
        """
        self.config = with_desired_wrench(self.config, wrench_tool0)
        self._fd = np.array(self.config.desired_wrench_tool0)

    def update(self, t_s: float, measured: CartesianState, reference: ReferenceLike,
               wrench_tool0: Array, dyn: CartesianModel) -> ControllerStep:
        """One cycle.

        Args:
            t_s: Time since motion start.
            measured: Measured tool0 state (unused).
            reference: Desired tool0 state (unused).
            wrench_tool0: External wrench ON the robot in tool0 (N, N m).
            dyn: Cartesian dynamics (unused).

        Returns:
            X_A in SI (tool0); ``force_error_n = F_d - F_hat`` on axes with kp > 0.
        """
        f_hat = check_wrench(wrench_tool0)
        active = self._kp > 0.0
        e_f = np.where(active, self._fd - f_hat, 0.0)
        phase, ramp = self.config.startup.phase(t_s)
        if phase == 'waiting':
            return ControllerStep(np.zeros(6), e_f, np.zeros(6), np.zeros(6), phase)
        limit = ramp * self._limit
        w = np.clip(-self._kp * e_f, -limit, limit)
        return ControllerStep(w * self._dt / self._u, e_f, np.zeros(6), np.zeros(6), phase)


class NoController:
    """Controller type ``none`` (experiment 1): never adjusts the planned trajectory.

    Args:
        config: Controller configuration (kept for the pipeline; not used).
    """

    def __init__(self, config: ControllerConfig) -> None:
        self.config = config

    def reset(self) -> None:
        """Nothing to reset."""

    def set_desired_wrench(self, wrench_tool0: ArrayLike) -> None:
        """Record the new F_d (it is not used)."""
        self.config = with_desired_wrench(self.config, wrench_tool0)

    def update(self, t_s: float, measured: CartesianState, reference: ReferenceLike,
               wrench_tool0: Array, dyn: CartesianModel) -> ControllerStep:
        """Return a zero adjustment (phase ``'waiting'``)."""
        zero = np.zeros(6)
        return ControllerStep(zero, zero, zero, zero, 'waiting')
