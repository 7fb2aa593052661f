"""Bounds of the commanded tool pose relative to the MEASURED pose and the previous command.

The force limit of the pipeline acts on the wrench *estimate*; this guard does not rely on
it. Whatever the controller, the reference or a late loop asks for, the commanded tool0 pose
``T_cmd = T_d (+) offset`` (:func:`dobhsmic.core.force_controller.apply_offset_tool0`) is
limited, in the desired tool0 axes, to

- a **lead** over the measured pose ``T_m`` (forward kinematics of the measured joints):
  along the pressing direction (tool0 +Z when the desired fz is < 0, -Z when > 0) at most
  ``max_press_lead_m``; along every other translation at most ``max_lateral_lead_m``; in
  rotation ``|log3(R_m^T R_cmd)| <= max_lead_rot_rad``;
- a **rate**: the commanded position moves at most ``max_command_speed_m_s * dt`` per cycle
  (``dt`` from the stamps) from the previous command.

Why this bounds the force: a position-controlled arm presses the workpiece by what its
command leads the tool. With the lead along the pressing direction bounded by ``L``, a
stale or stopped loop (its last command held by the drive) can add at most ``k_c L`` to the
contact force it had when the tool was last measured (``k_c`` the contact stiffness along
the tool axis), and a late loop at most ``k_c (L + v_max t_late)``. The default
``L = 1 mm`` gives 20 N on the 20 kN/m workpiece of the experiments (50 N on a 50 kN/m one):
from the -40 N set point plus the +-3 N band, far below the 150 N force limit. In normal
operation the lead is the servo lag, about ``v tau_servo`` = 10 mm/s x 8 ms = 0.08 mm, so the
bound does not act. The limited offset is returned (the accumulated offset never winds up
beyond the bound).
"""

from __future__ import annotations

from dataclasses import dataclass
import math
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray
import pinocchio as pin

from dobhsmic.core.errors import as_float

Array = NDArray[np.float64]


@dataclass(frozen=True)
class CommandBounds:
    """The bounds of :class:`CommandGuard` (module docstring for the choice).

    Attributes:
        max_press_lead_m: Lead over the measured pose along the pressing direction (> 0), m.
        max_lateral_lead_m: Lead along the other translations (> 0), m.
        max_lead_rot_rad: Rotational lead (> 0), rad.
        max_command_speed_m_s: Speed of the commanded position (> 0), m/s.
    """

    max_press_lead_m: float = 0.001
    max_lateral_lead_m: float = 0.003
    max_lead_rot_rad: float = 0.02
    max_command_speed_m_s: float = 0.05

    def __post_init__(self) -> None:
        for name in ('max_press_lead_m', 'max_lateral_lead_m', 'max_lead_rot_rad',
                     'max_command_speed_m_s'):
            as_float(name, getattr(self, name), positive=True)


class GuardResult(NamedTuple):
    """Result of :meth:`CommandGuard.limit`.

    Attributes:
        offset_tool0: The (possibly limited) offset (6,), SI, desired tool0 axes.
        lead_limited: The lead bound acted.
        rate_limited: The rate bound acted.
        lead_m: The lead of the returned command over the measured pose (3,), m, desired axes.
    """

    offset_tool0: Array
    lead_limited: bool
    rate_limited: bool
    lead_m: Array


class CommandGuard:
    """Limits the offset so the command respects :class:`CommandBounds` (module docstring).

    Args:
        bounds: The bounds.
        desired_fz_n: Desired tool0 fz (its sign gives the pressing direction), N.
    """

    def __init__(self, bounds: CommandBounds, desired_fz_n: float) -> None:
        self.bounds = bounds
        self.set_desired_fz(desired_fz_n)

    def set_desired_fz(self, desired_fz_n: float) -> None:
        """Set the pressing direction from the desired fz (< 0: +Z, > 0: -Z, 0: none)."""
        b = self.bounds
        lat, press = b.max_lateral_lead_m, b.max_press_lead_m
        upper = [lat, lat, lat]
        lower = [-lat, -lat, -lat]
        if desired_fz_n < 0.0:      # pressing along +Z; retracting (-Z) is not bounded
            upper[2], lower[2] = press, -math.inf
        elif desired_fz_n > 0.0:    # pulling: pressing along -Z
            upper[2], lower[2] = math.inf, -press
        self._upper = upper
        self._lower = lower
        self._cos_rot = math.cos(b.max_lead_rot_rad)

    def limit(self, reference_pose: Array, offset_tool0: Array, measured_pose: Array,
              previous_pose: Array | None, dt_s: float,
              pose_command: Array | None = None) -> GuardResult:
        """Limit ``offset_tool0`` (module docstring).

        Args:
            reference_pose: ``T_d`` (4, 4), base frame.
            offset_tool0: Requested offset (6,), SI, desired tool0 axes.
            measured_pose: ``T_m`` (4, 4), forward kinematics of the measured joints.
            previous_pose: The previous commanded pose (4, 4), or None (no rate bound).
            dt_s: Time since the previous command, s.
            pose_command: ``T_d (+) offset_tool0`` if the caller has it (saves its cost).

        Returns:
            The limited offset and what acted (``offset_tool0`` itself when nothing did).
        """
        rot_d = reference_pose[:3, :3]
        rot_dt = rot_d.T
        base = rot_dt.dot(reference_pose[:3, 3] - measured_pose[:3, 3])  # T_d - T_m, desired
        pos = offset_tool0[:3]
        rate_limited = False
        if previous_pose is not None:  # first the rate, then the lead (the safety bound)
            step = rot_dt.dot(reference_pose[:3, 3] - previous_pose[:3, 3]) + pos  # desired
            norm = math.sqrt(float(step.dot(step)))
            max_step = self.bounds.max_command_speed_m_s * max(dt_s, 0.0)
            if norm > max_step:
                pos = pos - step * (1.0 - max_step / norm)
                rate_limited = True
        lead = (base + pos).tolist()
        lead_limited = False
        for i in range(3):
            v = lead[i]
            if v > self._upper[i]:
                lead[i], lead_limited = self._upper[i], True
            elif v < self._lower[i]:
                lead[i], lead_limited = self._lower[i], True
        if lead_limited:
            pos = np.array(lead) - base
        rot = offset_tool0[3:]
        rot_cmd = (pose_command[:3, :3] if pose_command is not None
                   else rot_d.dot(pin.exp3(rot)))
        rot_m = measured_pose[:3, :3]
        # cos(angle of R_m^T R_cmd) = (trace - 1) / 2: the cheap test; log3 only if it fails.
        if (float(np.vdot(rot_m, rot_cmd)) - 1.0) * 0.5 < self._cos_rot:
            lead_rot = pin.log3(rot_m.T.dot(rot_cmd))
            angle = math.sqrt(float(lead_rot.dot(lead_rot)))
            if angle > self.bounds.max_lead_rot_rad:
                limited = rot_m.dot(pin.exp3(lead_rot * (self.bounds.max_lead_rot_rad / angle)))
                rot = pin.log3(rot_dt.dot(limited))
                lead_limited = True
        if not lead_limited and not rate_limited:
            return GuardResult(offset_tool0, False, False, base + pos)
        return GuardResult(np.concatenate((pos, rot)), lead_limited, rate_limited, base + pos)
