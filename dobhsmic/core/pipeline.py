"""The one place that turns a measurement into a joint command (ROS node and in-process runs).

Per cycle :meth:`ForceControlPipeline.step` (``t_s`` = time since motion start):

1. Inputs not finite (t, q, dq or wrench) -> hold the last command (flag
   ``nonfinite_input``); nothing is updated, nothing is extrapolated.
2. The eq. 6 terms once (``dynamics.cartesian(q, dq)``, the inverse by LU away from
   singularities), the measured tool0 state ``(pose, J_local dq)`` and the reference
   ``trajectory.sample(t_s)``.
3. Force limit: ``|F_hat_z| > safety.force_limit_n`` latches ``backoff`` (until
   :meth:`reset`): the controller is no longer run and the commanded offset retracts along
   -Z of tool0 at ``safety.backoff_speed_m_s``.
4. Otherwise the controller's ``X_A`` (tool0, SI) is accumulated into the commanded offset
   and ``T_cmd = T_d (+) offset`` (:func:`dobhsmic.core.hsmic.apply_offset_tool0`: position
   offset in the desired tool0 axes, rotation ``R_d exp3(offset_rot)``).
5. IK warm-started from the last command. Not converged -> hold the last command (flag
   ``ik_failed``) and drop this cycle's offset increment.
6. Joint limits (``[lower + margin, upper - margin]``, flag ``limit_clamped``) and joint
   speed limits ``|q_cmd - q_prev_cmd| <= scale * v_max * dT`` (paper Table 1 via
   ``dynamics.velocity_limit_rad_s``, flag ``speed_clamped``).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from dobhsmic.core.baselines import ImpedanceController, ProportionalForceController
from dobhsmic.core.config import ControllerConfig
from dobhsmic.core.dynamics import RobotDynamics
from dobhsmic.core.errors import InputError
from dobhsmic.core.hsmic import (
    CartesianModel,
    CartesianState,
    ControllerStep,
    ForceController,
    HsmicController,
    ReferenceLike,
    apply_offset_tool0,
    with_desired_wrench,
)
from dobhsmic.core.ik import IKSolver, IKStatus
from dobhsmic.core.trajectory import CartesianReference, Trajectory

Array = NDArray[np.float64]
FLAGS: tuple[str, ...] = ('nonfinite_input', 'ik_failed', 'limit_clamped', 'speed_clamped',
                          'backoff')
_STATUS_TEXT: dict[IKStatus, str] = {s: str(s.value) for s in IKStatus}
_NO_FLAGS: frozenset[str] = frozenset()


def _within(values: list[float], lower: list[float], upper: list[float]) -> bool:
    """True when ``lower[i] <= values[i] <= upper[i]`` for every i (False on NaN)."""
    for v, lo, hi in zip(values, lower, upper):
        if not lo <= v <= hi:
            return False
    return True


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


def make_controller(config: ControllerConfig) -> ForceController:
    """Build the controller that ``config.type`` names.

    Args:
        config: Controller configuration.

    Returns:
        :class:`HsmicController`, :class:`ImpedanceController`,
        :class:`ProportionalForceController` or :class:`NoController` (type ``none``).
    """
    if config.type == 'none':
        return NoController(config)
    if config.type == 'hsmic':
        return HsmicController(config)
    if config.type == 'impedance':
        return ImpedanceController(config)
    return ProportionalForceController(config)


class PipelineOutput(NamedTuple):
    """Result of one pipeline cycle.

    Attributes:
        q_command: Joint position command (n,), rad.
        pose_command: Commanded ``base_T_tool0`` (4, 4) (the IK target).
        controller_step: The controller's output, None when it did not run.
        ik_status: IK status value (``'converged'``, ...), ``'skipped'`` when not solved.
        flags: Subset of :data:`FLAGS` raised this cycle.
        offset_tool0: Accumulated commanded offset (6,), SI, desired tool0 axes.
        reference: The sampled reference (None when inputs were not finite).
    """

    q_command: Array
    pose_command: Array
    controller_step: ControllerStep | None
    ik_status: str
    flags: frozenset[str]
    offset_tool0: Array
    reference: CartesianReference | None


class ForceControlPipeline:
    """Reference + controller + IK + safety clamps (module docstring).

    Args:
        dynamics: :class:`dobhsmic.core.dynamics.RobotDynamics` (nominal model).
        ik_solver: :class:`dobhsmic.core.ik.IKSolver` on the same model.
        controller: A :class:`dobhsmic.core.hsmic.ForceController`.
        trajectory: Reference trajectory (time since motion start).
        config: Controller configuration (``dt_s``, ``safety``).
    """

    def __init__(self, dynamics: RobotDynamics, ik_solver: IKSolver, controller: ForceController,
                 trajectory: Trajectory, config: ControllerConfig) -> None:
        self.dynamics = dynamics
        self.ik = ik_solver
        self.controller = controller
        self.trajectory = trajectory
        self.config = config
        safety = config.safety
        margin = safety.joint_limit_margin_rad
        self._lower = np.asarray(dynamics.lower_rad, dtype=float) + margin
        self._upper = np.asarray(dynamics.upper_rad, dtype=float) - margin
        vmax = np.asarray(dynamics.velocity_limit_rad_s, dtype=float)
        self._max_step = safety.joint_speed_scale * vmax * config.dt_s
        self._neg_max_step = -self._max_step
        self._lower_list: list[float] = self._lower.tolist()
        self._upper_list: list[float] = self._upper.tolist()
        self._max_step_list: list[float] = self._max_step.tolist()
        self._neg_max_step_list: list[float] = self._neg_max_step.tolist()
        self._dt = config.dt_s
        self._force_limit = safety.force_limit_n
        self._backoff_step = safety.backoff_speed_m_s * config.dt_s
        self.last_q_command: Array | None = None
        self.last_pose_command: Array | None = None
        self.offset_tool0 = np.zeros(6)
        self.backoff = False

    def reset(self, q_initial: ArrayLike | None = None) -> None:
        """Clear the offset, the backoff latch and the controller; set the held command.

        Args:
            q_initial: Joint positions to hold until the first valid step (None: the first
                measured q is used).

        Raises:
            InputError: When ``q_initial`` is not 6 finite numbers.
        """
        self.offset_tool0 = np.zeros(6)
        self.backoff = False
        self.controller.reset()
        self.last_pose_command = None
        if q_initial is None:
            self.last_q_command = None
            return
        q = np.array(q_initial, dtype=float)
        n = self.dynamics.n
        if q.shape != (n,) or not np.all(np.isfinite(q)):
            raise InputError(f'q_initial: expected {n} finite numbers, got {q.tolist()}')
        self.last_q_command = q

    def set_desired_wrench(self, wrench_tool0: ArrayLike) -> None:
        """Change F_d of the running controller from the next cycle on (states kept).

        Args:
            wrench_tool0: Desired wrench ON the robot in tool0 (6,), N and N m.

        Raises:
            ConfigError: When the wrench is not 6 finite numbers.
        """
        self.controller.set_desired_wrench(wrench_tool0)
        self.config = self.controller.config

    def _hold(self, flags: set[str], step: ControllerStep | None,
              reference: CartesianReference | None, ik_status: str) -> PipelineOutput:
        q_cmd = self.last_q_command
        if q_cmd is None:
            raise InputError('q: expected a finite first measurement to hold, got none')
        pose = self.last_pose_command
        if pose is None:
            pose = self.dynamics.frame_pose(q_cmd)
            self.last_pose_command = pose
        return PipelineOutput(q_cmd.copy(), pose.copy(), step, ik_status, frozenset(flags),
                              self.offset_tool0.copy(), reference)

    def step(self, t_s: float, q: ArrayLike, dq: ArrayLike,
             wrench_tool0: ArrayLike) -> PipelineOutput:
        """One control cycle.

        Args:
            t_s: Time since motion start (trajectory and start-up phases use it).
            q: Measured joint positions (n,), rad.
            dq: Measured joint velocities (n,), rad/s.
            wrench_tool0: External wrench estimate ON the robot in tool0 (6,), N and N m.

        Returns:
            The joint command and diagnostics.

        Raises:
            InputError: Wrong sizes, or non-finite inputs before any command exists.
        """
        q_arr = np.asarray(q, dtype=float)
        dq_arr = np.asarray(dq, dtype=float)
        w_arr = np.asarray(wrench_tool0, dtype=float)
        n = self.dynamics.n
        if q_arr.shape != (n,) or dq_arr.shape != (n,) or w_arr.shape != (6,):
            raise InputError(f'q, dq, wrench_tool0: expected shapes ({n},), ({n},), (6,), got '
                             f'{q_arr.shape}, '
                             f'{dq_arr.shape}, {w_arr.shape}')
        # One cheap test for NaN/Inf anywhere (a sum of squares is finite iff all terms are;
        # absurd magnitudes above ~1e150 count as non-finite too).
        finite = math.isfinite(float(t_s) + float(q_arr.dot(q_arr)) + float(dq_arr.dot(dq_arr))
                               + float(w_arr.dot(w_arr)))
        if self.last_q_command is None:
            if not bool(np.isfinite(q_arr).all()):
                raise InputError(f'q: expected a finite first measurement, got '
                                 f'{q_arr.tolist()}')
            self.last_q_command = q_arr.copy()
        if not finite:
            return self._hold({'nonfinite_input'}, None, None, 'skipped')
        flags: set[str] = set()
        dyn = self.dynamics.cartesian(q_arr, dq_arr, validate=False)
        reference = self.trajectory.sample(float(t_s))
        step: ControllerStep | None = None
        if not self.backoff and abs(float(w_arr[2])) > self._force_limit:
            self.backoff = True
        if self.backoff:
            flags.add('backoff')
            offset = self.offset_tool0.copy()
            offset[2] -= self._backoff_step
        else:
            measured = CartesianState(dyn.pose, dyn.J.dot(dq_arr))
            step = self.controller.update(float(t_s), measured, reference, w_arr, dyn)
            offset = self.offset_tool0 + step.delta_tool0
        pose_cmd = apply_offset_tool0(reference.pose, offset)
        last = self.last_q_command
        result = self.ik.solve(pose_cmd, last)
        status = _STATUS_TEXT[result.status]
        if not result.converged:
            flags.add('ik_failed')
            return self._hold(flags, step, reference, status)
        self.offset_tool0 = offset
        q_cmd = np.asarray(result.q, dtype=float)
        # Step 6. Common case: nothing binds, checked on Python floats (same results as the
        # array clamps below, which run only when a limit binds or a value is NaN).
        if _within(q_cmd.tolist(), self._lower_list, self._upper_list):
            clipped = q_cmd
        else:
            clipped = np.minimum(np.maximum(q_cmd, self._lower), self._upper)
            if (clipped != q_cmd).any():
                flags.add('limit_clamped')
        dq_cmd = clipped - last
        if _within(dq_cmd.tolist(), self._neg_max_step_list, self._max_step_list):
            limited = dq_cmd
        else:
            limited = np.minimum(np.maximum(dq_cmd, self._neg_max_step), self._max_step)
            if (limited != dq_cmd).any():
                flags.add('speed_clamped')
        q_out = last + limited
        self.last_q_command = q_out
        self.last_pose_command = pose_cmd
        return PipelineOutput(q_out.copy(), pose_cmd, step, status,
                              frozenset(flags) if flags else _NO_FLAGS, offset.copy(),
                              reference)
