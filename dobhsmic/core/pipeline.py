"""The one place that turns a measurement into a joint command (ROS node and in-process runs).

Per cycle :meth:`ForceControlPipeline.step` (``t_s`` = time since motion start, from the
joint-state stamps; ``dt_s`` = the stamp interval to the previous cycle):

1. Inputs not finite (t, q, dq or wrench) -> hold the last command (``nonfinite_input``).
2. The wrench estimate is judged every cycle (:class:`dobhsmic.core.force_guard.ForceMonitor`):
   ``|F_hat_z| > safety.force_limit_n`` latches the **back-off** (until :meth:`request_reset`):
   the controller no longer runs and the commanded offset retracts along the pressing
   direction at ``safety.backoff_speed_m_s`` for ``supervision.backoff_distance_m``, then
   holds. An implausible jump of the estimate, or a restarted wrench source still settling,
   **holds** (``estimate_jump`` / ``wrench_restart``).
3. **Holds** (the caller's reason: ``disabled``, ``joint_state_stale``, ``wrench_stale``,
   ``no_wrench``; or the above; or a stamp gap longer than ``reengage_after_s``, which the
   drive spent holding the last command): the last command is re-sent and the reference
   time does not advance (:class:`dobhsmic.core.reference_clock.ReferenceClock`).
4. **Resume**: after a short hold the loop continues in place; after one of at least
   ``supervision.reengage_after_s`` (or after a reset, an IK failure or a restarted wrench
   source) it **re-engages**: the command is re-anchored at the measured tool pose (the
   offset from the plan becomes the pose error of the measured pose, in the desired tool0
   axes; the plan itself is kept, so the impedance axes still see their true deflection and
   nothing drifts), the controller state is cleared, the reference time resumes with a rate
   ramp and the controller replays its start-up ramp in ``supervision.resume_ramp_s``: no
   catch-up motion, the force loop restarts from the measured state.
5. The eq. 6 terms once (``dynamics.cartesian``), the measured tool0 state, the
   reference ``trajectory.sample(tau)`` (twist scaled by the clock rate), the
   controller's ``X_A`` at the controller time ``theta`` accumulated into the offset, then the
   command bounds (:class:`dobhsmic.core.command_guard.CommandGuard`: lead over the MEASURED
   pose and rate, flags ``lead_limited`` / ``rate_limited``), ``T_cmd = T_d (+) offset``.
6. IK warm-started from the last command. Not converged -> hold the last command (mode
   ``ik_failed``), re-engage at the next cycle.
7. Joint limits (``[lower + margin, upper - margin]``, flag ``limit_clamped``) and joint
   speed limits ``|q_cmd - q_prev_cmd| <= scale * v_max * dT`` (flag ``speed_clamped``).

Every cycle's mode and reason go to :class:`dobhsmic.core.supervisor.Supervisor`; the output
carries its report (a transition, once, with the figures; or a throttled reminder of a
steady hold) for the caller to log. Without holds, jumps or bounds acting, the command is
bit for bit the one of the plain loop (``tau = theta = t``).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from dobhsmic.core.baselines import ImpedanceController, NoController, ProportionalForceController
from dobhsmic.core.command_guard import CommandGuard
from dobhsmic.core.config import ControllerConfig
from dobhsmic.core.dynamics import RobotDynamics
from dobhsmic.core.errors import InputError
from dobhsmic.core.force_controller import (
    CartesianState,
    ControllerStep,
    ForceController,
    apply_offset_tool0,
    pose_error_tool0,
)
from dobhsmic.core.force_guard import ForceMonitor, ForceStatus, ForceVerdict
from dobhsmic.core.hsmic import HsmicController
from dobhsmic.core.ik import IKSolver, IKStatus, within_limits
from dobhsmic.core.reference_clock import ClockSample, ReferenceClock, ResumeKind, scale_reference
from dobhsmic.core.supervision import SupervisionConfig
from dobhsmic.core.supervisor import Mode, Report, Supervisor
from dobhsmic.core.terms import CartesianDynamics, JointTerms
from dobhsmic.core.trajectory import CartesianReference, Trajectory

Array = NDArray[np.float64]
FLAGS: tuple[str, ...] = ('nonfinite_input', 'ik_failed', 'limit_clamped', 'speed_clamped',
                          'backoff', 'lead_limited', 'rate_limited')
_STATUS_TEXT: dict[IKStatus, str] = {s: str(s.value) for s in IKStatus}
_NO_FLAGS: frozenset[str] = frozenset()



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
        reference: The sampled reference (None when the cycle held).
        mode: The :class:`dobhsmic.core.supervisor.Mode` value of the cycle.
        reason: Why (:data:`dobhsmic.core.supervisor.REASONS`).
        report: What to log for this cycle (a transition or a reminder), or None.
        tau_s: Reference time of the cycle, s.
    """

    q_command: Array
    pose_command: Array
    controller_step: ControllerStep | None
    ik_status: str
    flags: frozenset[str]
    offset_tool0: Array
    reference: CartesianReference | None
    mode: str = Mode.HOLD.value
    reason: str = ''
    report: Report | None = None
    tau_s: float = math.nan


_NO_VERDICT = ForceVerdict(ForceStatus.OK, '', '')
_PHASE_MODES = {'waiting': Mode.WAITING, 'ramp': Mode.RAMP, 'active': Mode.ACTIVE}


class ForceControlPipeline:
    """Reference + controller + IK + supervision and safety (module docstring).

    Args:
        dynamics: :class:`dobhsmic.core.dynamics.RobotDynamics` (nominal model).
        ik_solver: :class:`dobhsmic.core.ik.IKSolver` on the same model.
        controller: A :class:`dobhsmic.core.force_controller.ForceController`.
        trajectory: Reference trajectory (reference time since motion start).
        config: Controller configuration (``dt_s``, ``startup``, ``safety``).
        supervision: Holds, resumes, estimate checks, command bounds (defaults if None).
    """

    def __init__(self, dynamics: RobotDynamics, ik_solver: IKSolver, controller: ForceController,
                 trajectory: Trajectory, config: ControllerConfig,
                 supervision: SupervisionConfig | None = None) -> None:
        self.dynamics = dynamics
        self.ik = ik_solver
        self.controller = controller
        self.trajectory = trajectory
        self.config = config
        sup = self.supervision = supervision or SupervisionConfig()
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
        self._backoff_step = safety.backoff_speed_m_s * config.dt_s
        self.clock = ReferenceClock(sup.reengage_after_s, sup.resume_ramp_s,
                                    config.startup.engage_delay_s, config.startup.ramp_s)
        self.monitor = ForceMonitor(safety.force_limit_n, sup.max_estimate_step_n,
                                    config.dt_s, sup.jump_settle_s, sup.wrench_settle_s)
        self.guard = CommandGuard(sup.bounds, float(config.desired_wrench_tool0[2]))
        self.supervisor = Supervisor(sup.report_throttle_s)
        self._no_controller = isinstance(controller, NoController)
        self.last_q_command: Array | None = None
        self.last_pose_command: Array | None = None
        self.reset()

    def reset(self, q_initial: ArrayLike | None = None) -> None:
        """Clear offset, latch, clock and controller; set the held command.

        Args:
            q_initial: Joint positions to hold until the first valid step (None: the first
                measured q is used).

        Raises:
            InputError: When ``q_initial`` is not 6 finite numbers.
        """
        self.offset_tool0 = np.zeros(6)
        self.backoff = False
        self.backoff_retracted_m = 0.0
        self._latch_detail = ''
        self._reengage_reason = ''
        self._ramp_reason = ''
        self._last_t: float | None = None
        self.clock.reset()
        self.monitor.reset()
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
        self.guard.set_desired_fz(float(self.config.desired_wrench_tool0[2]))

    # ------------------------------------------------------------------ requests

    def request_reset(self) -> None:
        """Clear the back-off latch and re-engage from the measured pose at the next cycle."""
        self.backoff = False
        self.backoff_retracted_m = 0.0
        self._reengage_reason = 'reset'

    def source_restarted(self, t_s: float) -> None:
        """The wrench source restarted (its stream had a gap): settle, then re-engage."""
        self.monitor.source_restarted(t_s)
        self._reengage_reason = 'wrench_restart'

    # ------------------------------------------------------------------ the cycle

    def step(self, t_s: float, q: ArrayLike, dq: ArrayLike, wrench_tool0: ArrayLike, *,
             hold_reason: str = '', hold_detail: str = '',
             dt_s: float | None = None, terms: JointTerms | None = None) -> PipelineOutput:
        """One control cycle (module docstring).

        Args:
            t_s: Time since motion start of the sample (from its stamp), s.
            q: Measured joint positions (n,), rad.
            dq: Measured joint velocities (n,), rad/s.
            wrench_tool0: External wrench estimate ON the robot in tool0 (6,), N and N m.
            hold_reason: The caller's reason to hold this cycle (``''``: none).
            hold_detail: Its figures, for the report.
            dt_s: Stamp interval to the previous cycle (None: ``config.dt_s``), s.
            terms: ``dynamics.terms(q, dq)`` (with kinematics) when the caller has them from
                a pass of this pipeline's model at this ``q``, ``dq`` (None: computed here).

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
        t = float(t_s)
        dt = self._dt if dt_s is None else float(dt_s)
        if not finite:
            return self._hold(t, 'nonfinite_input', 'expected finite t, q, dq and wrench, got '
                              'NaN or Inf', {'nonfinite_input'})
        verdict = (self.monitor.check(t, float(w_arr[2]), dt) if hold_reason != 'no_wrench'
                   else _NO_VERDICT)
        if verdict.status is ForceStatus.LIMIT and not self.backoff:
            self.backoff, self.backoff_retracted_m = True, 0.0
            self._latch_detail = verdict.detail
        if hold_reason:
            return self._hold(t, hold_reason, hold_detail)
        if not self.backoff and verdict.status in (ForceStatus.JUMP, ForceStatus.SETTLING):
            return self._hold(t, verdict.cause, verdict.detail)
        if self._last_t is not None and not self.clock.holding and \
                dt >= self.supervision.reengage_after_s:
            self.clock.hold(t - dt)  # the drive held the last command over the stamp gap
        self._last_t = t
        dyn = (self.dynamics.cartesian(q_arr, dq_arr, validate=False) if terms is None
               else self.dynamics.cartesian_from_terms(terms))
        if self.backoff:
            return self._backoff_cycle(t, dt, dyn)
        if self.clock.plain and not self._reengage_reason:  # no hold yet: tau = theta = t
            detail, tau, theta = '', t, t
            reference = self.trajectory.sample(t)
        else:
            detail = self._resume(t, dyn)
            cs = self.clock.sample(t)
            tau, theta = cs.tau_s, cs.theta_s
            reference = self._reference(cs)
        measured = CartesianState(dyn.pose, dyn.J.dot(dq_arr))
        step = self.controller.update(theta, measured, reference, w_arr, dyn)
        offset = self.offset_tool0 + step.delta_tool0
        if self._no_controller:
            mode = Mode.NONE
        else:
            mode = _PHASE_MODES.get(step.phase, Mode.ACTIVE)
            if mode is not Mode.RAMP:
                self._ramp_reason = ''
        reason = self._ramp_reason if mode is Mode.RAMP else ''
        return self._command(t, dt, dyn, reference, offset, step, mode, reason, detail, tau)

    # ------------------------------------------------------------------ parts of a cycle

    def _hold(self, t: float, reason: str, detail: str,
              flags: set[str] | None = None) -> PipelineOutput:
        self.clock.hold(t)
        # ~/enable false, or a managed node deactivated: the operator's choice, not a fault.
        mode = Mode.DISABLED if reason in ('disabled', 'inactive') else Mode.HOLD
        return self._held(t, mode, reason, detail, flags or set(), None, 'skipped')

    def _held(self, t: float, mode: Mode, reason: str, detail: str, flags: set[str],
              step: ControllerStep | None, ik_status: str,
              reference: CartesianReference | None = None) -> PipelineOutput:
        q_cmd = self.last_q_command
        if q_cmd is None:
            raise InputError('q: expected a finite first measurement to hold, got none')
        pose = self.last_pose_command
        if pose is None:
            pose = self.dynamics.frame_pose(q_cmd)
            self.last_pose_command = pose
        report = self.supervisor.update(t, mode, reason, detail)
        return PipelineOutput(q_cmd.copy(), pose.copy(), step, ik_status, frozenset(flags),
                              self.offset_tool0.copy(), reference, mode.value, reason, report,
                              self.clock.sample(t).tau_s)

    def _resume(self, t: float, dyn: CartesianDynamics) -> str:
        """End a hold (if any); re-anchor on a re-engage. Returns the report detail."""
        forced = self._reengage_reason
        kind, length = self.clock.resume(t, reengage=bool(forced))
        if kind is ResumeKind.NONE and forced:  # a reset while running: re-engage too
            self.clock.hold(t)
            kind, length = self.clock.resume(t, reengage=True)
        if kind is ResumeKind.CONTINUE:
            return f'continued after {length * 1e3:.0f} ms'
        if kind is not ResumeKind.REENGAGE:
            return ''
        reference = self.trajectory.sample(self.clock.sample(t).tau_s)
        offset = pose_error_tool0(reference.pose, dyn.pose)
        moved = offset - self.offset_tool0
        self.offset_tool0 = offset
        self.controller.reset()
        self._ramp_reason = forced or 'reengage'
        self._reengage_reason = ''
        return (f'resumed after {length:.3f} s: command re-anchored at the measured tool pose '
                f'({float(np.linalg.norm(moved[:3])) * 1e3:.2f} mm, '
                f'{float(np.linalg.norm(moved[3:])):.4f} rad from the held command), path and '
                f'force loop ramped in over {self.supervision.resume_ramp_s:g} s')

    def _reference(self, cs: ClockSample) -> CartesianReference:
        return scale_reference(self.trajectory.sample(cs.tau_s), cs.rate, cs.rate_dot)

    def _backoff_cycle(self, t: float, dt: float,
                       dyn: CartesianDynamics) -> PipelineOutput:
        self.clock.hold(t)
        offset = self.offset_tool0.copy()
        left = self.supervision.backoff_distance_m - self.backoff_retracted_m
        step = min(self._backoff_step, max(left, 0.0))
        offset[2] += step if float(self.config.desired_wrench_tool0[2]) > 0.0 else -step
        self.backoff_retracted_m += step
        detail = self._latch_detail or (f'retracted {self.backoff_retracted_m * 1e3:.1f} mm '
                                        'along the pressing direction; waiting for ~/reset')
        self._latch_detail = ''
        cs = self.clock.sample(t)
        return self._command(t, dt, dyn, self._reference(cs), offset, None, Mode.BACKOFF,
                             'force_limit', detail, cs.tau_s, {'backoff'})

    def _command(self, t: float, dt: float, dyn: CartesianDynamics,
                 reference: CartesianReference, offset: Array, step: ControllerStep | None,
                 mode: Mode, reason: str, detail: str, tau: float,
                 flags: set[str] | None = None) -> PipelineOutput:
        """Bounds, IK and joint clamps of the requested offset; the cycle's output."""
        flags = set() if flags is None else flags
        pose_cmd = apply_offset_tool0(reference.pose, offset)
        guarded = self.guard.limit(reference.pose, offset, dyn.pose, self.last_pose_command, dt,
                                   pose_cmd)
        if guarded.lead_limited or guarded.rate_limited:
            if guarded.lead_limited:
                flags.add('lead_limited')
            if guarded.rate_limited:
                flags.add('rate_limited')
            offset = guarded.offset_tool0
            pose_cmd = apply_offset_tool0(reference.pose, offset)
        last = self.last_q_command
        if last is None:
            raise InputError('q: expected a finite first measurement, got none')
        result = self.ik.solve(pose_cmd, last)
        status = _STATUS_TEXT[result.status]
        if not result.converged:
            flags.add('ik_failed')
            self.clock.hold(t)
            self._reengage_reason = 'ik_failed'
            return self._held(t, Mode.IK_FAILED, 'ik_failed', f'IK {status}: position error '
                              f'{result.position_error_m * 1e3:.2f} mm, orientation '
                              f'{result.orientation_error_rad:.4f} rad', flags, step, status,
                              reference)
        self.offset_tool0 = offset
        q_out = self._clamp(np.asarray(result.q, dtype=float), last, flags)
        self.last_q_command = q_out
        self.last_pose_command = pose_cmd
        report = self.supervisor.update(t, mode, reason, detail)
        return PipelineOutput(q_out.copy(), pose_cmd, step, status,
                              frozenset(flags) if flags else _NO_FLAGS, offset.copy(),
                              reference, mode.value, reason, report, tau)

    def _clamp(self, q_cmd: Array, last: Array, flags: set[str]) -> Array:
        """Joint limits and joint speed limits (step 7; on Python floats when nothing binds)."""
        if within_limits(q_cmd.tolist(), self._lower_list, self._upper_list):
            clipped = q_cmd
        else:
            clipped = np.minimum(np.maximum(q_cmd, self._lower), self._upper)
            if (clipped != q_cmd).any():
                flags.add('limit_clamped')
        dq_cmd = clipped - last
        if within_limits(dq_cmd.tolist(), self._neg_max_step_list, self._max_step_list):
            limited = dq_cmd
        else:
            limited = np.minimum(np.maximum(dq_cmd, self._neg_max_step), self._max_step)
            if (limited != dq_cmd).any():
                flags.add('speed_clamped')
        return np.asarray(last + limited)
