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

from dataclasses import dataclass
import itertools
import math

import mujoco
import numpy as np
from numpy.typing import ArrayLike, NDArray

from dobhsmic.core.errors import InputError, as_vector
from dobhsmic.core.friction import stribeck_friction
from sim_bridge.profile import SimProfile
from sim_bridge.servo import CascadeServo
from sim_bridge.signals import SignalModel
from sim_bridge.world import SimWorld, WorldConfig, build_world

Array = NDArray[np.float64]

FT_SENSOR_SIGN = -1.0
"""MuJoCo's force/torque sensors report what the parent exerts on the sensor body (the
shaft); the wrench on the robot side is its negative."""


@dataclass(frozen=True, slots=True)
class StepSignals:
    """What the simulated hardware reports after one control cycle (module docstring).

    Attributes:
        t_s: Simulation time at the end of the cycle.
        q_rad: Encoder joint positions.
        dq_rad_s: Velocity signal.
        tau_nm: Effort (measured joint torque).
        ft_wrench_sensor: Raw F/T wrench, ``ft_sensor`` frame, on the robot.
        ft_wrench_sensor_compensated: Raw minus the known shaft weight.
        contact_wrench_tool0: Exact contact wrench on the robot, ``tool0`` frame.
        q_true: True joint positions.
        dq_true: True joint velocities.
        tau_drive_nm: Noise-free torque the drive applied (cycle average).
        ft_wrench_sensor_true: Noise-free raw F/T wrench.
        command_clamped: The command of this cycle was outside the joint limits.
        clamp_count: Number of clamped commands since the last reset.
        in_contact: The tool tip touches the workpiece.
    """

    t_s: float
    q_rad: Array
    dq_rad_s: Array
    tau_nm: Array
    ft_wrench_sensor: Array
    ft_wrench_sensor_compensated: Array
    contact_wrench_tool0: Array
    q_true: Array
    dq_true: Array
    tau_drive_nm: Array
    ft_wrench_sensor_true: Array
    command_clamped: bool
    clamp_count: int
    in_contact: bool


_SETTERS = tuple(getattr(StepSignals, name).__set__ for name in StepSignals.__slots__)
_SET_T, _ROW_SETTERS, (_SET_CLAMPED, _SET_COUNT, _SET_CONTACT) = (
    _SETTERS[0], _SETTERS[1:11], _SETTERS[11:])
_new_object = object.__new__
_float64 = np.float64
_chain = itertools.chain.from_iterable
_SENSOR_OFF = int(mujoco.mjtDisableBit.mjDSBL_SENSOR)


def _make_signals(t_s: float, rows: Array, clamped: bool, clamp_count: int,
                  in_contact: bool) -> StepSignals:
    """Build a :class:`StepSignals` whose ten array fields are the rows of ``rows`` (10, 6).

    Six-joint arms only (the joint and wrench rows then have the same length).

    The same object as ``StepSignals(t_s, *rows, clamped, clamp_count, in_contact)`` (the
    class has no ``__post_init__``), with the slots written directly: about half the cost of
    the frozen ``__init__``, which calls ``object.__setattr__`` per field (this runs every
    control cycle).
    """
    signals = _new_object(StepSignals)
    _SET_T(signals, t_s)
    for setter, row in zip(_ROW_SETTERS, rows):
        setter(signals, row)
    _SET_CLAMPED(signals, clamped)
    _SET_COUNT(signals, clamp_count)
    _SET_CONTACT(signals, in_contact)
    return signals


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
        self.n = n = self.world.n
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
        self._fs_minus_fc = (fr.stribeck_peak_ratio - 1.0) * self._fc
        self._vs = fr.stribeck_velocity_rad_s
        self._sign_scale = fr.sign_velocity_rad_s
        self._substeps = profile.substeps
        w = self.world
        shaft_weight_n = float(m.body_mass[w.sensor_body]) * float(m.opt.gravity[2])
        self._shaft_weight_n = shaft_weight_n
        com = w.sensor_com_m
        self._com = tuple(float(c) for c in com)
        self._fc_l = self._fc.tolist()
        self._fv_l = self._fv.tolist()
        self._dfs_l = self._fs_minus_fc.tolist()
        self._inv_sign_scale = 1.0 / self._sign_scale
        self._inv_vs = 1.0 / self._vs
        self._inv_substeps = 1.0 / self._substeps
        self._zero6 = [0.0] * 6
        # Views into MjModel/MjData (their buffers never move; each attribute access of the
        # bindings builds a new numpy view, so the per-cycle code uses these). The arm's
        # joints and motors come first; extra joints and their hold actuators follow.
        d = self.data
        arm_only = m.nv == n and m.nu == n
        self._dof_damping = m.dof_damping if arm_only else m.dof_damping[:n]
        self._qpos, self._qvel = (d.qpos, d.qvel) if arm_only else (d.qpos[:n], d.qvel[:n])
        self._qfrc_applied = d.qfrc_applied if arm_only else d.qfrc_applied[:n]
        self._ctrl_view, self._force_view = ((d.ctrl, d.actuator_force) if arm_only
                                             else (d.ctrl[:n], d.actuator_force[:n]))
        self._extra_hold = np.array(self.world.arm.extra_hold_q, dtype=np.float64)
        self._sensordata = d.sensordata
        self._site_xmat, self._site_xpos = d.site_xmat, d.site_xpos
        self._force_adr = int(w.force_adr)
        self._contact_adr = int(w.contact_adr)
        self._sensor_site = int(w.sensor_site)
        self._tool_site = int(w.tool_site)
        self._control_dt_s = float(profile.control_dt_s)
        self._opt = m.opt
        self._tau_sum = np.zeros(n)
        self._q_hold = np.zeros(n)
        self._t_s = 0.0
        self._last: StepSignals | None = None
        self.reset(q_initial, seed)

    # ----------------------------------------------------------------- public API

    def reset(self, q_initial: ArrayLike | None = None, seed: int | None = None) -> StepSignals:
        """Restart at rest at ``q_initial`` (default: the previous one), time zero.

        The drive integrators are preloaded with the holding torque ``bias - constraint``
        (gravity plus the contact load at ``q_initial``), so a held pose does not sag.

        Args:
            q_initial: Joint positions (n,), rad (clamped to the joint limits).
            seed: New seed (default: keep the current one); every stream restarts.

        Returns:
            The signals at time zero.
        """
        if q_initial is not None:
            self._q_hold = np.clip(as_vector('q_initial', q_initial, self.n, error=InputError),
                                   self.world.lower_rad, self.world.upper_rad)
        m, d = self.model, self.data
        n = self.n
        mujoco.mj_resetData(m, d)
        d.qpos[:] = self.world.hold_qpos(self._q_hold)
        d.qvel[:] = 0.0
        self._dof_damping[:] = 0.0
        mujoco.mj_forward(m, d)
        hold = np.asarray(d.qfrc_bias - d.qfrc_constraint)[:n]
        self.servo.reset(self._q_hold, hold)
        self._ctrl_view[:] = self.servo.ctrl
        d.ctrl[n:] = self._extra_hold
        mujoco.mj_forward(m, d)
        self.signal_model.reset(seed)
        self._t_s = 0.0
        self._last = self._measure(self._qpos.tolist(), self._qvel.tolist(),
                                   self._force_view.tolist(), False)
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
        n = self.n
        if isinstance(q_command, np.ndarray) and q_command.shape == (n,):
            q_cmd = q_command.tolist()
        else:
            q_cmd = as_vector('q_command', q_command, n, error=InputError).tolist()
        if not math.isfinite(sum(q_cmd)):
            as_vector('q_command', q_cmd, n, error=InputError)
        servo = self.servo
        clamped = servo.command(q_cmd)
        m, d = self.model, self.data
        slope, applied = self._friction_lists(self._qvel.tolist())
        self._dof_damping[...] = slope
        self._qfrc_applied[...] = applied
        force = self._force_view
        ctrl = self._ctrl_view
        step = mujoco.mj_step
        ctrl_steps = servo.ctrl_steps
        # Sensors are read after the last physics step only; they do not act on the
        # dynamics, so the earlier steps skip their evaluation (same results, less work).
        opt = self._opt
        flags = opt.disableflags
        opt.disableflags = flags | _SENSOR_OFF
        ctrl[...] = ctrl_steps[0]
        if self._substeps == 2:
            step(m, d)
            f0 = force.tolist()
            opt.disableflags = flags
            ctrl[...] = ctrl_steps[1]
            step(m, d)
            tau_avg = servo.integrate_pair(f0, force.tolist())
        else:
            tau_sum = self._tau_sum
            last = self._substeps - 1
            if last == 0:
                opt.disableflags = flags
            step(m, d)
            tau_sum[:] = force
            for j in range(1, self._substeps):
                if j == last:
                    opt.disableflags = flags
                ctrl[...] = ctrl_steps[j]
                step(m, d)
                tau_sum += force
            tau_avg = (tau_sum * self._inv_substeps).tolist()
            servo.integrate(tau_avg)
        self._t_s += self._control_dt_s
        self._last = self._measure(self._qpos.tolist(), self._qvel.tolist(), tau_avg, clamped)
        return self._last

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
        v = np.asarray(dq_rad_s, dtype=np.float64).tolist()
        slope, applied = self._friction_lists(v)
        tau_f = [s * x - a for s, x, a in zip(slope, v, applied)]
        return np.array(tau_f), np.array(slope)

    def _friction_lists(self, v: list[float]) -> tuple[list[float], list[float]]:
        """``(slope, qfrc_applied)`` with ``qfrc_applied = -tau_f(v) + slope * v``."""
        inv_s = self._inv_sign_scale
        inv_vs = self._inv_vs
        tanh, exp = math.tanh, math.exp
        slope = []
        applied = []
        for x, fc, fv, dfs in zip(v, self._fc_l, self._fv_l, self._dfs_l):
            th = tanh(x * inv_s)
            u = x * inv_vs
            excess = dfs * exp(-u * u)
            level = fc + excess
            s = fv + level * (1.0 - th * th) * inv_s - 2.0 * u * inv_vs * excess * th
            if s < 0.0:
                s = 0.0
            slope.append(s)
            applied.append((s - fv) * x - level * th)
        return slope, applied

    def true_friction(self, dq_rad_s: ArrayLike) -> Array:
        """The true friction through :func:`dobhsmic.core.friction.stribeck_friction`."""
        fr = self.profile.friction
        return stribeck_friction(dq_rad_s, self._fc, self._fv, fr.stribeck_peak_ratio,
                                 self._vs, self._sign_scale)

    def tool_down_pose(self, x_m: float, y_m: float, z_m: float) -> Array:
        """Joint configuration with ``tool0`` at ``(x, y, z)`` pointing down (see world)."""
        return self.world.tool_down_pose(x_m, y_m, z_m)

    # ----------------------------------------------------------------- internals

    def _measure(self, q_true: list[float], dq_true: list[float], tau_drive: list[float],
                 clamped: bool) -> StepSignals:
        sm = self.signal_model
        sd = self._sensordata.tolist()
        fa = self._force_adr
        sign = FT_SENSOR_SIGN
        raw = [sign * x for x in sd[fa:fa + 6]]
        xmat = self._site_xmat.tolist()
        # Row 2 of the sensor orientation = world Z in sensor axes (gravity is along -Z).
        r0, r1, r2 = xmat[self._sensor_site][6:9]
        wt = self._shaft_weight_n
        cx, cy, cz = self._com
        gx, gy, gz = wt * r0, wt * r1, wt * r2
        f0, f1, f2, m0, m1, m2 = raw
        n0, n1, n2, n3, n4, n5 = noise = sm.ft_noise()
        ft = [x + n for x, n in zip(raw, noise)]
        comp = [(f0 - gx) + n0, (f1 - gy) + n1, (f2 - gz) + n2,
                (m0 - (cy * gz - cz * gy)) + n3, (m1 - (cz * gx - cx * gz)) + n4,
                (m2 - (cx * gy - cy * gx)) + n5]
        ca = self._contact_adr
        in_contact = ca >= 0 and sd[ca] > 0.0
        contact = self._contact_wrench_tool0(sd, xmat) if in_contact else self._zero6
        encoder, velocity, effort = sm.joint_signals(q_true, dq_true, tau_drive)
        if self.n == 6:
            rows = np.fromiter(_chain((encoder, velocity, effort, ft, comp, contact, q_true,
                                       dq_true, tau_drive, raw)), _float64, 60).reshape(10, 6)
            return _make_signals(self._t_s, rows, clamped, self.servo.clamp_count, in_contact)
        arrays = [np.array(r, dtype=np.float64) for r in (
            encoder, velocity, effort, ft, comp, contact, q_true, dq_true, tau_drive, raw)]
        signals = _new_object(StepSignals)
        _SET_T(signals, self._t_s)
        for setter, row in zip(_ROW_SETTERS, arrays):
            setter(signals, row)
        _SET_CLAMPED(signals, clamped)
        _SET_COUNT(signals, self.servo.clamp_count)
        _SET_CONTACT(signals, in_contact)
        return signals

    def _contact_wrench_tool0(self, sd: list[float],
                              xmat: list[list[float]]) -> list[float]:
        """Net contact wrench on the tool from the netforce contact sensor, in tool0.

        Args:
            sd: ``sensordata`` as a list.
            xmat: ``site_xmat`` as a list of rows.
        """
        a = self._contact_adr
        # Sensor: force/torque that geom1 (tool tip) exerts on geom2, global axes, about pos.
        _, sfx, sfy, sfz, stx, sty, stz, px, py, pz = sd[a:a + 10]
        fx, fy, fz = -sfx, -sfy, -sfz
        t0, t1, t2 = self._site_xpos[self._tool_site].tolist()
        rx, ry, rz = px - t0, py - t1, pz - t2
        mx = ry * fz - rz * fy - stx
        my = rz * fx - rx * fz - sty
        mz = rx * fy - ry * fx - stz
        r = xmat[self._tool_site]
        # tool0 axes = columns of R: component = column . vector.
        return [r[0] * fx + r[3] * fy + r[6] * fz, r[1] * fx + r[4] * fy + r[7] * fz,
                r[2] * fx + r[5] * fy + r[8] * fz, r[0] * mx + r[3] * my + r[6] * mz,
                r[1] * mx + r[4] * my + r[7] * mz, r[2] * mx + r[5] * my + r[8] * mz]
