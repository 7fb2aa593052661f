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
"""

from __future__ import annotations

from collections import deque
import math

import mujoco
import numpy as np
from numpy.typing import NDArray

from dobhsmic.core.errors import ConfigError, require
from sim_bridge.profile import ServoConfig

Array = NDArray[np.float64]


class CascadeServo:
    """One cascade drive per joint with shared timing (see module docstring).

    The per-cycle arithmetic works on Python float lists (``n`` elements, one per joint:
    faster than numpy); ``n`` is the length of ``reference_inertia_kg_m2``.

    Attributes:
        kp_1_s: Position gain per joint (1/s).
        kv_nm_s_rad: Velocity gain per joint.
        ti_s: Integral time.
        tau_max_nm: Torque saturation per joint.
        clamp_count: Number of clamped commands since the last reset.
    """

    def __init__(self, config: ServoConfig, reference_inertia_kg_m2: Array,
                 lower_rad: Array, upper_rad: Array, tau_max_nm: Array,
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
        require(inertia.ndim == 1 and inertia.size >= 1 and bool(np.all(inertia > 0.0)),
                ConfigError, f'reference inertia: expected n values > 0, got {inertia.tolist()}')
        self.n = n = int(inertia.size)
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
        self._lower = self.lower_rad.tolist()
        self._upper = self.upper_rad.tolist()
        self._kv = self.kv_nm_s_rad.tolist()
        self._kvkp = (self.kv_nm_s_rad * self.kp_1_s).tolist()
        self._alpha = self.control_dt_s / self.ti_s
        self._ff_gain = 1.0 / self.control_dt_s if config.velocity_feedforward else 0.0
        self._substeps = max(1, int(round(self.control_dt_s / self.physics_dt_s)))
        # v_ff * T recovers the command increment when feed-forward is on.
        self._interp_gain = self.control_dt_s if config.velocity_feedforward else 0.0
        self._ctrl_steps: list[list[float]] = [[0.0] * n]
        self._integral_nm = [0.0] * n
        self._q_applied = [0.0] * n
        self._v_ff = [0.0] * n
        self._ctrl = [0.0] * n
        self._queue: deque[list[float]] = deque()
        self.clamp_count = 0

    @property
    def integral_torque_nm(self) -> Array:
        """Integral torque ``T_I = (Kv / Ti) I`` per joint."""
        return np.array(self._integral_nm)

    @property
    def q_applied(self) -> Array:
        """Command applied in the current cycle."""
        return np.array(self._q_applied)

    @property
    def v_ff(self) -> Array:
        """Velocity feed-forward of the current cycle."""
        return np.array(self._v_ff)

    @property
    def ctrl(self) -> list[float]:
        """Actuator controls ``Kv (Kp q_c + v_ff) + T_I`` of the current cycle."""
        return self._ctrl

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
        model.actuator_biasprm[:n, 1] = -np.array(self._kvkp)
        model.actuator_biasprm[:n, 2] = -self.kv_nm_s_rad
        model.actuator_ctrllimited[:n] = 0
        model.actuator_forcelimited[:n] = 1
        model.actuator_forcerange[:n, 0] = -self.tau_max_nm
        model.actuator_forcerange[:n, 1] = self.tau_max_nm

    def reset(self, q_rad: Array, tau_hold_nm: Array | None = None) -> None:
        """Hold ``q_rad``: fill the command FIFO with it and preload the integrator.

        Args:
            q_rad: Position to hold (n,).
            tau_hold_nm: Torque the integrator should output at rest (gravity and contact
                load); zero if omitted.
        """
        q = np.clip(np.asarray(q_rad, dtype=np.float64), self.lower_rad, self.upper_rad)
        self._q_applied = q.tolist()
        self._v_ff = [0.0] * self.n
        self._queue.clear()
        for _ in range(self.config.command_delay_cycles):
            self._queue.append(q.tolist())
        hold = np.zeros(self.n) if tau_hold_nm is None else np.asarray(tau_hold_nm, dtype=float)
        self._integral_nm = np.clip(hold, -self.tau_max_nm, self.tau_max_nm).tolist()
        self.clamp_count = 0
        self._update_ctrl()

    def command(self, q_command_rad: list[float]) -> bool:
        """Receive this cycle's command; select and apply the one due in this cycle.

        Args:
            q_command_rad: Commanded joint positions (n finite floats).

        Returns:
            True when the command was outside the joint limits and was clamped.
        """
        q = [lo if v < lo else (hi if v > hi else v)
             for v, lo, hi in zip(q_command_rad, self._lower, self._upper)]
        clamped = q != q_command_rad
        if clamped:
            self.clamp_count += 1
        if self.config.command_delay_cycles:
            self._queue.append(q)
            q = self._queue.popleft()
        n = self._substeps
        if n == 2 and self._interp_gain:
            # The common case (two physics steps, feed-forward on), fused into one pass with
            # the same arithmetic as the general path below (bit-identical results).
            gff = self._ff_gain
            g = self._interp_gain / n
            v_ff: list[float] = []
            ctrl: list[float] = []
            first: list[float] = []
            second: list[float] = []
            for kvkp, kv, a, b, t in zip(self._kvkp, self._kv, q, self._q_applied,
                                         self._integral_nm):
                v = (a - b) * gff
                c = kvkp * a + kv * v + t
                d = kvkp * v * g
                v_ff.append(v)
                ctrl.append(c)
                first.append(c - 2 * d)
                second.append(c - 1 * d)
            self._v_ff = v_ff
            self._q_applied = q
            self._ctrl = ctrl
            self._ctrl_steps = [first, second]
            return clamped
        g = self._ff_gain
        self._v_ff = [(a - b) * g for a, b in zip(q, self._q_applied)]
        self._q_applied = q
        self._update_ctrl()
        return clamped

    def _update_ctrl(self) -> None:
        ctrl = [kvkp * q + kv * v + t for kvkp, q, kv, v, t in
                zip(self._kvkp, self._q_applied, self._kv, self._v_ff, self._integral_nm)]
        self._ctrl = ctrl
        # Fine interpolation: physics step j of n (starting at t_prev + j * dt_physics) uses
        # q_prev + j / n * (q_c - q_prev), i.e. ctrl - (n - j) / n * Kv Kp (q_c - q_prev)
        # with q_c - q_prev = v_ff * T; the command reaches q_c at the end of the cycle.
        n = self._substeps
        if n > 1 and self._interp_gain:
            g = self._interp_gain / n
            inc = [kvkp * v * g for kvkp, v in zip(self._kvkp, self._v_ff)]
            self._ctrl_steps = [[c - (n - j) * d for c, d in zip(ctrl, inc)]
                                for j in range(n)]
        else:
            self._ctrl_steps = [ctrl] * n

    @property
    def ctrl_steps(self) -> list[list[float]]:
        """Actuator controls of each physics step of the current cycle (interpolated)."""
        return self._ctrl_steps

    def integrate(self, tau_avg_nm: list[float]) -> None:
        """Advance the integral torque with the cycle-average applied torque.

        Args:
            tau_avg_nm: Torque the drive applied, averaged over the cycle's physics steps.
        """
        a = self._alpha
        self._integral_nm = [t + a * (u - t) for t, u in zip(self._integral_nm, tau_avg_nm)]

    def integrate_pair(self, first_nm: list[float], second_nm: list[float]) -> list[float]:
        """:meth:`integrate` with the average of two physics steps' torques; return it.

        Args:
            first_nm: Applied torque of the first physics step of the cycle.
            second_nm: Applied torque of the second.

        Returns:
            ``tau_avg = 0.5 * (first + second)`` (n floats), the value integrated.
        """
        a = self._alpha
        tau_avg: list[float] = []
        integral: list[float] = []
        add_avg, add_int = tau_avg.append, integral.append
        for t, x, y in zip(self._integral_nm, first_nm, second_nm):
            u = 0.5 * (x + y)
            add_avg(u)
            add_int(t + a * (u - t))
        self._integral_nm = integral
        return tau_avg

    def torque(self, q_rad: Array, dq_rad_s: Array) -> Array:
        """Drive torque for a state with the current cycle's command (reference formula).

        Args:
            q_rad: Joint positions (n,).
            dq_rad_s: Joint velocities (n,).

        Returns:
            ``clip(ctrl - Kv Kp q - Kv dq, -tau_max, tau_max)`` (n,), N m.
        """
        tau = (np.array(self._ctrl) - np.array(self._kvkp) * q_rad
               - self.kv_nm_s_rad * dq_rad_s)
        return np.asarray(np.clip(tau, -self.tau_max_nm, self.tau_max_nm))
