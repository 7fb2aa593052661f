"""Run-time checks of a force-controlled procedure pass (iterative compensation).

:class:`ContactSafety` is what every sample of a contact pass (and of the moves between
passes) must satisfy; :meth:`ContactSafety.violation` returns the first broken check as an
"expected X, got Y" reason, or None:

* joint positions inside the model's range minus ``position_margin_rad``;
* joint speeds (the measured velocity signal) below ``speed_fraction`` of the URDF limits;
* efforts below ``effort_fraction`` of the effort limits;
* the tool0 origin inside the ``workspace`` box (base frame), when one is given;
* the force magnitude of the F/T sensor and of the observer estimate below
  ``force_limit_n`` (an unexpected contact, a diverging controller).

The force controller has its own force-limit back-off (``safety.force_limit_n`` of the
controller); this check is the procedure's, independent of the observer alone, and stops
the procedure.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from dobhsmic.core.dynamics import RobotDynamics
from dobhsmic.core.errors import ConfigError, as_float, require
from dobhsmic.core.identification.limits import WorkspaceBox
from dobhsmic.core.identification.robot_interface import JointSample

Array = NDArray[np.float64]


@dataclass(frozen=True)
class ContactSafety:
    """Limits of a contact pass (module docstring).

    Attributes:
        force_limit_n: Largest |F| of the sensor and of the observer estimate, N.
        workspace: Box the tool0 origin must stay in (base frame), or None.
        position_margin_rad: Distance kept from each joint limit, rad.
        speed_fraction: Fraction of the joint speed limits the measured speed may reach.
        effort_fraction: Fraction of the effort limits the measured effort may reach.
    """

    force_limit_n: float = 50.0
    workspace: WorkspaceBox | None = None
    position_margin_rad: float = 0.02
    speed_fraction: float = 0.5
    effort_fraction: float = 0.95

    def __post_init__(self) -> None:
        as_float('safety.force_limit_n', self.force_limit_n, positive=True)
        as_float('safety.position_margin_rad', self.position_margin_rad, non_negative=True)
        for name in ('speed_fraction', 'effort_fraction'):
            value = as_float(f'safety.{name}', getattr(self, name), positive=True)
            require(value <= 1.0, ConfigError,
                    f'safety.{name}: expected a value in (0, 1], got {value}')

    def violation(self, dynamics: RobotDynamics, sample: JointSample, tool_position_m: Array,
                  wrench_observer_tool0: Array, wrench_sensor_tool0: Array) -> str | None:
        """The first failed check of one sample, or None (module docstring)."""
        names = dynamics.joint_names
        q, dq, tau = sample.q_rad, sample.dq_rad_s, sample.tau_nm
        values = np.concatenate([q, dq, tau, wrench_observer_tool0, wrench_sensor_tool0])
        if not np.all(np.isfinite(values)):
            return 'sample: expected finite joint values and wrenches, got NaN or Inf'
        low = dynamics.lower_rad + self.position_margin_rad
        high = dynamics.upper_rad - self.position_margin_rad
        bad = np.flatnonzero((q < low) | (q > high))
        if bad.size:
            j = int(bad[0])
            return (f'{names[j]} position: expected within [{low[j]:.4g}, {high[j]:.4g}] rad, '
                    f'got {q[j]:.4g} rad')
        return (_first_above(names, 'speed', 'dq', dq,
                             self.speed_fraction * dynamics.velocity_limit_rad_s, 'rad/s')
                or _first_above(names, 'effort', 'tau', tau,
                                self.effort_fraction * dynamics.effort_limit_nm, 'N m')
                or self._cartesian(tool_position_m, wrench_observer_tool0,
                                   wrench_sensor_tool0))

    def _cartesian(self, tool_position_m: Array, wrench_observer_tool0: Array,
                   wrench_sensor_tool0: Array) -> str | None:
        box = self.workspace
        if box is not None:
            p = np.asarray(tool_position_m, dtype=np.float64)
            lo, hi = np.asarray(box.lower_m), np.asarray(box.upper_m)
            if np.any(p < lo) or np.any(p > hi):
                return (f'tool position: expected inside the workspace box {lo.tolist()} .. '
                        f'{hi.tolist()} m, got {np.round(p, 4).tolist()} m')
        for what, wrench in (('F/T sensor', wrench_sensor_tool0),
                             ('observer', wrench_observer_tool0)):
            force = float(np.linalg.norm(wrench[:3]))
            if force > self.force_limit_n:
                return (f'{what} force: expected |F| <= {self.force_limit_n:g} N, got '
                        f'{force:.4g} N')
        return None


def _first_above(names: Sequence[str], what: str, symbol: str, values: Array,
                 limit: Array, unit: str) -> str | None:
    """The first joint whose ``|values|`` exceeds ``limit``, as a reason, or None."""
    bad = np.flatnonzero(np.abs(values) > limit)
    if not bad.size:
        return None
    j = int(bad[0])
    return (f'{names[j]} {what}: expected |{symbol}| <= {limit[j]:.4g} {unit}, got '
            f'{values[j]:.4g} {unit}')
