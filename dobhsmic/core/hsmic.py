"""Hybrid sliding-mode impedance controller (paper eqs. 15-31).

Frames. Everything is expressed in ``tool0`` (local, Pinocchio ``LOCAL``): the measured
twist is ``J_local dq``; the reference twist/acceleration are the desired tool0 frame's own;
the pose error is ``[R_d^T (p - p_d), log3(R_d^T R)]`` (position difference in the desired
tool0 axes and the rotation vector of ``R_d^T R``; this equals ``log6(T_d^-1 T)`` to first
order and keeps translations and rotations unit-separable); ``F_hat`` is the estimated
external wrench ON the robot in tool0. The output ``X_A`` is a tool0 pose increment that
:class:`dobhsmic.core.pipeline.ForceControlPipeline` accumulates into the commanded offset
(``T_cmd = T_d (+) offset``). Only ``e``, ``e_dot`` and ``e_I_dot = xdot - S xdot_d`` enter
eqs. 17-18; ``e_I`` itself never appears.

Sign. DESIGN.md wrenches act ON the robot (pressing gives fz < 0, desired -40 N). The
paper's ``F_e`` in eqs. 13-17 is the force the robot exerts on the environment, so with
``F_d`` and ``F_hat`` both on the robot::

    e_f = F_e - (I - S) F_d  ->  e_f = (I - S) F_d - F_hat.

Check along Z (S_z = 0, paper set in mm): eq. 21 gives K_vz = 8, K_fz = 2; with A = -0.2,
C2 = 0.1 the sliding surface gives ``z_dot = -z + 2 e_f`` and ``xdot_eq = -0.1 z``, i.e.
``xdot -> 0.2 (F_hat - F_d)`` mm/s after a 1 s lag. With ``F_hat = -k depth`` (depth along
+Z tool0, into the workpiece) the tool moves in when |F| is too small: stable.

Units. See :mod:`dobhsmic.core.gain_sets`: translations are scaled to the gain set's unit (mm
for the paper set) at this boundary by ``U = diag(u, u, u, 1, 1, 1)``. Eq. 30/31 is evaluated
in controller units with ``M_u = U M_x U^-1`` and ``C_u = U C_x U^-1`` (``M_x``, ``C_x`` in
SI from the dynamics): the diagonal blocks are unchanged, the translation-rotation blocks
are scaled by ``u`` and ``1/u``, so the reaching dynamics ``M_u s_dot = -(C_u + D) s - ...``
are the similarity transform (by ``U``) of the SI dynamics and ``V = s_SI^T M_x s_SI / 2``
(eq. 26, ``s_SI = U^-1 s``) is their Lyapunov function. Consequently ``D s`` and
``epsilon`` are generalised forces in U-scaled units: mN on translational rows for mm
(``D``: mN/(mm/s) = N/(m/s)), N m on rotational rows. Multiplying the mm-valued vectors by
``M_x`` directly would couple the translational sliding term into the rotational adjustment
1000 times too strongly (``test_regressions_control.py`` checks that it does not).

Algorithm of one cycle (``u`` = unit scale, all vectors in controller units):

1. ``xdot = R_rel J_local dq`` (the measured twist rotated from the actual into the desired
   tool0 axes, ``R_rel = R_d^T R``: the axes of e, of the reference and of the offset; without
   it a tilt theta leaks ``theta |xdot_d|`` of the path speed into the force axis),
   ``e = S u err(T_d, T)``, ``e_dot = S (xdot - xdot_d)``, ``e_I_dot = xdot - v_ff`` with
   ``v_ff = S xdot_d`` (paper) or ``xdot_d`` (``force_dims_feedforward``), ``e_f`` as above.
2. ``z_dot = A z + K_pz e - C2^-1 C1 e_dot + K_vz e_I_dot + K_fz e_f`` (eq. 17, eq. 21 gains).
3. ``s = e_I_dot + C1 e + C2 z`` (eq. 18).
4. ``xdot_eq = v_ff - C1 e - C2 z``, ``xddot_eq = a_ff - C1 e_dot - C2 z_dot`` (``z_dot``
   analytic from step 2, nothing is differentiated numerically).
5. ``T_A' = M_x xddot_eq + C_x xdot_eq - D s - eps sgn(s)`` (eq. 30), optionally
   ``sat(s / phi)`` instead of ``sgn(s)`` (boundary layer, per axis, off in the paper set).
6. ``M_u Xddot_A + C_u Xdot_A = T_A'`` (controller units, see Units) is integrated over
   one cycle with the modified Euler (Heun) method for the persistent state ``Xdot_A``.
   The state is kept relative to the reference (``w = Xdot_A - xdot_d``, so the reference
   motion is not counted twice when the pipeline adds the adjustment to ``T_d``):
   ``M_u w_dot + C_u w = T_A' - M_u xddot_d - C_u xdot_d``.
7. Start-up limits (:class:`dobhsmic.core.config.StartupConfig`) clamp ``w`` per axis
   (anti-windup: the clamped value is the state), ``X_A = w dT`` (eq. 31), converted to SI.
8. ``z <- z + dT z_dot`` (explicit Euler).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.linalg import lapack

from dobhsmic.core.config import ControllerConfig
from dobhsmic.core.errors import InputError
from dobhsmic.core.force_controller import (
    CartesianModel,
    CartesianState,
    ControllerStep,
    ReferenceLike,
    check_wrench,
    with_desired_wrench,
)
from dobhsmic.core.gains import HsmicGains
from dobhsmic.core.hsmic_kernel import OUT_SIZE, STATUS_OK, hsmic_step, make_kernel_data

Array = NDArray[np.float64]
PHASES: tuple[str, ...] = ('waiting', 'ramp', 'active')
_dposv = lapack.dposv



def eq21_gains(m_d: Array, c_d: Array, k_d: Array, c1: Array, c2: Array,
               a: Array) -> tuple[Array, Array, Array]:
    """Eq. 21 with full matrices: ``(K_pz, K_vz, K_fz)``.

    Args:
        m_d: M_d (6, 6).
        c_d: C_d (6, 6).
        k_d: K_d (6, 6).
        c1: C1 (6, 6).
        c2: C2 (6, 6), nonsingular.
        a: A (6, 6).

    Returns:
        ``K_pz = C2^-1 (M_d^-1 K_d + C2 A C2^-1 C1)``, ``K_vz = C2^-1 (M_d^-1 C_d + C2 A
        C2^-1)``, ``K_fz = C2^-1 M_d^-1``.
    """
    c2_inv = np.linalg.inv(c2)
    m_inv = np.linalg.inv(m_d)
    k_vz = c2_inv @ (m_inv @ c_d + c2 @ a @ c2_inv)
    k_pz = c2_inv @ (m_inv @ k_d + c2 @ a @ c2_inv @ c1)
    k_fz = c2_inv @ m_inv
    return k_pz, k_vz, k_fz


def switching(s: Array, boundary_layer: Array) -> Array:
    """``sgn(s)``, or ``sat(s / phi)`` on axes whose boundary layer ``phi`` is > 0.

    Args:
        s: Sliding variable (6,).
        boundary_layer: Per-axis ``phi`` (6,), 0 = pure sign.

    Returns:
        The switching vector (6,), entries in [-1, 1].
    """
    out = np.sign(s)
    mask = boundary_layer > 0.0
    if mask.any():
        out[mask] = np.clip(s[mask] / boundary_layer[mask], -1.0, 1.0)
    return out



def solve_spd(matrix: Array, rhs: Array) -> Array:
    """Solve ``matrix x = rhs`` for a symmetric positive definite matrix (LAPACK dposv).

    Args:
        matrix: SPD matrix (n, n), e.g. M_x.
        rhs: Right-hand side (n,) or (n, k).

    Returns:
        The solution, same shape as ``rhs``.

    Raises:
        InputError: When the matrix is not positive definite.
    """
    _, x, info = _dposv(matrix, rhs)
    if info != 0:
        raise InputError(f'M_x: expected a symmetric positive definite matrix, got LAPACK '
                         f'dposv info {info}')
    return np.asarray(x)


class HsmicController:
    """The hybrid sliding-mode impedance controller (module docstring: eqs. and units).

    One cycle is one call of the compiled kernel :func:`dobhsmic.core.hsmic_kernel.hsmic_step`
    (the arithmetic of steps 1-8; ``test/test_hsmic_kernel.py`` checks it against the numpy
    form in ``test/hsmic_reference.py``).

    Args:
        config: Controller configuration (its gain set's ``hsmic`` gains are used).
    """

    def __init__(self, config: ControllerConfig) -> None:
        self.config = config
        g: HsmicGains = config.gain_set.hsmic
        self.gains = g
        self._u = config.gain_set.unit_scale()
        self._S = np.array(g.selection)
        self.k_pz, self.k_vz, self.k_fz = g.compensator_gains()
        self._ff = np.ones(6) if config.force_dims_feedforward else self._S
        self._startup = config.startup
        self._delay_s = config.startup.engage_delay_s
        self._ramp_s = config.startup.ramp_s
        self._kernel = make_kernel_data(
            linear_stage_matrix(g, self._u, self._ff, np.array(config.desired_wrench_tool0)),
            np.array(g.d), np.array(g.boundary_layer), self._u,
            config.startup.speed_limit_si() * self._u, g.epsilon, config.dt_s)
        state = self._kernel.state
        self._z = state[:6]
        self._w = state[6:]

    @property
    def z(self) -> Array:
        """Compensator state z (6,), controller units (a live view of the state)."""
        return self._z

    @z.setter
    def z(self, value: ArrayLike) -> None:
        self._z[:] = np.asarray(value, dtype=np.float64).reshape(6)

    @property
    def w(self) -> Array:
        """Adjustment velocity state relative to the reference (6,) (a live view)."""
        return self._w

    @w.setter
    def w(self, value: ArrayLike) -> None:
        self._w[:] = np.asarray(value, dtype=np.float64).reshape(6)

    def reset(self) -> None:
        """Zero the compensator state z and the adjustment velocity state."""
        self._kernel.state[:] = 0.0

    def set_desired_wrench(self, wrench_tool0: ArrayLike) -> None:
        """Change F_d from the next cycle on; ``z`` and the adjustment velocity are kept.

        Args:
            wrench_tool0: Desired wrench ON the robot in tool0 (6,), N and N m.

        Raises:
            ConfigError: When the wrench is not 6 finite numbers.
        """
        self.config = with_desired_wrench(self.config, wrench_tool0)
        self._kernel.stage[:] = linear_stage_matrix(
            self.gains, self._u, self._ff, np.array(self.config.desired_wrench_tool0))

    def update(self, t_s: float, measured: CartesianState, reference: ReferenceLike,
               wrench_tool0: Array, dyn: CartesianModel) -> ControllerStep:
        """One control cycle (see the module docstring).

        Steps 1-4 are linear in ``[err, xdot, xdot_d, xddot_d, F_hat, z, 1]`` with constant
        diagonal coefficients, so they are one matrix product (built once by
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
            InputError: On a non-finite or wrongly sized wrench, or an ``M_x`` that is not
                positive definite.
        """
        f_hat = check_wrench(wrench_tool0)
        if t_s >= self._delay_s and t_s - self._delay_s >= self._ramp_s:
            phase, ramp = 'active', 1.0          # StartupConfig.phase, inlined for this case
        else:
            phase, ramp = self._startup.phase(t_s)
        k = self._kernel
        out = np.empty(OUT_SIZE)
        status = hsmic_step(k.stage, k.params, k.state, k.work, reference.pose, measured.pose,
                            measured.twist_tool0, reference.twist_tool0, reference.accel_tool0,
                            f_hat, dyn.M_x, dyn.C_x, ramp, phase == 'waiting', out)
        if status != STATUS_OK:
            solve_spd(np.asarray(dyn.M_x), np.zeros(6))      # raises the InputError
        return ControllerStep(out[0:6], out[6:12], out[12:18], out[18:24], phase)


def hsmic_equations(gains: HsmicGains, unit_scale: Array, feedforward: Array,
                    desired_wrench_tool0: Array, err: Array, twist_tool0: Array,
                    ref_twist_tool0: Array, ref_accel_tool0: Array, wrench_tool0: Array,
                    z: Array) -> dict[str, Array]:
    """Steps 1-4 of the module docstring, term by term (the readable reference form).

    Args:
        gains: HSMIC gains.
        unit_scale: ``[u, u, u, 1, 1, 1]``.
        feedforward: ``v_ff = feedforward * xdot_d`` (S, or ones).
        desired_wrench_tool0: F_d (6,), on the robot.
        err: Pose error (6,), SI.
        twist_tool0: Measured twist (6,), SI.
        ref_twist_tool0: Reference twist (6,), SI.
        ref_accel_tool0: Reference twist derivative (6,), SI.
        wrench_tool0: F_hat (6,), on the robot.
        z: Compensator state (6,).

    Returns:
        ``e, e_dot, e_i_dot, e_f, z_dot, s, v_eq_rel, a_eq_rel`` (controller units).
    """
    S = np.array(gains.selection)
    c1, c2, a = np.array(gains.c1), np.array(gains.c2), np.array(gains.a)
    k_pz, k_vz, k_fz = gains.compensator_gains()
    u = unit_scale
    e = S * u * err
    xdot = u * twist_tool0
    xd = u * ref_twist_tool0
    xdd = u * ref_accel_tool0
    v_ff = feedforward * xd
    a_ff = feedforward * xdd
    e_dot = S * (xdot - xd)
    e_i_dot = xdot - v_ff
    e_f = (1.0 - S) * desired_wrench_tool0 - wrench_tool0
    z_dot = a * z + k_pz * e - (c1 / c2) * e_dot + k_vz * e_i_dot + k_fz * e_f   # eq. 17
    s = e_i_dot + c1 * e + c2 * z                                               # eq. 18
    x_eq_dot = v_ff - c1 * e - c2 * z
    x_eq_ddot = a_ff - c1 * e_dot - c2 * z_dot
    return {'e': e, 'e_dot': e_dot, 'e_i_dot': e_i_dot, 'e_f': e_f, 'z_dot': z_dot, 's': s,
            'v_eq_rel': x_eq_dot - xd, 'a_eq_rel': x_eq_ddot - xdd}


def linear_stage_matrix(gains: HsmicGains, unit_scale: Array, feedforward: Array,
                        desired_wrench_tool0: Array) -> Array:
    """The (30, 37) matrix of steps 1-4: rows ``[z_dot, s, v_eq_rel, a_eq_rel, e_f]``.

    Columns: ``[err, twist, ref_twist, ref_accel, F_hat, z, 1]`` (SI inputs). Built by
    evaluating :func:`hsmic_equations` on unit vectors (it is affine in its inputs).

    Args:
        gains: HSMIC gains.
        unit_scale: ``[u, u, u, 1, 1, 1]``.
        feedforward: S, or ones.
        desired_wrench_tool0: F_d (6,).

    Returns:
        The matrix.
    """
    keys = ('z_dot', 's', 'v_eq_rel', 'a_eq_rel', 'e_f')

    def evaluate(x: Array) -> Array:
        out = hsmic_equations(gains, unit_scale, feedforward, desired_wrench_tool0,
                              x[0:6], x[6:12], x[12:18], x[18:24], x[24:30], x[30:36])
        return np.concatenate([out[k] for k in keys])

    x0 = np.zeros(37)
    const = evaluate(x0)
    g = np.empty((30, 37))
    for j in range(36):
        xj = x0.copy()
        xj[j] = 1.0
        g[:, j] = evaluate(xj) - const
    g[:, 36] = const
    return g
