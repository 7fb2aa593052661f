"""Per-joint cascade servo drive: position P -> velocity PI -> saturated torque.

For joint ``i``, with the applied position command ``q_c`` (held over the control cycle),
the velocity feed-forward ``v_ff`` and the true joint state ``q``, ``dq`` (a drive closes its
loops on its own high-resolution motor encoder):

    v_ref = Kp * (q_c - q) + v_ff
    e_v   = v_ref - dq
    I     = integral of e_v dt
    tau   = clip(Kv * (e_v + I / Ti), -tau_max, tau_max)

Gains (documented, computed once from the true model):

    Kp   = 2*pi*f_p                  (1/s)        f_p = servo.position_bandwidth_hz (20 Hz)
    Kv_i = J_i * 2*pi*f_v            (N m s/rad)  f_v = servo.velocity_bandwidth_hz (100 Hz)
    Ti   = servo.velocity_integral_time_s         (20 ms)

``J_i`` is the diagonal of the true mass matrix (armature included) at the reference working
pose :data:`sim_bridge.world.REFERENCE_TOOL_DOWN_Q`. With ``Kv_i = J_i w_v`` the inner loop
``J_i d(dq)/dt = Kv_i (v_ref - dq)`` is a first-order lag of bandwidth ``w_v``; the P loop
around it gives the feedback transfer function

    q / q_c = Kp w_v / (s^2 + w_v s + Kp w_v)       (real poles at 174 and 454 rad/s)

whose -3 dB bandwidth is 24.6 Hz and 10-90 % rise time 13 ms (a first-order 20 Hz loop:
17.5 ms), i.e. a ~20 Hz position loop; ``test/test_sim_servo.py`` checks the simulated drive
against it (gain within 0.04 from 5 to 40 Hz, -3 dB in 18-32 Hz, rise time 10-22 ms). The
integrator (corner ``1/Ti = 50 rad/s``) removes the static error under gravity, friction and
contact load. The velocity feed-forward makes command tracking faster than the feedback
bandwidth. ``tau_max`` are the URDF effort limits.

Implementation at the physics rate. The proportional part ``Kv (Kp (q_c - q) + v_ff - dq)``
is evaluated by MuJoCo itself at every physics step: each ``joint_i_motor`` actuator is
turned into an affine actuator ``force = ctrl - Kv Kp q - Kv dq`` with ``forcerange =
+-tau_max`` (the saturation), and ``ctrl = Kv (Kp q_c + v_ff) + T_I`` is set once per
control cycle, where ``T_I = (Kv / Ti) I`` is the integral torque. The integrator is
advanced once per control cycle by the exact sum of the physics-rate errors: the unclipped
actuator force of physics step ``n`` is ``T_I + Kv e_v[n]``, so with ``tau_avg`` the
cycle-average applied torque and ``T`` the control period

    sum_n e_v[n] dt_physics = T (tau_avg - T_I) / Kv   ->   T_I += (T / Ti) (tau_avg - T_I)

(exact while the torque is not saturated; the integral term is held over the 1 ms cycle,
20x shorter than ``Ti``). Anti-windup by back-calculation: when the drive saturates,
``tau_avg`` is the *applied* (clipped) torque, so ``T_I`` converges to at most ``tau_max``
instead of winding up.

Command timing: :meth:`CascadeServo.command` is called once per control cycle; a command
is applied ``command_delay_cycles`` cycles after it arrives (a FIFO). Within the cycle in
which it is applied, the position set-point is interpolated linearly from the previous
applied command to it (the fine interpolation of a drive), reaching it at the end of the
cycle. ``v_ff`` is the
difference quotient of consecutive *applied* commands over the control cycle (zero when
``velocity_feedforward`` is false). Commands outside the joint limits are clamped to them;
the clamp is reported.

State and per-cycle arithmetic: the drive state lives in float64 arrays written in place
(:attr:`CascadeServo.state`, :attr:`CascadeServo.counters`) and the per-cycle updates are
compiled kernels (:func:`servo_command`, :func:`servo_integrate`, :mod:`dobhsmic.core.jit`)
that the simulator step calls directly (:mod:`sim_bridge.step_kernel`).
"""

from __future__ import annotations

import math

import mujoco
import numpy as np
from numpy.typing import ArrayLike, NDArray

from dobhsmic.core.errors import ConfigError, require
from dobhsmic.core.jit import njit
from sim_bridge.profile import ServoConfig

Array = NDArray[np.float64]

HEAD, CLAMPS = 0, 1
"""Indices in :attr:`CascadeServo.counters`: FIFO head, clamped commands since the reset."""


class CascadeServo:
    """One cascade drive per joint with shared timing (see module docstring).

    Layout of the arrays the kernels use (``n`` joints, ``m`` physics steps per cycle,
    ``d = max(command_delay_cycles, 1)``):

    * :attr:`params`: ``[lower | upper | Kv Kp | Kv]`` (4 n), then ``T / Ti``, the
      feed-forward gain ``1/T`` (0 when off) and the interpolation gain ``T`` (0 when off);
    * :attr:`state`: ``[q_applied | T_I | v_ff | ctrl | scratch]`` (5 n), the actuator
      controls of each physics step (m n), the command FIFO (d n);
    * :attr:`counters`: ``[FIFO head, clamp count]`` (int64).

    Attributes:
        kp_1_s: Position gain per joint (1/s).
        kv_nm_s_rad: Velocity gain per joint.
        ti_s: Integral time.
        tau_max_nm: Torque saturation per joint.
        n: Number of joints.
        substeps: Physics steps per control cycle.
        delay_cycles: Command delay, control cycles.
    """

    def __init__(self, config: ServoConfig, reference_inertia_kg_m2: ArrayLike,
                 lower_rad: ArrayLike, upper_rad: ArrayLike, tau_max_nm: ArrayLike,
                 physics_dt_s: float, control_dt_s: float) -> None:
        """Create the drives.

        Args:
            config: Bandwidths, integral time, delay and feed-forward switch.
            reference_inertia_kg_m2: ``J_i`` per joint (diagonal of M at the reference pose).
            lower_rad: Joint lower limits (command clamp).
            upper_rad: Joint upper limits (command clamp).
            tau_max_nm: Torque saturation.
            physics_dt_s: Physics step.
            control_dt_s: Command period.

        Raises:
            ConfigError: On non-positive inertia or saturation.
        """
        inertia = np.asarray(reference_inertia_kg_m2, dtype=np.float64)
        n = self.n = int(inertia.size)
        require(inertia.ndim == 1 and n >= 1 and bool(np.all(inertia > 0.0)), ConfigError,
                f'reference inertia: expected n values > 0, got {inertia.tolist()}')
        self.tau_max_nm = np.asarray(tau_max_nm, dtype=np.float64).copy()
        require(self.tau_max_nm.shape == (n,) and bool(np.all(self.tau_max_nm > 0.0)),
                ConfigError, f'tau_max_nm: expected {n} values > 0, got {self.tau_max_nm}')
        self.config = config
        self.kp_1_s = np.full(n, 2.0 * math.pi * config.position_bandwidth_hz)
        self.kv_nm_s_rad = inertia * 2.0 * math.pi * config.velocity_bandwidth_hz
        self.ti_s = float(config.velocity_integral_time_s)
        self.lower_rad = np.asarray(lower_rad, dtype=np.float64).copy()
        self.upper_rad = np.asarray(upper_rad, dtype=np.float64).copy()
        self.physics_dt_s = float(physics_dt_s)
        self.control_dt_s = float(control_dt_s)
        self.substeps = max(1, int(round(self.control_dt_s / self.physics_dt_s)))
        self.delay_cycles = int(config.command_delay_cycles)
        ff_gain = 1.0 / self.control_dt_s if config.velocity_feedforward else 0.0
        # v_ff * T recovers the command increment when feed-forward is on.
        interp_gain = self.control_dt_s if config.velocity_feedforward else 0.0
        self.params = np.concatenate([self.lower_rad, self.upper_rad,
                                      self.kv_nm_s_rad * self.kp_1_s, self.kv_nm_s_rad,
                                      [self.control_dt_s / self.ti_s, ff_gain, interp_gain]])
        self.state = np.zeros((5 + self.substeps + max(self.delay_cycles, 1)) * n)
        self.counters = np.zeros(2, dtype=np.int64)

    def _slot(self, index: int) -> Array:
        return self.state[index * self.n:(index + 1) * self.n]

    @property
    def integral_torque_nm(self) -> Array:
        """Integral torque ``T_I = (Kv / Ti) I`` per joint (a copy)."""
        return self._slot(1).copy()

    @property
    def q_applied(self) -> Array:
        """Command applied in the current cycle (a copy)."""
        return self._slot(0).copy()

    @property
    def v_ff(self) -> Array:
        """Velocity feed-forward of the current cycle (a copy)."""
        return self._slot(2).copy()

    @property
    def ctrl(self) -> list[float]:
        """Actuator controls ``Kv (Kp q_c + v_ff) + T_I`` of the current cycle."""
        return self._slot(3).tolist()

    @property
    def ctrl_steps(self) -> list[list[float]]:
        """Actuator controls of each physics step of the current cycle (interpolated)."""
        n, m = self.n, self.substeps
        return self.state[5 * n:(5 + m) * n].reshape(m, n).tolist()

    @property
    def clamp_count(self) -> int:
        """Number of clamped commands since the last reset."""
        return int(self.counters[CLAMPS])

    def configure_actuators(self, model: mujoco.MjModel) -> None:
        """Turn the first ``n`` (motor) actuators into the affine P part with saturation.

        Actuators after the first ``n`` (e.g. a gripper's finger holders) are left alone.

        Args:
            model: The MuJoCo model with the arm's motor actuators first, in joint order.

        Raises:
            ConfigError: When the model has fewer than ``n`` actuators.
        """
        n = self.n
        require(model.nu >= n, ConfigError, f'actuators: expected at least {n}, got {model.nu}')
        model.actuator_gaintype[:n] = mujoco.mjtGain.mjGAIN_FIXED
        model.actuator_biastype[:n] = mujoco.mjtBias.mjBIAS_AFFINE
        model.actuator_gainprm[:n] = 0.0
        model.actuator_gainprm[:n, 0] = 1.0
        model.actuator_biasprm[:n] = 0.0
        model.actuator_biasprm[:n, 1] = -self.params[2 * n:3 * n]
        model.actuator_biasprm[:n, 2] = -self.kv_nm_s_rad
        model.actuator_ctrllimited[:n] = 0
        model.actuator_forcelimited[:n] = 1
        model.actuator_forcerange[:n, 0] = -self.tau_max_nm
        model.actuator_forcerange[:n, 1] = self.tau_max_nm

    def reset(self, q_rad: ArrayLike, tau_hold_nm: ArrayLike | None = None) -> None:
        """Hold ``q_rad``: fill the command FIFO with it and preload the integrator.

        Args:
            q_rad: Position to hold (n,).
            tau_hold_nm: Torque the integrator should output at rest (gravity and contact
                load); zero if omitted.
        """
        n = self.n
        q = np.clip(np.asarray(q_rad, dtype=np.float64), self.lower_rad, self.upper_rad)
        hold = (np.zeros(n) if tau_hold_nm is None
                else np.asarray(tau_hold_nm, dtype=np.float64))
        self.state[:] = 0.0
        self._slot(0)[:] = q
        self._slot(1)[:] = np.clip(hold, -self.tau_max_nm, self.tau_max_nm)
        fifo = (5 + self.substeps) * n
        self.state[fifo:] = np.tile(q, max(self.delay_cycles, 1))
        self.counters[:] = 0
        servo_update_ctrl(self.params, self.state, self.substeps)

    def command(self, q_command_rad: ArrayLike) -> bool:
        """Receive this cycle's command; select and apply the one due in this cycle.

        Args:
            q_command_rad: Commanded joint positions (n finite values).

        Returns:
            True when the command was outside the joint limits and was clamped.
        """
        q = np.ascontiguousarray(q_command_rad, dtype=np.float64).reshape(self.n)
        return bool(servo_command(self.params, self.state, self.counters, q, self.substeps,
                                  self.delay_cycles))

    def integrate(self, tau_avg_nm: ArrayLike) -> None:
        """Advance the integral torque with the cycle-average applied torque.

        Args:
            tau_avg_nm: Torque the drive applied, averaged over the cycle's physics steps.
        """
        tau = np.ascontiguousarray(tau_avg_nm, dtype=np.float64).reshape(self.n)
        servo_integrate(self.params, self.state, tau)

    def torque(self, q_rad: ArrayLike, dq_rad_s: ArrayLike) -> Array:
        """Drive torque for a state with the current cycle's command (reference formula).

        Args:
            q_rad: Joint positions (n,).
            dq_rad_s: Joint velocities (n,).

        Returns:
            ``clip(ctrl - Kv Kp q - Kv dq, -tau_max, tau_max)`` (n,), N m.
        """
        n = self.n
        tau = (self._slot(3) - self.params[2 * n:3 * n] * np.asarray(q_rad)
               - self.kv_nm_s_rad * np.asarray(dq_rad_s))
        return np.asarray(np.clip(tau, -self.tau_max_nm, self.tau_max_nm))


@njit('void(float64[::1], float64[::1], int64)')
def servo_update_ctrl(params: Array, state: Array, substeps: int) -> None:
    """``ctrl = Kv Kp q_applied + Kv v_ff + T_I`` and the interpolated per-step controls.

    Physics step ``j`` of ``m`` (starting at ``t_prev + j dt_physics``) uses
    ``q_prev + j / m (q_c - q_prev)``, i.e. ``ctrl - (m - j) Kv Kp v_ff T / m`` (feed-forward
    on; otherwise every step uses ``ctrl``): the command reaches ``q_c`` at the end of the
    cycle.

    Args:
        params: :attr:`CascadeServo.params`.
        state: :attr:`CascadeServo.state` (written).
        substeps: Physics steps per cycle.
    """
    n = (params.shape[0] - 3) // 4
    interp = params[4 * n + 2]
    steps = 5 * n
    for i in range(n):
        c = params[2 * n + i] * state[i] + params[3 * n + i] * state[2 * n + i] + state[n + i]
        state[3 * n + i] = c
        if substeps > 1 and interp != 0.0:
            d = params[2 * n + i] * state[2 * n + i] * (interp / substeps)
            for j in range(substeps):
                state[steps + j * n + i] = c - (substeps - j) * d
        else:
            for j in range(substeps):
                state[steps + j * n + i] = c


@njit('int64(float64[::1], float64[::1], int64[::1], float64[:], int64, int64)')
def servo_command(params: Array, state: Array, counters: NDArray[np.int64],
                  q_command: Array, substeps: int, delay_cycles: int) -> int:
    """Clamp, queue and apply one command; update ``v_ff`` and the controls (kernel).

    Args:
        params: :attr:`CascadeServo.params`.
        state: :attr:`CascadeServo.state` (written).
        counters: :attr:`CascadeServo.counters` (written).
        q_command: Commanded joint positions (n), finite.
        substeps: Physics steps per cycle.
        delay_cycles: Command delay, cycles.

    Returns:
        1 when the command was clamped to the joint limits, else 0.
    """
    n = q_command.shape[0]
    cmd = 4 * n
    clamped = 0
    for i in range(n):
        v = q_command[i]
        lo = params[i]
        hi = params[n + i]
        c = lo if v < lo else (hi if v > hi else v)
        if c != v:
            clamped = 1
        state[cmd + i] = c
    if clamped:
        counters[CLAMPS] += 1
    if delay_cycles > 0:
        head = counters[HEAD]
        slot = (5 + substeps + head) * n
        for i in range(n):
            due = state[slot + i]
            state[slot + i] = state[cmd + i]
            state[cmd + i] = due
        counters[HEAD] = (head + 1) % delay_cycles
    ff_gain = params[4 * n + 1]
    for i in range(n):
        a = state[cmd + i]
        state[2 * n + i] = (a - state[i]) * ff_gain
        state[i] = a
    servo_update_ctrl(params, state, substeps)
    return clamped


@njit('void(float64[::1], float64[::1], float64[:])')
def servo_integrate(params: Array, state: Array, tau_avg: Array) -> None:
    """``T_I += (T / Ti) (tau_avg - T_I)`` (anti-windup: ``tau_avg`` is the applied torque).

    Args:
        params: :attr:`CascadeServo.params`.
        state: :attr:`CascadeServo.state` (written).
        tau_avg: Cycle-average applied torque (n), N m.
    """
    n = tau_avg.shape[0]
    alpha = params[4 * n]
    for i in range(n):
        t = state[n + i]
        state[n + i] = t + alpha * (tau_avg[i] - t)
