"""The contact pass of a procedure on any robot: force control along the planned path.

:class:`RobotContactRunner` is the :class:`dobhsmic.core.compensation_procedure.ContactRunner`
of a :class:`dobhsmic.core.identification.robot_interface.JointRobot` (the simulator in
process, or a driver over ROS, :mod:`dobhsmic.tools.ros_joint_robot`) with a
:class:`ForceFeed` (the observer's estimate and the F/T sensor's reading for each joint
sample: in process, or the observer node and the sensor over topics,
:mod:`dobhsmic.tools.ros_force_feed`). Each pass:

1. **back to the start** (every pass but the first, which starts where the robot stands):
   lift the tool by ``lift_m`` along base Z, a straight line to ``lift_m`` above the start
   pose, a hold, down to the start configuration; Cartesian lines solved by the nominal IK,
   checked against joint, speed, acceleration, torque and workspace limits before moving
   (:func:`dobhsmic.core.identification.limits.check_trajectory`) and run with the run-time
   checks of :func:`dobhsmic.core.identification.execution.run_trajectory` plus
   :class:`ContactSafety`;
2. **the pass**: a fresh control pipeline (the same :func:`dobhsmic.core.builder.build_pipeline`
   the controller node runs) from the start configuration, one cycle per joint sample in the
   order of the in-process runner: sample ``k`` -> observer estimate ``k`` -> pipeline step
   -> command ``k`` -> sample ``k + 1``; ``t`` = the sample's stamp since the pass start
   (on the control grid within 1 us, as the controller node). The plan check before it:
   the path solved by the IK every ``plan_step_s`` within the limits;
3. every sample checked by :class:`ContactSafety`; a failed check decelerates the command to
   a hold, lifts the tool by ``lift_m`` (a checked plan; skipped when it is refused) and
   raises :class:`ProcedureAbortedError` with the partial recording.

The F/T sensor reading is converted to tool0 here (eq. 12, :class:`FtSensorAdapter`), with
the nominal forward kinematics, as the in-process runner does.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
import math
from typing import Any, Protocol

import numpy as np
from numpy.typing import NDArray

from dobhsmic.core.calibration_procedure import IkSolve, plan_lifted_pass
from dobhsmic.core.compensation_procedure import ContactRecording
from dobhsmic.core.contact_safety import ContactSafety
from dobhsmic.core.dynamics import RobotDynamics
from dobhsmic.core.errors import as_float
from dobhsmic.core.ft_sensor import FtSensorAdapter
from dobhsmic.core.identification.errors import ProcedureAbortedError
from dobhsmic.core.identification.execution import SafetySettings, run_trajectory, safe_stop
from dobhsmic.core.identification.limits import MotionLimits, check_trajectory
from dobhsmic.core.identification.robot_interface import JointRobot, JointSample, Recording
from dobhsmic.core.identification.trajectory import JointTrajectory, concatenate, hold
from dobhsmic.core.metrics import compute_metrics
from dobhsmic.core.observer import TorqueCompensation
from dobhsmic.core.trajectory import LinearSegment, Trajectory

Array = NDArray[np.float64]
PipelineFactory = Callable[[Array], Any]
"""``factory(q_start) -> ForceControlPipeline`` reset at ``q_start`` with the planned path."""
GRID_TOLERANCE_S = 1e-6


class ForceFeed(Protocol):
    """The observer's and the sensor's wrench for each joint sample, and the observer's table."""

    def wrenches(self, sample: JointSample) -> tuple[Array, Array]:
        """``(observer wrench tool0 (6,), raw F/T reading in the sensor frame (6,))``.

        Called once or more per sample, in stamp order; the observer has processed every
        sample the robot returned up to this one.
        """
        ...

    def load_compensation(self, table: TorqueCompensation, iteration: int) -> str:
        """Make the observer use ``table`` from now on (hot reload); return a log line."""
        ...


@dataclass(frozen=True)
class ContactPassSettings:
    """Timing of a pass and the moves between passes.

    Attributes:
        desired_force_n: The controller's desired tool0 fz (for the pass figures), N.
        hold_after_s: Cycles recorded after the path's end, s.
        window_start_s: Start of the figures' window after the pass start, s.
        lift_m: Height of the moves between passes above the contact poses, m.
        move_speed_m_s: Tool speed of those moves, m/s.
        move_blend_s: Start/stop blend of each line, s.
        settle_s: Hold above the start before going down, s.
        plan_step_s: Sample spacing of the plan checks, s.
    """

    desired_force_n: float = -10.0
    hold_after_s: float = 0.0
    window_start_s: float = 6.0
    lift_m: float = 0.02
    move_speed_m_s: float = 0.01
    move_blend_s: float = 0.5
    settle_s: float = 0.5
    plan_step_s: float = 0.01

    def __post_init__(self) -> None:
        for name in ('lift_m', 'move_speed_m_s', 'move_blend_s', 'plan_step_s'):
            as_float(f'pass.{name}', getattr(self, name), positive=True)
        for name in ('hold_after_s', 'window_start_s', 'settle_s'):
            as_float(f'pass.{name}', getattr(self, name), non_negative=True)


def _line(dynamics: RobotDynamics, solve_ik: IkSolve, q_from: Array, target: Array,
          settings: ContactPassSettings, dt_s: float) -> JointTrajectory:
    """A Cartesian straight line from the tool pose at ``q_from`` to ``target``."""
    start = dynamics.frame_pose(q_from)
    line = LinearSegment(start, target, speed_m_s=settings.move_speed_m_s,
                         blend_s=settings.move_blend_s)
    plan = plan_lifted_pass(line, solve_ik, q_from, 0.0, dt_s)
    plan.q_rad[0] = q_from          # exactly where the previous piece ends
    return plan


class RobotContactRunner:
    """Contact passes on a :class:`JointRobot` with a :class:`ForceFeed` (module docstring)."""

    def __init__(self, robot: JointRobot, feed: ForceFeed, dynamics: RobotDynamics,
                 path: Trajectory, pipeline_factory: PipelineFactory, solve_ik: IkSolve,
                 settings: ContactPassSettings, safety: ContactSafety | None = None,
                 limits: MotionLimits | None = None, *, friction: Any = None,
                 ft: FtSensorAdapter | None = None, ft_frame: str = 'ft_sensor',
                 q_start: Array | None = None) -> None:
        """Bind the robot; the start configuration is where it stands now.

        Args:
            robot: The robot (joints in the model's order).
            feed: The observer's and the sensor's wrenches.
            dynamics: The controller's nominal model.
            path: The planned contact path (``base_T_tool0`` from its start).
            pipeline_factory: Builds the reset pipeline at a start configuration.
            solve_ik: Converged IK on the nominal model.
            settings: Timing of passes and moves.
            safety: Run-time checks of every sample.
            limits: Plan limits of the moves and of the pass.
            friction: Nominal joint friction (``torque(dq)``) of the torque plan check.
            ft: F/T reading -> tool0 conversion.
            ft_frame: The F/T sensor frame of the model.
            q_start: The start configuration of every pass (default: the measured joints
                now; a simulation passes its exact initial configuration).
        """
        self.robot, self.feed, self.dynamics = robot, feed, dynamics
        self.path, self.factory, self.solve = path, pipeline_factory, solve_ik
        self.settings = settings
        self.safety = safety or ContactSafety()
        self.limits = limits or MotionLimits(workspace=self.safety.workspace)
        self.friction = friction
        self.ft = ft or FtSensorAdapter()
        self.ft_frame = ft_frame
        self.dt_s = robot.period_s
        here = robot.read().q_rad if q_start is None else q_start
        self.q_start = np.array(here, dtype=np.float64)
        self.last_command = self.q_start.copy()
        self.log: list[str] = []
        self._check_pass_plan()

    # ------------------------------------------------------------------ plans

    def _check(self, plan: JointTrajectory) -> None:
        torque = None if self.friction is None else self.friction.torque
        check_trajectory(self.dynamics, plan, self.limits, torque)

    def _check_pass_plan(self) -> None:
        """The path solved by the IK every ``plan_step_s`` within the limits (nothing moves)."""
        plan = plan_lifted_pass(self.path, self.solve, self.q_start, 0.0,
                                self.settings.plan_step_s)
        self._check(plan.with_label('contact pass'))

    def _lifted(self, q: Array) -> Array:
        pose = self.dynamics.frame_pose(q)
        pose[2, 3] += self.settings.lift_m
        return pose

    def return_plan(self, q_from: Array) -> JointTrajectory:
        """Lift, line to above the start, hold, down to the start (checked, at ``dt_s``)."""
        s, dt = self.settings, self.dt_s
        up = _line(self.dynamics, self.solve, q_from, self._lifted(q_from), s, dt)
        q_up_start = self.solve(self._lifted(self.q_start), up.q_rad[-1])
        across = _line(self.dynamics, self.solve, up.q_rad[-1],
                       self.dynamics.frame_pose(q_up_start), s, dt)
        down = _line(self.dynamics, self.solve, across.q_rad[-1],
                     self.dynamics.frame_pose(self.q_start), s, dt)
        # The IK of the last line ends within its tolerance of q_start: end exactly there.
        down.q_rad[-1] = self.q_start
        plan = concatenate([up, across, hold(across.q_rad[-1], s.settle_s, dt), down,
                            hold(self.q_start, 0.1, dt)], label='back to the start')
        self._check(plan)
        return plan

    # ------------------------------------------------------------------ moves

    def _sample_check(self, sample: JointSample) -> str | None:
        w_obs, ft_raw = self.feed.wrenches(sample)
        tool, sensor = self.dynamics.frame_poses(sample.q_rad, (None, self.ft_frame))
        w_sen = self.ft.to_tool0(ft_raw, sensor[:3, :3])
        return self.safety.violation(self.dynamics, sample, tool[:3, 3], w_obs, w_sen)

    def move(self, plan: JointTrajectory) -> Recording:
        """Run a checked joint plan with every sample fed to the observer and checked."""
        recording = run_trajectory(self.robot, plan, self.dynamics, self.limits,
                                   SafetySettings(), self._sample_check)
        self.last_command = plan.q_rad[-1].copy()
        return recording

    def retreat(self) -> None:
        """Lift the tool by ``lift_m`` from the last command (after an abort; best effort)."""
        try:
            plan = _line(self.dynamics, self.solve, self.last_command,
                         self._lifted(self.last_command), self.settings, self.dt_s)
            self._check(plan.with_label('retreat'))
            run_trajectory(self.robot, plan, self.dynamics, self.limits, SafetySettings(
                start_tolerance_rad=0.05))
            self.log.append(f'retreated by {self.settings.lift_m:g} m')
        except Exception as exc:  # noqa: BLE001 - the robot holds; the abort is raised anyway
            self.log.append(f'retreat refused ({exc}); the robot holds')

    # ------------------------------------------------------------------ the pass

    def run_pass(self, iteration: int, table: TorqueCompensation | None) -> ContactRecording:
        """Back to the start (after the first pass), load ``table``, run the pass."""
        if iteration > 0:
            self.move(self.return_plan(self.last_command))
        if table is not None:
            self.log.append(self.feed.load_compensation(table, iteration))
        return self._pass()

    def _time(self, stamp_s: float, t0_s: float) -> float:
        elapsed = stamp_s - t0_s
        k = round(elapsed / self.dt_s)
        return k * self.dt_s if abs(elapsed - k * self.dt_s) < GRID_TOLERANCE_S else elapsed

    def _pass(self) -> ContactRecording:
        s = self.settings
        n = int(round((float(self.path.duration_s) + s.hold_after_s) / self.dt_s)) + 1
        pipeline = self.factory(self.q_start)
        rec = {'t_s': np.zeros(n), 'q': np.zeros((n, self.dynamics.n)),
               'obs': np.zeros((n, 6)), 'sen': np.zeros((n, 6)), 'tool': np.zeros((n, 3))}
        sample = self.robot.read()
        t0 = sample.t_s
        q_cmd, v_cmd = self.last_command, np.zeros(self.dynamics.n)
        for k in range(n):
            t = self._time(sample.t_s, t0)
            w_obs, ft_raw = self.feed.wrenches(sample)
            tool, sensor = self.dynamics.frame_poses(sample.q_rad, (None, self.ft_frame))
            w_sen = self.ft.to_tool0(ft_raw, sensor[:3, :3])
            rec['t_s'][k], rec['q'][k], rec['obs'][k] = t, sample.q_rad, w_obs
            rec['sen'][k], rec['tool'][k] = w_sen, tool[:3, 3]
            reason = self.safety.violation(self.dynamics, sample, tool[:3, 3], w_obs, w_sen)
            if reason is not None:
                self._abort(reason, sample, q_cmd, v_cmd, rec, k + 1)
            out = pipeline.step(t, sample.q_rad, sample.dq_rad_s, w_obs)
            v_cmd = (out.q_command - q_cmd) / self.dt_s
            q_cmd = np.array(out.q_command, dtype=np.float64)
            self.last_command = q_cmd
            if k + 1 < n:
                sample = self.robot.command(q_cmd)
        return self._recording(rec, n)

    def _recording(self, rec: dict[str, Array], size: int) -> ContactRecording:
        s = self.settings
        t = rec['t_s'][:size]
        recording = ContactRecording(t, rec['q'][:size], rec['obs'][:size], rec['sen'][:size],
                                     rec['tool'][:size])
        end = float(self.path.duration_s)
        if size > 1 and t[-1] > s.window_start_s:
            window = (s.window_start_s, min(end, float(t[-1])))
            metrics = compute_metrics(
                t, observer_wrench_tool0=recording.wrench_observer_tool0,
                sensor_wrench_tool0=recording.wrench_sensor_tool0, truth_wrench_tool0=None,
                naive_wrench_tool0=None, desired_force_n=s.desired_force_n, window_s=window)
            recording.metrics = {'pairs': metrics.get('pairs', {}), 'window_s': list(window)}
        return recording

    def _abort(self, reason: str, sample: JointSample, q_cmd: Array, v_cmd: Array,
               rec: dict[str, Array], size: int) -> None:
        stop = Recording('contact pass stop', tuple(self.dynamics.joint_names),
                         max(1, int(math.ceil(1.0 / self.dt_s))))
        safe_stop(self.robot, stop, q_cmd, v_cmd, self.dynamics, self.limits,
                  SafetySettings().stop_hold_s)
        if stop.size:
            self.last_command = stop.q_command_rad[stop.size - 1].copy()
        self.retreat()
        partial = self._recording(rec, size)
        partial.metrics['stop_reason'] = reason
        partial.metrics['stopped_at_s'] = float(rec['t_s'][size - 1])
        raise ProcedureAbortedError(f'contact pass stopped at t = {sample.t_s:.3f} s: {reason}',
                                    partial)
