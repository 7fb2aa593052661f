"""The simulated arm as a library (no ROS): one 1 ms control cycle per :meth:`step`.

:class:`SimulatedRobot` couples the MuJoCo world (:mod:`sim_bridge.world`), the cascade drives
(:mod:`sim_bridge.servo`), the true joint friction and the measurement models
(:mod:`sim_bridge.signals`). Per control cycle it runs ``profile.substeps`` physics steps
(0.5 ms each for the shipped profiles):

1. the drives apply ``tau_drive`` through the ``joint_i_motor`` actuators, which evaluate
   the cascade's proportional part natively at every physics step (:mod:`sim_bridge.servo`);
2. the true friction ``tau_f(dq) = stribeck_friction(dq, ...)``
   (:func:`dobhsmic.core.friction.stribeck_friction`; with ``stribeck_peak_ratio = 1`` it is
   bit-identical to :meth:`dobhsmic.core.friction.FrictionModel.torque`) opposes the motion.
   It is evaluated at the velocity ``dq0`` of the start of the cycle together with its slope
   ``s = max(dtau_f/ddq, 0)`` and applied linearly-implicitly: ``s`` goes into
   ``dof_damping`` (implicit in MuJoCo's semi-implicit Euler integrator) and
   ``qfrc_applied = -tau_f(dq0) + s * dq0``, so the friction acting over each physics step is
   ``-(tau_f(dq0) + s * (dq_end - dq0))``, the friction linearised about ``dq0`` and taken at
   the end-of-step velocity. This keeps the steep smooth-sign slope at standstill
   (``f_s / sign_velocity``, up to 1800 N m s/rad) stable at 0.5 ms.
3. ``mj_step`` (semi-implicit Euler, ``profile.physics_dt_s``).

Signals (:class:`StepSignals`), at the end of the cycle ``t_s``:

* ``q_rad``, ``dq_rad_s``: encoder and velocity signal of the state at ``t_s``;
* ``tau_nm``: effort = drive torque averaged over the cycle's physics steps + noise + ripple
  (``tau_drive_nm`` is the noise-free average, the torque the drive applied). The average is
  what a drive's current sample integrated over the cycle reports, and it is the torque whose
  impulse over the cycle is exact; with it, a momentum observer on the true model sees no
  disturbance in ``ideal`` (``test/test_sim_consistency.py``);
* ``ft_wrench_sensor``: raw F/T reading, the wrench the tool side exerts on the robot side of
  the sensor (= external wrench acting on the robot through the sensor, DESIGN.md section 4),
  moment about the ``ft_sensor`` origin, ``ft_sensor`` axes, noise added. It includes the
  weight and inertia of the flange shaft, like a real sensor.
* ``ft_wrench_sensor_compensated``: the raw reading minus the known (true) shaft weight
  ``[R^T m g; R^T (c - o) x m g]`` (R: sensor orientation, c: shaft CoM, o: sensor origin).
  In static contact it equals the contact wrench moved to the sensor, so eq. 12 maps it to
  ``contact_wrench_tool0``.
* ``contact_wrench_tool0``: exact sum of the MuJoCo contact forces on the tool tip (a
  ``contact`` sensor with ``reduce="netforce"``: the net force and torque of all tool-tip
  contacts, the same numbers ``mj_contactForce`` gives), acting on the robot, moment about the
  ``tool0`` origin, ``tool0`` axes. Evaluation only.
* ``command_clamped`` / ``clamp_count``: the command of this cycle was outside the joint
  limits (it was clamped) / clamped commands since the last reset.

Friction note: the per-cycle linearisation is exact for the viscous part; in ``ideal`` a
momentum observer with the true friction stays below 1e-2 N m over rest-to-rest motions.
A velocity reversal at high acceleration crosses the smooth-sign band (``1e-3 rad/s``) in about
a cycle, which no 1 kHz observer samples well; that is a property of the steep friction
model, not of the bridge.

MuJoCo evaluates sensors and contacts in the forward pass at the *start* of a physics step,
so the F/T and contact wrenches describe the state at ``t_s - physics_dt_s`` (0.5 ms before
the joint signals); both wrenches come from the same instant, so comparing them is exact.
"""

from __future__ import annotations

import mujoco
import numpy as np
from numpy.typing import ArrayLike, NDArray

from dobhsmic.core.errors import InputError, as_vector
from dobhsmic.core.friction import stribeck_friction
from dobhsmic.core.jit import warn_if_interpreted
from sim_bridge.profile import SimProfile
from sim_bridge.servo import CascadeServo
from sim_bridge.signals import SignalModel
from sim_bridge.step_kernel import (
    FT_SENSOR_SIGN,
    StepKernel,
    between_steps,
    friction_into,
    out_offsets,
    post_step,
    pre_step,
)
from sim_bridge.step_signals import StepSignals
from sim_bridge.world import SimWorld, WorldConfig, build_world

Array = NDArray[np.float64]

__all__ = ['FT_SENSOR_SIGN', 'SimulatedRobot', 'StepSignals']



_tuple_new = tuple.__new__
_empty = np.empty
_mj_step = mujoco.mj_step
_SENSOR_OFF = int(mujoco.mjtDisableBit.mjDSBL_SENSOR)
_F64 = np.dtype(np.float64)


class SimulatedRobot:
    """The simulated position-controlled arm with drives, signals, F/T sensor and workpiece.

    Not thread-safe. One instance owns one ``MjData`` (and tunes its own ``MjModel``: the
    friction slope is written into ``dof_damping`` every cycle).
    """

    def __init__(self, world: WorldConfig | SimWorld, profile: SimProfile, seed: int,
                 q_initial: ArrayLike) -> None:
        """Build the world and hold ``q_initial``.

        Args:
            world: A world configuration (compiled here) or an already compiled world (it
                must not be shared with another live simulator).
            profile: The simulation profile; its per-joint numbers are scaled to the arm
                (:meth:`sim_bridge.arm.SimArm.scale_profile`, the identity for the
                RB03A1-like arm), and :attr:`profile` is the scaled one.
            seed: The one seed of every random draw.
            q_initial: Initial joint positions (n,), rad; the drives hold them.

        Raises:
            InputError: When ``q_initial`` is not n finite numbers.
        """
        self.world = world if isinstance(world, SimWorld) else build_world(world, profile)
        self.profile = profile = self.world.arm.scale_profile(profile)
        self.model = self.world.model
        self.data = mujoco.MjData(self.model)
        m = self.model
        n = self.world.n
        ref = mujoco.MjData(m)
        ref.qpos[:] = self.world.hold_qpos(self.world.arm.reference_q_rad)
        mujoco.mj_forward(m, ref)
        mass = np.zeros((m.nv, m.nv))
        mujoco.mj_fullM(m, ref, mass)
        self.servo = CascadeServo(profile.servo, np.diag(mass)[:n].copy(), self.world.lower_rad,
                                  self.world.upper_rad, self.world.effort_limit_nm,
                                  profile.physics_dt_s, profile.control_dt_s)
        self.servo.configure_actuators(m)
        self.reduction_ratio = self.world.arm.reduction_ratio.copy()
        self.signal_model = SignalModel(profile.signals, profile.ft_sensor,
                                        self.reduction_ratio, seed)
        fr = profile.friction
        self._fc = np.array(fr.coulomb_nm)
        self._fv = np.array(fr.viscous_nm_s_rad)
        self._vs = fr.stribeck_velocity_rad_s
        self._sign_scale = fr.sign_velocity_rad_s
        self._friction_params = np.concatenate([
            self._fc, self._fv, (fr.stribeck_peak_ratio - 1.0) * self._fc,
            [1.0 / self._sign_scale, 1.0 / self._vs]])
        self._substeps = self.servo.substeps
        self.n = self.servo.n
        w = self.world
        shaft_weight_n = float(m.body_mass[w.sensor_body]) * float(m.opt.gravity[2])
        self._kernel = StepKernel(m, self.data, self.servo, self.signal_model,
                                  self._friction_params, shaft_weight_n, w.sensor_com_m,
                                  (int(w.sensor_site), int(w.tool_site)),
                                  (int(w.force_adr), int(w.contact_adr)))
        warn_if_interpreted('simulator step')
        self._table = self._kernel.table
        self._out_size = self._kernel.out_size
        self._spans = tuple(slice(a, b) for a, b in out_offsets(self.n))
        self._control_dt_s = float(profile.control_dt_s)
        # The arm's joints and motors come first; extra joints (a gripper's fingers) and
        # their hold actuators follow.
        self._extra_hold = np.array(self.world.arm.extra_hold_q, dtype=np.float64)
        self._opt = m.opt
        self._cycle = (self._table, m, self.data, m.opt, self._substeps)
        self._q_hold = np.zeros(self.n)
        self._t_s = 0.0
        self._last: StepSignals | None = None
        self.reset(q_initial, seed)

    # ----------------------------------------------------------------- public API

    def reset(self, q_initial: ArrayLike | None = None, seed: int | None = None) -> StepSignals:
        """Restart at rest at ``q_initial`` (default: the previous one), time zero.

        The drive integrators are preloaded with the holding torque ``bias - constraint``
        (gravity plus the contact load at ``q_initial``), so a held pose does not sag.

        Args:
            q_initial: Joint positions (6,), rad (clamped to the joint limits).
            seed: New seed (default: keep the current one); every stream restarts.

        Returns:
            The signals at time zero.
        """
        if q_initial is not None:
            self._q_hold = np.clip(as_vector('q_initial', q_initial, self.n,
                                             error=InputError),
                                   self.world.lower_rad, self.world.upper_rad)
        m, d = self.model, self.data
        n = self.n
        mujoco.mj_resetData(m, d)
        d.qpos[:] = self.world.hold_qpos(self._q_hold)
        d.qvel[:] = 0.0
        m.dof_damping[:n] = 0.0
        mujoco.mj_forward(m, d)
        hold = np.asarray(d.qfrc_bias - d.qfrc_constraint)[:n]
        self.servo.reset(self._q_hold, hold)
        d.ctrl[:n] = self.servo.ctrl
        d.ctrl[n:] = self._extra_hold
        mujoco.mj_forward(m, d)
        self.signal_model.reset(seed)
        self._t_s = 0.0
        self._last = self._measure(False, False)
        return self._last

    @property
    def t_s(self) -> float:
        """Simulation time at the end of the last cycle."""
        return self._t_s

    @property
    def q_hold(self) -> Array:
        """The pose held by :meth:`settle` (the initial pose)."""
        return self._q_hold.copy()

    @property
    def joint_names(self) -> tuple[str, ...]:
        """The arm's joints, the order of every joint vector of :class:`StepSignals`."""
        return self.world.arm.joint_names

    @property
    def extra_joint_names(self) -> tuple[str, ...]:
        """Joints of the world beyond the arm's (a gripper's fingers), held in place."""
        return self.world.arm.extra_joint_names

    def extra_joint_positions(self) -> Array:
        """True positions of :attr:`extra_joint_names` (rad or m)."""
        return np.array(self.data.qpos[self.n:], dtype=np.float64)

    def extra_joint_velocities(self) -> Array:
        """True velocities of :attr:`extra_joint_names`."""
        return np.array(self.data.qvel[self.n:], dtype=np.float64)

    def signals(self) -> StepSignals:
        """The signals of the last cycle (or of the reset) without stepping."""
        assert self._last is not None
        return self._last

    def step(self, q_command: ArrayLike) -> StepSignals:
        """Advance one control cycle with a joint position command.

        Args:
            q_command: Joint positions (n,), rad; clamped to the joint limits (reported in
                ``command_clamped``).

        Returns:
            The signals at the end of the cycle.

        Raises:
            InputError: When the command is not n finite numbers.
        """
        q_cmd = q_command
        if type(q_cmd) is not np.ndarray or q_cmd.dtype is not _F64 or q_cmd.ndim != 1:
            q_cmd = np.ascontiguousarray(
                as_vector('q_command', q_command, self.n, error=InputError))
        table, m, d, opt, substeps = self._cycle
        clamped = pre_step(table, q_cmd)
        if clamped < 0:      # wrong size or not finite: nothing was changed
            as_vector('q_command', q_cmd, self.n, error=InputError)
        # Sensors are read after the last physics step only; they do not act on the
        # dynamics, so the earlier steps skip their evaluation (same results, less work).
        if substeps == 2:
            flags = opt.disableflags
            opt.disableflags = flags | _SENSOR_OFF
            _mj_step(m, d)
            between_steps(table, 1)
            opt.disableflags = flags
            _mj_step(m, d)
        else:
            self._physics_steps(table, m, d, opt, substeps)
        self._t_s = t_s = self._t_s + self._control_dt_s
        out = _empty(self._out_size)
        info = post_step(table, out, True)
        if info & 2:
            self.signal_model.refill()
        self._last = last = _tuple_new(StepSignals, (t_s, out, self._spans, clamped > 0,
                                                     info >> 2, info & 1 == 1))
        return last

    @staticmethod
    def _physics_steps(table: NDArray[np.int64], m: mujoco.MjModel, d: mujoco.MjData,
                       opt: mujoco.MjOption, substeps: int) -> None:
        """Physics steps of a cycle, any count (sensors on in the last one only)."""
        flags = opt.disableflags
        if substeps > 1:
            opt.disableflags = flags | _SENSOR_OFF
        _mj_step(m, d)
        for j in range(1, substeps):
            between_steps(table, j)
            if j == substeps - 1:
                opt.disableflags = flags
            _mj_step(m, d)

    def settle(self, n_cycles: int = 500) -> StepSignals:
        """Hold the initial pose for ``n_cycles`` to reach static equilibrium.

        Args:
            n_cycles: Control cycles to run (time advances).

        Returns:
            The signals after the last cycle.

        Raises:
            InputError: When ``n_cycles`` is negative.
        """
        if n_cycles < 0:
            raise InputError(f'n_cycles: expected >= 0, got {n_cycles}')
        hold = self._q_hold.copy()
        for _ in range(n_cycles):
            self.step(hold)
        return self.signals()

    def friction(self, dq_rad_s: ArrayLike) -> tuple[Array, Array]:
        """True joint friction and its velocity slope (clamped at zero).

        Args:
            dq_rad_s: Joint velocities (n,).

        Returns:
            ``(tau_f, slope)``: friction torque (n,), N m (the joint receives ``-tau_f``),
            and ``max(dtau_f/ddq, 0)`` (n,), N m s/rad.
        """
        v = np.ascontiguousarray(dq_rad_s, dtype=np.float64).reshape(self.n)
        slope, applied = np.empty(self.n), np.empty(self.n)
        friction_into(self._friction_params, v, slope, applied)
        return slope * v - applied, slope

    def true_friction(self, dq_rad_s: ArrayLike) -> Array:
        """The true friction through :func:`dobhsmic.core.friction.stribeck_friction`."""
        fr = self.profile.friction
        return stribeck_friction(dq_rad_s, self._fc, self._fv, fr.stribeck_peak_ratio,
                                 self._vs, self._sign_scale)

    def tool_down_pose(self, x_m: float, y_m: float, z_m: float) -> Array:
        """Joint configuration with ``tool0`` at ``(x, y, z)`` pointing down (see world)."""
        return self.world.tool_down_pose(x_m, y_m, z_m)

    # ----------------------------------------------------------------- internals

    def _measure(self, stepped: bool, clamped: bool) -> StepSignals:
        """Signals of the current state (after a cycle, or after a reset)."""
        out = _empty(self._out_size)
        info = post_step(self._table, out, stepped)
        if info & 2:
            self.signal_model.refill()
        return _tuple_new(StepSignals, (self._t_s, out, self._spans, clamped, info >> 2,
                                        info & 1 == 1))
