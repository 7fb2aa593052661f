"""Checks a received path must pass before the controller follows it, with clear rejections.

A path from a topic (``nav_msgs/Path`` or streamed ``geometry_msgs/PoseStamped``) is checked
in this order; the first failure raises :class:`PathRejectedError` whose message says what was
expected and what was received:

1. **frame**: ``header.frame_id`` is the controller's base frame (an empty frame is rejected:
   the ROS convention for "unspecified");
2. **time**: stamps finite and strictly increasing (a planner's untimed path, all stamps 0,
   is rejected: time it first);
3. **start**: the first pose is within ``max_start_offset_m`` / ``max_start_angle_rad`` of
   the controller's current reference pose (no jump when the path takes over);
4. **speed**: the interpolated path (:class:`dobhsmic.core.timed_path.TimedPath`) stays
   below ``max_speed_m_s`` and ``max_angular_speed_rad_s`` everywhere;
5. **workspace**: every pose inside the axis-aligned box ``workspace_min_m``..
   ``workspace_max_m`` of the base frame (when set);
6. **reachable**: inverse kinematics converges along the path, from the current joint
   configuration, inside the joint limits, sampled every ``reach_check_step_s``.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
import math
from typing import Protocol

import numpy as np
from numpy.typing import ArrayLike, NDArray
import pinocchio as pin

from dobhsmic.core.errors import ConfigError, InputError, as_float, require
from dobhsmic.core.timed_path import TimedPath

Array = NDArray[np.float64]


class PathRejectedError(InputError):
    """A received path failed a check (the message names the check and the figures)."""


class IKResultLike(Protocol):
    """What :func:`validate_path` reads of an IK result."""

    @property
    def q(self) -> Array:
        """The solution, rad."""
        ...

    @property
    def converged(self) -> bool:
        """True when the solution reaches the target inside the joint limits."""
        ...


class IKLike(Protocol):
    """An IK solver (:class:`dobhsmic.core.ik.IKSolver`)."""

    def solve(self, target_pose: Array, q_seed: Array) -> IKResultLike:
        """Solve one step towards ``target_pose`` from ``q_seed``."""
        ...


@dataclass(frozen=True)
class PathLimits:
    """Limits a received path must respect (module docstring).

    Attributes:
        base_frame: Required ``frame_id``.
        max_speed_m_s: Translational speed limit, m/s.
        max_angular_speed_rad_s: Angular speed limit, rad/s.
        max_start_offset_m: Largest distance of the first pose from the current reference.
        max_start_angle_rad: Largest rotation of the first pose from the current reference.
        workspace_min_m: Lower corner of the allowed box (``None``: no box).
        workspace_max_m: Upper corner of the allowed box.
        reach_check_step_s: Time between two reachability samples, s.
        max_poses: Largest number of poses accepted in one path.
    """

    base_frame: str
    max_speed_m_s: float = 0.05
    max_angular_speed_rad_s: float = 0.5
    max_start_offset_m: float = 0.005
    max_start_angle_rad: float = 0.05
    workspace_min_m: tuple[float, float, float] | None = None
    workspace_max_m: tuple[float, float, float] | None = None
    reach_check_step_s: float = 0.05
    max_poses: int = 200000

    def __post_init__(self) -> None:
        require(bool(self.base_frame), ConfigError,
                'base_frame: expected a frame name, got an empty string')
        for name in ('max_speed_m_s', 'max_angular_speed_rad_s', 'max_start_offset_m',
                     'max_start_angle_rad', 'reach_check_step_s'):
            as_float(name, getattr(self, name), positive=True)
        box = (self.workspace_min_m, self.workspace_max_m)
        require((box[0] is None) == (box[1] is None), ConfigError,
                'workspace_min_m/workspace_max_m: expected both or neither, got one')
        if box[0] is not None and box[1] is not None:
            require(bool(np.all(np.array(box[0]) < np.array(box[1]))), ConfigError,
                    f'workspace: expected min < max per axis, got {box[0]} and {box[1]}')


def _check_start(path: TimedPath, current_pose: Array, limits: PathLimits) -> None:
    first = path.poses[0]
    offset = float(np.linalg.norm(first[:3, 3] - current_pose[:3, 3]))
    angle = float(np.linalg.norm(pin.log3(current_pose[:3, :3].T @ first[:3, :3])))
    if offset > limits.max_start_offset_m or angle > limits.max_start_angle_rad:
        raise PathRejectedError(
            f'start: expected the first pose within {limits.max_start_offset_m * 1e3:.1f} mm '
            f'and {math.degrees(limits.max_start_angle_rad):.1f} deg of the current reference, '
            f'got {offset * 1e3:.1f} mm and {math.degrees(angle):.1f} deg')


def _check_workspace(path: TimedPath, limits: PathLimits) -> None:
    if limits.workspace_min_m is None or limits.workspace_max_m is None:
        return
    lo, hi = np.array(limits.workspace_min_m), np.array(limits.workspace_max_m)
    pos = path.poses[:, :3, 3]
    outside = np.any((pos < lo) | (pos > hi), axis=1)
    if np.any(outside):
        i = int(np.argmax(outside))
        raise PathRejectedError(
            f'workspace: expected poses inside [{lo.tolist()}, {hi.tolist()}] m, got pose {i} '
            f'at {np.round(pos[i], 4).tolist()} m')


class ReachCheck:
    """IK along a path from a start configuration, a few samples at a time (check 6).

    A real-time caller spreads the check over its cycles (:meth:`advance` with a budget of
    samples per cycle); :func:`check_reachable` runs it to the end at once.

    Args:
        path: The path.
        ik: IK solver.
        q_start: Joint configuration the path starts from (the IK seed), rad.
        step_s: Time between two samples, s.
        max_solves: IK iterations allowed per sample.
    """

    def __init__(self, path: TimedPath, ik: IKLike, q_start: ArrayLike, step_s: float,
                 max_solves: int = 40) -> None:
        self.path = path
        self.ik = ik
        self.q = np.array(q_start, dtype=np.float64)
        self.step_s = as_float('reach_check_step_s', step_s, positive=True)
        self.max_solves = int(max_solves)
        self.count = max(1, int(math.ceil(path.duration_s / self.step_s))) + 1
        self.next = 0

    @property
    def done(self) -> bool:
        """True once every sample converged."""
        return self.next >= self.count

    def advance(self, samples: int | None = None) -> bool:
        """Check up to ``samples`` more samples (None: all); True when the path is done.

        Raises:
            PathRejectedError: When a sample does not converge (unreachable, or outside the
                limits).
        """
        stop = self.count if samples is None else min(self.count, self.next + max(1, samples))
        while self.next < stop:
            t = min(self.path.duration_s, self.next * self.step_s)
            target = self.path.sample(t).pose
            for _ in range(self.max_solves):
                result = self.ik.solve(target, self.q)
                self.q = np.asarray(result.q, dtype=np.float64)
                if result.converged:
                    break
            else:
                p = np.round(target[:3, 3], 4).tolist()
                raise PathRejectedError(
                    'reachable: expected IK to converge inside the joint limits along the '
                    f'path, got none at t = {t:.3f} s (position {p} m)')
            self.next += 1
        return self.done


def check_reachable(path: TimedPath, ik: IKLike, q_start: Array, step_s: float,
                    max_solves: int = 40) -> Array:
    """IK along the path from ``q_start``; return the joint configuration at its end.

    Raises:
        PathRejectedError: When a sample does not converge (unreachable, or outside the limits).
    """
    check = ReachCheck(path, ik, q_start, step_s, max_solves)
    check.advance()
    return check.q


def validate_path(frame_id: str, times_s: ArrayLike, poses: Sequence[ArrayLike] | ArrayLike,
                  limits: PathLimits, *, current_pose: ArrayLike, ik: IKLike | None = None,
                  q_current: ArrayLike | None = None, interpolation: str = 'cubic') -> TimedPath:
    """Check a received path (module docstring) and return it as a :class:`TimedPath`.

    Args:
        frame_id: ``header.frame_id`` of the message.
        times_s: Stamp of each pose, s (any origin).
        poses: ``base_T_tool0`` of each pose.
        limits: The limits.
        current_pose: The controller's current reference ``base_T_tool0``.
        ik: IK solver for the reachability check (``None``: skipped).
        q_current: Current joint configuration (IK seed; required with ``ik``).
        interpolation: ``'cubic'`` or ``'linear'``.

    Returns:
        The accepted path.

    Raises:
        PathRejectedError: With the reason.
    """
    if frame_id != limits.base_frame:
        raise PathRejectedError(
            f'frame: expected frame_id {limits.base_frame!r}, got {frame_id!r}')
    n = len(poses) if isinstance(poses, Sequence) else int(np.shape(poses)[0])
    if n < 2 or n > limits.max_poses:
        raise PathRejectedError(f'poses: expected 2 to {limits.max_poses} poses, got {n}')
    try:
        path = TimedPath(times_s, poses, interpolation=interpolation)
    except InputError as exc:
        raise PathRejectedError(f'time: {exc}') from exc
    _check_start(path, np.asarray(current_pose, dtype=np.float64), limits)
    lin, ang = path.peak_speeds()
    if lin > limits.max_speed_m_s or ang > limits.max_angular_speed_rad_s:
        raise PathRejectedError(
            f'speed: expected at most {limits.max_speed_m_s:.4g} m/s and '
            f'{limits.max_angular_speed_rad_s:.4g} rad/s, got {lin:.4g} m/s and {ang:.4g} rad/s')
    _check_workspace(path, limits)
    if ik is not None:
        require(q_current is not None, InputError,
                'q_current: expected the joint configuration for the reachability check')
        check_reachable(path, ik, np.asarray(q_current, dtype=np.float64),
                        limits.reach_check_step_s)
    return path
