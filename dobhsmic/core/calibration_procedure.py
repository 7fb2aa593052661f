"""The sensor-free free-space calibration as a procedure on any robot (simulated or real).

The algorithm (:mod:`dobhsmic.core.calibration`) needs a recording of the planned contact
motion run ``lift_m`` above the workpiece with a fast observer. This module makes that
recording on any :class:`dobhsmic.core.identification.robot_interface.JointRobot` (the
simulator in process, or a driver over ROS topics, :mod:`dobhsmic.tools.ros_joint_robot`):

1. **plan** (nothing moves): the contact path is lifted by ``lift_m`` along the base Z axis,
   sampled every control period and solved by the IK from the contact start configuration
   (joint velocities and accelerations by central differences); a quintic move brings the
   robot from where it stands to the lifted start, a hold lets the observer settle. The whole
   plan is checked against the joint range, speed, acceleration, torque and workspace-box
   limits (:func:`dobhsmic.core.identification.limits.check_trajectory`) before anything moves;
2. **run** with the run-time safety checks of
   :func:`dobhsmic.core.identification.execution.run_trajectory` (joint range, effort,
   tracking error; a failed check decelerates to a hold and raises with the recording) plus the
   force limit: the calibration observer's force estimate above ``force_limit_n`` means an
   unexpected contact, and the run stops;
3. **table**: :func:`dobhsmic.core.calibration.calibration_table` on the lifted pass (the
   observer residual, the joint positions and the tool poses of the recording), mapped onto
   the contact configurations.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
import math
from typing import Any

import numpy as np
from numpy.typing import NDArray

from dobhsmic.core.calibration import calibration_table
from dobhsmic.core.dynamics import RobotDynamics
from dobhsmic.core.errors import ConfigError, IKError, as_float, require
from dobhsmic.core.friction import FrictionModel
from dobhsmic.core.identification.execution import SafetySettings, run_trajectory
from dobhsmic.core.identification.limits import MotionLimits, check_trajectory
from dobhsmic.core.identification.robot_interface import JointRobot, JointSample
from dobhsmic.core.identification.trajectory import (
    JointTrajectory,
    Segment,
    concatenate,
    hold,
    move_duration,
    quintic_move,
)
from dobhsmic.core.observer import MomentumObserver, ObserverConfig, TorqueCompensation
from dobhsmic.core.trajectory import Trajectory

Array = NDArray[np.float64]
IkSolve = Callable[[Array, Array], Array]
"""``solve(base_T_tool (4, 4), q_seed (n,)) -> q (n,)``, converged, or :class:`IKError`."""


@dataclass(frozen=True)
class CalibrationSettings:
    """Settings of :func:`run_free_space_calibration` (defaults: the scenarios').

    Attributes:
        lift_m: Height of the pass above the contact path, m.
        gain_per_s: K_I of the calibration observer on every joint, 1/s.
        smoothing_s: Moving average of the residual, s.
        sample_s: Table spacing in time, s.
        ripple_order: Torque-ripple harmonic per motor revolution (0: no ripple model).
        settle_s: Hold at the lifted start before the pass (observer transient), s.
        force_limit_n: Stop when the observer's force estimate exceeds this, N (model
            errors while moving in free space stay near 10 N on the shipped arms).
        approach_speed_fraction: Speed of the move to the lifted start, as a fraction of the
            joint speed limits.
    """

    lift_m: float = 0.02
    gain_per_s: float = 50.0
    smoothing_s: float = 0.3
    sample_s: float = 0.01
    ripple_order: int = 6
    settle_s: float = 0.5
    force_limit_n: float = 30.0
    approach_speed_fraction: float = 0.1

    def __post_init__(self) -> None:
        for name in ('lift_m', 'gain_per_s', 'smoothing_s', 'sample_s', 'force_limit_n',
                     'approach_speed_fraction'):
            as_float(f'calibration.{name}', getattr(self, name), positive=True)
        as_float('calibration.settle_s', self.settle_s, non_negative=True)
        require(isinstance(self.ripple_order, int) and self.ripple_order >= 0, ConfigError,
                f'calibration.ripple_order: expected an integer >= 0, got {self.ripple_order!r}')


@dataclass
class CalibrationResult:
    """What :func:`run_free_space_calibration` hands back.

    Attributes:
        compensation: The table for the contact run's observer.
        info: Figures of the run (samples, largest force estimate, table extremes).
        recording: Every command and joint sample of the run.
    """

    compensation: TorqueCompensation
    info: dict[str, Any]
    recording: Any


def plan_lifted_pass(path: Trajectory, solve_ik: IkSolve, q_contact_start: Array,
                     lift_m: float, dt_s: float) -> JointTrajectory:
    """The contact path lifted by ``lift_m`` as joint commands every ``dt_s`` (step 1).

    Raises:
        IKError: When a sample has no IK solution.
    """
    count = int(math.floor(path.duration_s / dt_s + 1e-9)) + 1
    q = np.zeros((count, len(q_contact_start)))
    seed = np.asarray(q_contact_start, dtype=np.float64)
    for k in range(count):
        target = np.array(path.sample(k * dt_s).pose, dtype=np.float64)
        target[2, 3] += lift_m
        seed = np.asarray(solve_ik(target, seed), dtype=np.float64)
        q[k] = seed
    dq = np.asarray(np.gradient(q, dt_s, axis=0)) if count > 1 else np.zeros_like(q)
    ddq = np.asarray(np.gradient(dq, dt_s, axis=0)) if count > 1 else np.zeros_like(q)
    dq[0] = dq[-1] = 0.0
    return JointTrajectory(dt_s, q, dq, ddq, (Segment('sweep', 0.0, (count - 1) * dt_s),),
                           'lifted pass')


def _force_check(observer: MomentumObserver, limit_n: float,
                 peak: list[float]) -> Callable[[JointSample], str | None]:
    def check(sample: JointSample) -> str | None:
        est = observer.update(sample.q_rad, sample.dq_rad_s, sample.tau_nm)
        force = float(np.linalg.norm(est.wrench_tool0[:3]))
        peak[0] = max(peak[0], force)
        if force > limit_n:
            return (f'force: expected an estimate below {limit_n:g} N in free space, got '
                    f'{force:.3g} N (unexpected contact? raise lift_m)')
        return None
    return check


def run_free_space_calibration(robot: JointRobot, dynamics: RobotDynamics, path: Trajectory,
                               q_contact_start: Array, solve_ik: IkSolve,
                               friction: FrictionModel,
                               settings: CalibrationSettings | None = None,
                               limits: MotionLimits | None = None,
                               safety: SafetySettings | None = None) -> CalibrationResult:
    """Plan, run and evaluate the calibration pass (module docstring).

    Args:
        robot: The robot (its joints in the model's order).
        dynamics: Nominal model of the observer.
        path: The contact path (``base_T_tool`` over time, from its start).
        q_contact_start: Joint configuration at the start of the contact path.
        solve_ik: Converged IK on the robot's kinematics.
        friction: Nominal eq. 2 friction of the observer.
        settings: Calibration settings.
        limits: Motion limits of the plan check.
        safety: Run-time checks.

    Returns:
        The table, figures (``pass_rows``: the recording rows of the lifted pass) and the
        recording.

    Raises:
        PlanningError: A plan outside the limits (nothing moved).
        ProcedureAbortedError: A run-time check stopped the run (the robot holds).
    """
    settings = settings or CalibrationSettings()
    limits = limits or MotionLimits()
    dt = robot.period_s
    lifted = plan_lifted_pass(path, solve_ik, q_contact_start, settings.lift_m, dt)
    here = robot.read().q_rad
    speed = settings.approach_speed_fraction * dynamics.velocity_limit_rad_s
    duration = move_duration(here, lifted.q_rad[0], np.minimum(speed, limits.speed(dynamics)),
                             limits.accel(dynamics.n), dt)
    approach = quintic_move(here, lifted.q_rad[0], duration, dt)
    plan = concatenate([approach, hold(lifted.q_rad[0], settings.settle_s, dt), lifted,
                        hold(lifted.q_rad[-1], 0.2, dt)], label='free-space calibration')
    check_trajectory(dynamics, plan, limits, friction.torque)
    observer = MomentumObserver(dynamics, ObserverConfig(
        gains_per_s=np.full(dynamics.n, settings.gain_per_s), dt_s=dt, friction=friction))
    peak = [0.0]
    residual: list[Array] = []
    check = _force_check(observer, settings.force_limit_n, peak)

    def recording_check(sample: JointSample) -> str | None:
        reason = check(sample)
        residual.append(observer.r_nm.copy())
        return reason

    recording = run_trajectory(robot, plan, dynamics, limits, safety, recording_check)
    first = approach.samples + int(round(settings.settle_s / dt))
    rows = slice(first, first + lifted.samples)
    arrays = recording.arrays()
    q_rec = arrays['q_rad'][rows]
    r_rec = np.asarray(residual, dtype=np.float64)[rows]
    poses = np.array([dynamics.frame_pose(q) for q in q_rec])
    ripple = (settings.ripple_order * dynamics.reduction_ratio if settings.ripple_order
              else None)
    q_c, tau = calibration_table(
        q_rec, r_rec, poses[:, :3, 3], poses[:, :3, :3], lift_m=settings.lift_m,
        smoothing_s=settings.smoothing_s, gain_per_s=settings.gain_per_s, dt_s=dt,
        solve_ik=solve_ik, q_seed=np.asarray(q_contact_start, dtype=np.float64),
        sample_s=settings.sample_s, ripple_cycles_per_rad=ripple)
    info = {'samples': int(len(q_c)), 'max_force_estimate_n': peak[0],
            'table_mean_nm': tau.mean(axis=0).tolist(),
            'table_max_abs_nm': np.abs(tau).max(axis=0).tolist(),
            'lift_m': settings.lift_m, 'observer_gain_per_s': settings.gain_per_s,
            'pass_rows': [first, first + lifted.samples]}
    return CalibrationResult(TorqueCompensation(q_c, tau), info, recording)


def converged_ik(ik: Any, max_solves: int = 50) -> IkSolve:
    """A :data:`IkSolve` from a step-bounded :class:`dobhsmic.core.ik.IKSolver`."""
    def solve(target: Array, seed: Array) -> Array:
        q = np.asarray(seed, dtype=np.float64)
        for _ in range(max_solves):
            result = ik.solve(target, q)
            q = np.asarray(result.q, dtype=np.float64)
            if result.converged:
                return q
        raise IKError(f'IK: expected convergence within {max_solves} solves, got position '
                      f'error {result.position_error_m:.3g} m')
    return solve
