"""Reference implementation of :class:`dobhsmic.core.hsmic.HsmicController`: the numpy form.

The controller's per-cycle arithmetic as it was before the compiled kernel
(:mod:`dobhsmic.core.hsmic_kernel`): ``test/test_hsmic_kernel.py`` runs both on the same
inputs and compares every output and state to 1e-12.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray
import pinocchio as pin
from scipy.linalg import lapack

from dobhsmic.core.config import ControllerConfig
from dobhsmic.core.force_controller import (
    CartesianModel,
    CartesianState,
    ControllerStep,
    ReferenceLike,
    check_wrench,
    with_desired_wrench,
)
from dobhsmic.core.gains import HsmicGains
from dobhsmic.core.hsmic import linear_stage_matrix, solve_spd, switching

Array = NDArray[np.float64]
_dposv = lapack.dposv


class ReferenceHsmic:
    """The numpy implementation of one HSMIC cycle (the reference of the kernel)."""

    def __init__(self, config: ControllerConfig) -> None:
        self.config = config
        g: HsmicGains = config.gain_set.hsmic
        self.gains = g
        self._u = config.gain_set.unit_scale()
        self._S = np.array(g.selection)
        self._c1 = np.array(g.c1)
        self._c2 = np.array(g.c2)
        self._a = np.array(g.a)
        self._d = np.array(g.d)
        self._eps = g.epsilon
        self._phi = np.array(g.boundary_layer)
        self.k_pz, self.k_vz, self.k_fz = g.compensator_gains()
        self._ff = np.ones(6) if config.force_dims_feedforward else self._S
        self._has_phi = bool(np.any(self._phi > 0.0))
        self._G = linear_stage_matrix(g, self._u, self._ff, np.array(config.desired_wrench_tool0))
        self._one = np.ones(1)
        self._rhs = np.empty((6, 7), order='F')
        self._dt_over_u = config.dt_s / self._u
        self._inv_u = 1.0 / self._u
        self._u_col = self._u[:, None].copy()
        self._limit = config.startup.speed_limit_si() * self._u
        self._dt = config.dt_s
        self._half_dt = 0.5 * config.dt_s
        self._startup = config.startup
        self._delay_s = config.startup.engage_delay_s
        self._ramp_s = config.startup.ramp_s
        self._neg_limit = -self._limit
        self.z = np.zeros(6)
        self.w = np.zeros(6)

    def reset(self) -> None:
        """Zero the compensator state z and the adjustment velocity state."""
        self.z = np.zeros(6)
        self.w = np.zeros(6)

    def set_desired_wrench(self, wrench_tool0: ArrayLike) -> None:
        """Change F_d from the next cycle on; ``z`` and the adjustment velocity are kept.

        Args:
            wrench_tool0: Desired wrench ON the robot in tool0 (6,), N and N m.

        Raises:
            ConfigError: When the wrench is not 6 finite numbers.
        """
        self.config = with_desired_wrench(self.config, wrench_tool0)
        self._G = linear_stage_matrix(self.gains, self._u, self._ff,
                                      np.array(self.config.desired_wrench_tool0))

    def update(self, t_s: float, measured: CartesianState, reference: ReferenceLike,
               wrench_tool0: Array, dyn: CartesianModel) -> ControllerStep:
        """One control cycle (see the module docstring).

        Steps 1-4 are linear in ``[err, xdot, xdot_d, xddot_d, F_hat, z, 1]`` with constant
        diagonal coefficients, so they are evaluated as one matrix product (built once by
        :func:`linear_stage_matrix`; ``test_hsmic.py`` checks it against
        :func:`hsmic_equations`, the term-by-term form).

        Args:
            t_s: Time since motion start.
            measured: Measured tool0 pose and twist.
            reference: Desired tool0 pose, twist and acceleration.
            wrench_tool0: External wrench estimate ON the robot in tool0 (N, N m).
            dyn: Cartesian dynamics (M_x, C_x in SI).

        Returns:
            X_A in SI (tool0) and diagnostics.

        Raises:
            InputError: On a non-finite or wrongly sized wrench.
        """
        f_hat = check_wrench(wrench_tool0)
        if t_s >= self._delay_s and t_s - self._delay_s >= self._ramp_s:
            phase, ramp = 'active', 1.0          # StartupConfig.phase, inlined for this case
        else:
            phase, ramp = self._startup.phase(t_s)
        if phase == 'waiting':
            self.reset()
        z = self.z
        # Step 1 input x = [err, xdot, xdot_d, xddot_d, F_hat, z, 1] (SI), with the pose error
        # of pose_error_tool0: [R_d^T (p - p_d), log3(R_d^T R)].
        # The measured twist (actual tool0 axes) is rotated into the desired tool0 axes by
        # R_rel = R_d^T R, the axes of e, of the reference twist and of the offset.
        pose_d, pose = reference.pose, measured.pose
        rdt = pose_d[:3, :3].T
        r_rel = rdt.dot(pose[:3, :3])
        twist = measured.twist_tool0
        x = np.concatenate((rdt.dot(pose[:3, 3] - pose_d[:3, 3]), pin.log3(r_rel),
                            r_rel.dot(twist[:3]), r_rel.dot(twist[3:]),
                            reference.twist_tool0, reference.accel_tool0, f_hat, z, self._one))
        y = self._G.dot(x)
        z_dot, s, v_eq_rel, a_eq_rel, e_f = y[0:6], y[6:12], y[12:18], y[18:24], y[24:30]
        if phase == 'waiting':
            return ControllerStep(np.zeros(6), e_f, s, z.copy(), phase)
        # Step 5/6 in controller units (M_u = U M_x U^-1, C_u = U C_x U^-1):
        #   f0 = a_eq_rel + K (v_eq_rel - w) - M_u^-1 (D s + eps sgn(s)), K = M_u^-1 C_u,
        # with M_u^-1 b = U M_x^-1 (U^-1 b): one SPD solve of M_x, rows scaled by U after.
        sw = np.sign(s) if not self._has_phi else switching(s, self._phi)
        rhs = self._rhs
        rhs[:, 0] = (self._d * s + self._eps * sw) * self._inv_u
        rhs[:, 1:] = dyn.C_x * self._inv_u
        _, sol, info = _dposv(dyn.M_x, rhs)                 # M_x^-1 [U^-1 drive, C_x U^-1]
        if info != 0:
            solve_spd(dyn.M_x, rhs)                         # raises the InputError
        sol = sol * self._u_col
        kmat = sol[:, 1:]
        w = self.w
        f0 = a_eq_rel + kmat.dot(v_eq_rel - w) - sol[:, 0]
        # Heun on the linear ODE: w+ = w + dT (f0 + f1) / 2 with f1 = f0 - dT K f0.
        dt = self._dt
        w_new = w + dt * (f0 - self._half_dt * kmat.dot(f0))
        # Step 7: start-up / safety limit on the adjustment velocity (the state itself).
        if ramp == 1.0:
            w_new = np.minimum(np.maximum(w_new, self._neg_limit), self._limit)
        else:
            limit = ramp * self._limit
            w_new = np.minimum(np.maximum(w_new, -limit), limit)
        self.w = w_new
        # Step 8.
        self.z = z + dt * z_dot
        return ControllerStep(w_new * self._dt_over_u, e_f, s, z, phase)
