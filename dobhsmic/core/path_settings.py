"""Settings of paths taken from topics (the controller node's ``path.*`` parameters).

The checks' limits are :class:`dobhsmic.core.path_validation.PathLimits` (whose defaults
are the ones used here); the rest says how a path is played
(:class:`dobhsmic.core.path_reference.PathReference`) and when it may start.
"""

from __future__ import annotations

from dataclasses import dataclass

from dobhsmic.core.errors import ConfigError, as_float, require
from dobhsmic.core.path_blend import BLEND_S
from dobhsmic.core.path_reference import STOP_S
from dobhsmic.core.path_validation import PathLimits

DEFAULT_BASE_FRAME = 'base_link'
"""``base_frame`` default (with an arm YAML: the default means the arm's base frame)."""


@dataclass(frozen=True)
class PathInputSettings:
    """How paths from topics are checked and played.

    Attributes:
        enabled: Subscribe ``~/path`` and ``~/setpoint`` (and serve ``~/stop_path``).
        base_frame: Required ``header.frame_id`` of paths and setpoints.
        max_speed_m_s: Translational speed limit of a path, m/s.
        max_angular_speed_rad_s: Angular speed limit, rad/s.
        max_start_offset_m: Largest distance of a path's first pose from the current
            reference, m.
        max_start_angle_rad: Largest rotation of a path's first pose from the current
            reference, rad.
        workspace_min_m: Lower corner of the allowed box in the base frame (``()``: no box), m.
        workspace_max_m: Upper corner of the allowed box (``()``: no box), m.
        check_reachable: Check IK along a path before following it.
        reach_check_step_s: Time between two reachability samples, s.
        reach_checks_per_cycle: Reachability samples per control cycle with
            ``input_sync: latest`` (the check is spread over cycles; 0 = all at once); in
            lockstep the whole check runs in the cycle that receives the path.
        max_poses: Largest number of poses in one ``nav_msgs/Path``.
        max_lateness_s: A path whose first stamp is older than this when it arrives is
            rejected; a later one starts at its first stamp, s.
        stop_s: Deceleration time of ``~/stop_path``, s.
        blend_s: Length of the blend from the current reference into a new path, s.
    """

    enabled: bool = True
    base_frame: str = DEFAULT_BASE_FRAME
    max_speed_m_s: float = PathLimits.max_speed_m_s
    max_angular_speed_rad_s: float = PathLimits.max_angular_speed_rad_s
    max_start_offset_m: float = PathLimits.max_start_offset_m
    max_start_angle_rad: float = PathLimits.max_start_angle_rad
    workspace_min_m: tuple[float, ...] = ()
    workspace_max_m: tuple[float, ...] = ()
    check_reachable: bool = True
    reach_check_step_s: float = PathLimits.reach_check_step_s
    reach_checks_per_cycle: int = 4
    max_poses: int = PathLimits.max_poses
    max_lateness_s: float = 0.05
    stop_s: float = STOP_S
    blend_s: float = BLEND_S

    def __post_init__(self) -> None:
        for name in ('workspace_min_m', 'workspace_max_m'):
            size = len(getattr(self, name))
            require(size in (0, 3), ConfigError,
                    f'path.{name}: expected 0 or 3 values, got {size}')
        require(self.reach_checks_per_cycle >= 0, ConfigError,
                f'path.reach_checks_per_cycle: expected >= 0, got {self.reach_checks_per_cycle}')
        require(self.max_poses >= 2, ConfigError,
                f'path.max_poses: expected >= 2, got {self.max_poses}')
        as_float('path.max_lateness_s', self.max_lateness_s, non_negative=True)
        as_float('path.stop_s', self.stop_s, positive=True)
        as_float('path.blend_s', self.blend_s, positive=True)
        self.limits()   # the limits' own checks

    def limits(self, base_frame: str | None = None) -> PathLimits:
        """The checks' limits (``base_frame``: the resolved frame, default the setting)."""
        box_min = tuple(self.workspace_min_m) if self.workspace_min_m else None
        box_max = tuple(self.workspace_max_m) if self.workspace_max_m else None
        return PathLimits(
            base_frame=base_frame or self.base_frame, max_speed_m_s=self.max_speed_m_s,
            max_angular_speed_rad_s=self.max_angular_speed_rad_s,
            max_start_offset_m=self.max_start_offset_m,
            max_start_angle_rad=self.max_start_angle_rad,
            workspace_min_m=box_min,   # type: ignore[arg-type]  # 3 values, checked above
            workspace_max_m=box_max,   # type: ignore[arg-type]
            reach_check_step_s=self.reach_check_step_s, max_poses=self.max_poses)


def resolve_base_frame(base_frame: str, arm: str) -> str:
    """``path.base_frame``; its default with an arm YAML means the arm's base frame."""
    if base_frame != DEFAULT_BASE_FRAME or not arm:
        return base_frame
    from dobhsmic.core.arm_config import ArmConfig

    return ArmConfig.load(arm).base_frame or base_frame
