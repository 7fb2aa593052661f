"""Settings of the pipeline's supervision: holds and resumes, estimate checks, command bounds.

One frozen dataclass, :class:`SupervisionConfig`, with every default and its reason; the
controller node maps its ``supervision.*`` parameters onto it, the in-process runner uses
the defaults. What each setting does is described where it acts:
:mod:`dobhsmic.core.reference_clock` (holds, resumes, re-engage),
:mod:`dobhsmic.core.force_guard` (estimate jumps, restarted wrench source),
:mod:`dobhsmic.core.command_guard` (lead and rate of the command relative to the measured
pose, and why it bounds the force), :mod:`dobhsmic.core.pipeline` (back-off distance).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, fields
from typing import Any

from dobhsmic.core.command_guard import CommandBounds
from dobhsmic.core.errors import ConfigError, as_float


@dataclass(frozen=True)
class SupervisionConfig:
    """Supervision settings (module docstring).

    Attributes:
        reengage_after_s: A hold at least this long re-anchors and re-engages on resume
            (0.25 s: shorter hiccups, such as late inputs of a loaded machine, continue in
            place with the controller state kept), s.
        resume_ramp_s: Rate ramp of the reference and replayed controller ramp after a
            re-engage (0.5 s, like a short start-up), s.
        max_estimate_step_n: Largest plausible change of the estimated fz per 1 ms sample
            (25 N: an observer with K_I <= 10 1/s moves far less; see force_guard), N.
        jump_settle_s: Quiet time required after an implausible jump, s.
        wrench_settle_s: Time a restarted wrench source gets before the loop resumes (1 s:
            a restarted observer's residual reaches 99 % for K_I >= 5 1/s), s.
        wrench_gap_s: A wrench stream interrupted longer than this counts as restarted (0.5
            s: a restarted observer process is away for seconds, a stalled one (whose
            residual is kept) shorter; shorter gaps are stale-input holds), s.
        max_press_lead_m: Lead of the command over the measured pose along the pressing
            direction (1 mm = 20 N on the 20 kN/m workpiece; see command_guard), m.
        max_lateral_lead_m: Lead along the other translations (3 mm: the servo lag at the
            speed bound, with margin; on a surface inclined by up to 18 deg at most 1 mm
            along its normal), m.
        max_lead_rot_rad: Rotational lead (0.02 rad: 1 mm at 50 mm from tool0), rad.
        max_command_speed_m_s: Speed of the commanded position, path plus adjustment (50
            mm/s, 5x the planned speeds: a resumed or late loop cannot jump to catch up),
            m/s.
        backoff_distance_m: The back-off retracts this far along the pressing direction, then
            holds until ``~/reset``, m.
        report_throttle_s: Reminder period of a steady hold, s.
    """

    reengage_after_s: float = 0.25
    resume_ramp_s: float = 0.5
    max_estimate_step_n: float = 25.0
    jump_settle_s: float = 0.2
    wrench_settle_s: float = 1.0
    wrench_gap_s: float = 0.5
    max_press_lead_m: float = 0.001
    max_lateral_lead_m: float = 0.003
    max_lead_rot_rad: float = 0.02
    max_command_speed_m_s: float = 0.05
    backoff_distance_m: float = 0.01
    report_throttle_s: float = 1.0

    def __post_init__(self) -> None:
        for f in fields(self):
            value = as_float(f.name, getattr(self, f.name),
                             non_negative=f.name in ('jump_settle_s', 'wrench_settle_s'),
                             positive=f.name not in ('jump_settle_s', 'wrench_settle_s'))
            object.__setattr__(self, f.name, value)

    @property
    def bounds(self) -> CommandBounds:
        """The command bounds of :class:`dobhsmic.core.command_guard.CommandGuard`."""
        return CommandBounds(self.max_press_lead_m, self.max_lateral_lead_m,
                             self.max_lead_rot_rad, self.max_command_speed_m_s)

    @classmethod
    def from_mapping(cls, values: Mapping[str, Any]) -> SupervisionConfig:
        """Build from ``{field: value}`` (unknown keys raise :class:`ConfigError`)."""
        known = {f.name for f in fields(cls)}
        unknown = sorted(set(values) - known)
        if unknown:
            raise ConfigError(f'supervision: expected keys among {sorted(known)}, got '
                              f'{unknown}')
        return cls(**dict(values))
