"""A bumpless take-over: the reference blends from the one it replaces into a new path.

When a new path takes over (a ``nav_msgs/Path`` replacing the line, a stream's first
setpoint), the old reference ``(p_o, R_o, v_o, w_o)`` and the new one ``(p_n, R_n, v_n, w_n)``
differ at the take-over time ``tau_b`` by a pose (up to the path checks' start tolerance) and
a velocity. :class:`ReferenceBlend` adds to the new reference a correction that starts at
that difference and vanishes with zero velocity after ``duration_s`` (cubic Hermite in
``s = (tau - tau_b) / T``, ``h(s) = 2 s^3 - 3 s^2 + 1``, ``g(s) = s^3 - 2 s^2 + s``):

    c(tau) = delta h(s) + dv T g(s),    delta = [p_o - p_n; log3(R_o R_n^T)],
    dv = [v_o - v_n; w_o - w_n]   (base frame),
    p = p_n + c_p,  R = exp3(c_R) R_n.

So at ``tau_b`` pose and velocity are the old reference's (no step in the command, no step
in the feed-forward velocity the impedance axes see), and from ``tau_b + T`` on the new path
is followed exactly. The linear velocity and acceleration are exact; the angular velocity is
exact (left Jacobian of ``exp3``) and the angular acceleration is first order in the
rotation correction (at most the start tolerance, 0.05 rad by default).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
import pinocchio as pin

from dobhsmic.core.errors import as_float
from dobhsmic.core.trajectory import CartesianReference

Array = NDArray[np.float64]
BLEND_S = 0.5
"""Default length of a take-over blend, s."""


def _base_motion(ref: CartesianReference) -> tuple[Array, Array]:
    """Linear and angular velocity of ``ref`` in the base frame."""
    rot = ref.pose[:3, :3]
    return rot @ ref.twist_tool0[:3], rot @ ref.twist_tool0[3:]


@dataclass(frozen=True)
class ReferenceBlend:
    """Correction from an old reference into a new one (module docstring).

    Attributes:
        start_s: Take-over time ``tau_b`` (reference time), s.
        duration_s: Blend length ``T``, s.
        delta: Pose difference old - new at ``tau_b`` (6,: base position m, rotation rad).
        dv: Velocity difference old - new at ``tau_b`` (6,: base frame, m/s and rad/s).
    """

    start_s: float
    duration_s: float
    delta: Array
    dv: Array

    @classmethod
    def between(cls, old: CartesianReference, new: CartesianReference, start_s: float,
                duration_s: float = BLEND_S) -> ReferenceBlend:
        """The blend that starts at ``old`` when ``new`` takes over at ``start_s``."""
        duration = as_float('blend_s', duration_s, positive=True)
        v_o, w_o = _base_motion(old)
        v_n, w_n = _base_motion(new)
        rot = np.asarray(pin.log3(old.pose[:3, :3] @ new.pose[:3, :3].T), dtype=np.float64)
        delta = np.concatenate([old.pose[:3, 3] - new.pose[:3, 3], rot])
        return cls(float(start_s), duration, delta, np.concatenate([v_o - v_n, w_o - w_n]))

    def active(self, tau_s: float) -> bool:
        """True while the correction is not zero."""
        return self.start_s <= tau_s < self.start_s + self.duration_s

    def _correction(self, tau_s: float) -> tuple[Array, Array, Array]:
        big_t = self.duration_s
        s = (float(tau_s) - self.start_s) / big_t
        s2, s3 = s * s, s * s * s
        c = self.delta * (2 * s3 - 3 * s2 + 1) + self.dv * big_t * (s3 - 2 * s2 + s)
        dc = self.delta * (6 * s2 - 6 * s) / big_t + self.dv * (3 * s2 - 4 * s + 1)
        ddc = self.delta * (12 * s - 6) / (big_t * big_t) + self.dv * (6 * s - 4) / big_t
        return c, dc, ddc

    def apply(self, new: CartesianReference, tau_s: float) -> CartesianReference:
        """``new`` (sampled at ``tau_s``) with the correction of ``tau_s`` added."""
        if not self.active(tau_s):
            return new
        c, dc, ddc = self._correction(tau_s)
        r_n = new.pose[:3, :3]
        corr = np.asarray(pin.exp3(c[3:]), dtype=np.float64)
        rot = corr @ r_n
        pose = np.eye(4)
        pose[:3, :3] = rot
        pose[:3, 3] = new.pose[:3, 3] + c[:3]
        v_n, w_n = _base_motion(new)
        jl = np.asarray(pin.Jexp3(c[3:]), dtype=np.float64).T   # left Jacobian of exp3
        v_w = v_n + dc[:3]
        w_w = corr @ w_n + jl @ dc[3:]
        v_b, w_b = rot.T @ v_w, rot.T @ w_w
        # a_w of the new path from its body acceleration, then d/dt (R^T v_w).
        w_nb = new.twist_tool0[3:]
        a_nw = r_n @ (new.accel_tool0[:3] + np.cross(w_nb, new.twist_tool0[:3]))
        a_b = rot.T @ (a_nw + ddc[:3]) - np.cross(w_b, v_b)
        alpha_b = new.accel_tool0[3:] + rot.T @ (jl @ ddc[3:])
        return CartesianReference(pose, np.concatenate([v_b, w_b]),
                                  np.concatenate([a_b, alpha_b]))
