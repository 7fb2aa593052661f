"""Run a planned trajectory on a :class:`JointRobot`, with safety checks and a safe stop.

Every cycle sends the next planned command and checks the answer: joint positions inside
the model's range, the effort below a fraction of the effort limit, the tracking error
(measured position against the command sent ``lag_cycles`` earlier) below a tolerance, and
an optional caller check (for example the observer's external-force estimate). The first
failed check stops the motion: the command decelerates from its current velocity at the
acceleration limit to rest, holds there for ``stop_hold_s``, and :class:`ProcedureAbortedError`
carries the reason and the whole recording (the stop included). Nothing is lost.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
import logging
import math

import numpy as np
from numpy.typing import NDArray

from dobhsmic.core.dynamics import RobotDynamics
from dobhsmic.core.errors import ConfigError, as_float, require
from dobhsmic.core.identification.errors import PlanningError, ProcedureAbortedError
from dobhsmic.core.identification.limits import MotionLimits, clip_to_bounds
from dobhsmic.core.identification.robot_interface import JointRobot, JointSample, Recording
from dobhsmic.core.identification.trajectory import JointTrajectory

Array = NDArray[np.float64]
SampleCheck = Callable[[JointSample], str | None]

LOG = logging.getLogger('dobhsmic.identification')


@dataclass(frozen=True)
class SafetySettings:
    """The run-time checks of :func:`run_trajectory`.

    Attributes:
        tracking_tolerance_rad: Largest |measured - commanded| joint position, rad.
        lag_cycles: The command the measurement is compared with (cycles back).
        effort_fraction: Largest |effort| as a fraction of the effort limit.
        start_tolerance_rad: Largest distance of the robot from the trajectory start.
        stop_hold_s: Hold time after a safe stop, s.
    """

    tracking_tolerance_rad: float = 0.05
    lag_cycles: int = 2
    effort_fraction: float = 0.95
    start_tolerance_rad: float = 0.01
    stop_hold_s: float = 0.5

    def __post_init__(self) -> None:
        as_float('safety.tracking_tolerance_rad', self.tracking_tolerance_rad, positive=True)
        require(isinstance(self.lag_cycles, int) and self.lag_cycles >= 0, ConfigError,
                f'safety.lag_cycles: expected an integer >= 0, got {self.lag_cycles!r}')
        value = as_float('safety.effort_fraction', self.effort_fraction, positive=True)
        require(value <= 1.0, ConfigError,
                f'safety.effort_fraction: expected a value in (0, 1], got {value}')
        as_float('safety.start_tolerance_rad', self.start_tolerance_rad, positive=True)
        as_float('safety.stop_hold_s', self.stop_hold_s, non_negative=True)


def _violation(sample: JointSample, q_ref: Array, names: tuple[str, ...], lower: Array,
               upper: Array, effort: Array, tolerance: float) -> str | None:
    q = sample.q_rad
    if not (np.all(np.isfinite(q)) and np.all(np.isfinite(sample.tau_nm))):
        return f'joint sample: expected finite values, got {q.tolist()}'
    bad = np.flatnonzero((q < lower) | (q > upper))
    if bad.size:
        j = int(bad[0])
        return (f'{names[j]} position: expected within [{lower[j]:.4g}, {upper[j]:.4g}] rad, '
                f'got {q[j]:.4g} rad')
    bad = np.flatnonzero(np.abs(sample.tau_nm) > effort)
    if bad.size:
        j = int(bad[0])
        return (f'{names[j]} effort: expected |tau| <= {effort[j]:.4g} N m, got '
                f'{sample.tau_nm[j]:.4g} N m')
    err = np.abs(q - q_ref)
    j = int(np.argmax(err))
    if err[j] > tolerance:
        return (f'{names[j]} tracking error: expected <= {tolerance:g} rad, got '
                f'{err[j]:.4g} rad')
    return None


def safe_stop(robot: JointRobot, recording: Recording, q_command: Array, dq_command: Array,
              dynamics: RobotDynamics, limits: MotionLimits, hold_s: float) -> None:
    """Decelerate the command to rest at the acceleration limit, then hold.

    Args:
        robot: The robot.
        recording: Receives the stop cycles (plan index -1).
        q_command: The last command sent (n,), rad.
        dq_command: Its velocity (n,), rad/s.
        dynamics: Model (joint range).
        limits: Acceleration limit and range margin.
        hold_s: Hold time at rest, s.
    """
    dt = robot.period_s
    accel = limits.accel(dynamics.n)
    t_stop = float(np.max(np.abs(dq_command) / accel))
    steps = int(math.ceil(t_stop / dt)) + int(math.ceil(hold_s / dt))
    q_c = q_command.copy()
    v = dq_command.copy()
    step_dv = accel * dt
    for _ in range(steps):
        v = np.sign(v) * np.maximum(np.abs(v) - step_dv, 0.0)
        q_c = clip_to_bounds(q_c + v * dt, dynamics, limits)
        recording.append(-1, q_c, robot.command(q_c))


def run_trajectory(robot: JointRobot, trajectory: JointTrajectory, dynamics: RobotDynamics,
                   limits: MotionLimits, safety: SafetySettings | None = None,
                   check: SampleCheck | None = None) -> Recording:
    """Send every planned command once per cycle and record the answers.

    Args:
        robot: The robot (its joint order must equal the model's).
        trajectory: Planned commands (already checked by
            :func:`dobhsmic.core.identification.limits.check_trajectory`).
        dynamics: Model (joint names, range, effort limits).
        limits: Motion limits (for the safe stop).
        safety: Run-time checks (defaults of :class:`SafetySettings`).
        check: Optional extra check returning a reason string to stop, or None.

    Returns:
        The complete recording.

    Raises:
        PlanningError: When the robot does not match the model, the period differs or the
            robot is not at the trajectory start.
        ProcedureAbortedError: When a check stopped the run (the robot holds; recording inside).
    """
    safety = safety or SafetySettings()
    names = tuple(robot.joint_names)
    require(names == tuple(dynamics.joint_names), PlanningError,
            f'robot joints: expected {list(dynamics.joint_names)}, got {list(names)}')
    require(abs(robot.period_s - trajectory.dt_s) < 1e-9, PlanningError,
            f'control period: expected {trajectory.dt_s} s (planned), got {robot.period_s} s')
    start = robot.read()
    offset = np.abs(start.q_rad - trajectory.q_rad[0])
    j = int(np.argmax(offset))
    require(offset[j] <= safety.start_tolerance_rad, PlanningError,
            f'{trajectory.label or "trajectory"}: expected the robot at the start (within '
            f'{safety.start_tolerance_rad:g} rad), got {names[j]} {offset[j]:.4g} rad away')
    recording = Recording(trajectory.label, names, trajectory.samples)
    lower, upper = dynamics.lower_rad, dynamics.upper_rad
    effort = safety.effort_fraction * dynamics.effort_limit_nm
    lag = safety.lag_cycles
    q_plan = trajectory.q_rad
    for k in range(trajectory.samples):
        sample = robot.command(q_plan[k])
        recording.append(k, q_plan[k], sample)
        reason = _violation(sample, q_plan[max(k - lag, 0)], names, lower, upper, effort,
                            safety.tracking_tolerance_rad)
        if reason is None and check is not None:
            reason = check(sample)
        if reason is not None:
            recording.stop_reason = reason
            LOG.error('identification run %r stopped at t = %.3f s: %s; decelerating to a '
                      'hold', trajectory.label, sample.t_s, reason)
            safe_stop(robot, recording, q_plan[k], trajectory.dq_rad_s[k], dynamics, limits,
                      safety.stop_hold_s)
            raise ProcedureAbortedError(reason, recording)
    return recording
