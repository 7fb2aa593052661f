"""Reference implementation of one simulator cycle: the pure-Python list code it replaced.

:class:`ReferenceSimulator` is the per-cycle arithmetic of :mod:`sim_bridge.simulator`,
:mod:`sim_bridge.servo` and :mod:`sim_bridge.signals` as it was before the compiled kernels
(:mod:`sim_bridge.step_kernel`): Python float lists, the drive FIFO as a deque, noise blocks
drawn lazily per stream. It builds its own world (the friction slope is written into the
model every cycle) and gains from the same profile, and returns the same ten vectors and
three flags per cycle, so ``test/test_sim_step_kernel.py`` can compare the two bitwise.
"""

from __future__ import annotations

from collections import deque
import math
from typing import Any

import mujoco
import numpy as np

from sim_bridge.profile import SimProfile
from sim_bridge.servo import CascadeServo
from sim_bridge.signals import BLOCK_CYCLES, N_STREAMS, STREAMS
from sim_bridge.world import WorldConfig, build_world

FIELDS = ('q_rad', 'dq_rad_s', 'tau_nm', 'ft_wrench_sensor', 'ft_wrench_sensor_compensated',
          'contact_wrench_tool0', 'q_true', 'dq_true', 'tau_drive_nm', 'ft_wrench_sensor_true')
_SENSOR_OFF = int(mujoco.mjtDisableBit.mjDSBL_SENSOR)


class _Noise:
    """Scaled standard-normal rows of one stream, drawn in blocks when first needed."""

    def __init__(self, rng: np.random.Generator, width: int, scale: Any) -> None:
        self.rng, self.scale = rng, np.asarray(scale, dtype=np.float64)
        self.buffer = np.zeros((BLOCK_CYCLES, width))
        self.rows: list[list[float]] = []
        self.next = BLOCK_CYCLES
        self.active = bool(np.any(self.scale > 0.0))
        self.zero = [0.0] * width

    def draw(self) -> list[float]:
        if not self.active:
            return self.zero
        if self.next >= BLOCK_CYCLES:
            self.rng.standard_normal(out=self.buffer)
            self.buffer *= self.scale
            self.rows = self.buffer.tolist()
            self.next = 0
        row = self.rows[self.next]
        self.next += 1
        return row


class ReferenceSimulator:
    """The list-based cycle (see module docstring); ``step`` returns a dict of the signals."""

    def __init__(self, world: WorldConfig, profile: SimProfile, seed: int,
                 q_initial: Any) -> None:
        self.world = build_world(world, profile)
        self.profile = profile = self.world.arm.scale_profile(profile)
        m = self.model = self.world.model
        self.n = n = self.world.n
        self.data = mujoco.MjData(m)
        ref = mujoco.MjData(m)
        ref.qpos[:] = self.world.hold_qpos(self.world.arm.reference_q_rad)
        mujoco.mj_forward(m, ref)
        mass = np.zeros((m.nv, m.nv))
        mujoco.mj_fullM(m, ref, mass)
        gains = CascadeServo(profile.servo, np.diag(mass)[:n].copy(), self.world.lower_rad,
                             self.world.upper_rad, self.world.effort_limit_nm,
                             profile.physics_dt_s, profile.control_dt_s)
        gains.configure_actuators(m)
        self.tau_max = gains.tau_max_nm
        self.lower, self.upper = self.world.lower_rad.tolist(), self.world.upper_rad.tolist()
        self.kv = gains.kv_nm_s_rad.tolist()
        self.kvkp = (gains.kv_nm_s_rad * gains.kp_1_s).tolist()
        self.alpha = profile.control_dt_s / gains.ti_s
        ff = profile.servo.velocity_feedforward
        self.ff_gain = 1.0 / profile.control_dt_s if ff else 0.0
        self.interp_gain = profile.control_dt_s if ff else 0.0
        self.n_sub = max(1, int(round(profile.control_dt_s / profile.physics_dt_s)))
        self.delay = profile.servo.command_delay_cycles
        fr = profile.friction
        self.fc, self.fv = list(fr.coulomb_nm), list(fr.viscous_nm_s_rad)
        self.dfs = ((fr.stribeck_peak_ratio - 1.0) * np.array(fr.coulomb_nm)).tolist()
        self.inv_s, self.inv_vs = 1.0 / fr.sign_velocity_rad_s, 1.0 / fr.stribeck_velocity_rad_s
        sig = profile.signals
        ratio = self.world.arm.reduction_ratio.copy()
        bits = sig.encoder_bits_per_motor_rev
        res = (2.0 * math.pi / (2.0 ** bits * ratio)) if bits > 0 else np.zeros(n)
        self.quantize = bits > 0
        self.res = res.tolist()
        self.inv_res = [1.0 / r if r > 0.0 else 0.0 for r in self.res]
        self.amp = list(sig.torque_ripple_amplitude_nm)
        self.ripple_on = any(a > 0.0 for a in self.amp)
        self.freq = (sig.torque_ripple_harmonic * ratio).tolist()
        w = self.world
        self.weight = float(m.body_mass[w.sensor_body]) * float(m.opt.gravity[2])
        self.com = tuple(float(c) for c in w.sensor_com_m)
        self.t_s = 0.0
        self.seed = int(seed)
        self.q_hold = np.zeros(n)
        self.extra_hold = np.array(self.world.arm.extra_hold_q, dtype=np.float64)
        self.reset(q_initial, seed)

    def reset(self, q_initial: Any = None, seed: int | None = None) -> dict[str, Any]:
        if q_initial is not None:
            self.q_hold = np.clip(np.asarray(q_initial, dtype=float), self.world.lower_rad,
                                  self.world.upper_rad)
        m, d, n = self.model, self.data, self.n
        mujoco.mj_resetData(m, d)
        d.qpos[:] = self.world.hold_qpos(self.q_hold)
        d.qvel[:] = 0.0
        m.dof_damping[:n] = 0.0
        mujoco.mj_forward(m, d)
        hold = np.asarray(d.qfrc_bias - d.qfrc_constraint)[:n]
        q = self.q_hold
        self.q_applied = q.tolist()
        self.v_ff = [0.0] * n
        self.queue: deque[list[float]] = deque(q.tolist() for _ in range(self.delay))
        self.integral = np.clip(hold, -self.tau_max, self.tau_max).tolist()
        self.clamp_count = 0
        self._update_ctrl()
        d.ctrl[:n] = self.ctrl
        d.ctrl[n:] = self.extra_hold
        mujoco.mj_forward(m, d)
        if seed is not None:
            self.seed = int(seed)
        gens = [np.random.Generator(np.random.PCG64(c))
                for c in np.random.SeedSequence(self.seed).spawn(N_STREAMS)]
        sig, ft = self.profile.signals, self.profile.ft_sensor
        self.noise_t = _Noise(gens[STREAMS['torque_noise']], n, sig.torque_noise_std_nm)
        self.noise_v = _Noise(gens[STREAMS['velocity_noise']], n,
                              np.full(n, sig.velocity_noise_std_rad_s))
        self.noise_ft = _Noise(gens[STREAMS['ft_noise']], 6,
                               ft.force_noise_std_n + ft.torque_noise_std_nm)
        self.phase = gens[STREAMS['ripple_phase']].uniform(0.0, 2.0 * math.pi, n).tolist()
        self.t_s = 0.0
        return self._measure(d.qpos[:n].tolist(), d.qvel[:n].tolist(),
                             d.actuator_force[:n].tolist(), False)

    def _update_ctrl(self) -> None:
        self.ctrl = [kvkp * q + kv * v + t for kvkp, q, kv, v, t in
                     zip(self.kvkp, self.q_applied, self.kv, self.v_ff, self.integral)]
        n = self.n_sub
        if n > 1 and self.interp_gain:
            g = self.interp_gain / n
            inc = [kvkp * v * g for kvkp, v in zip(self.kvkp, self.v_ff)]
            self.steps = [[c - (n - j) * d for c, d in zip(self.ctrl, inc)] for j in range(n)]
        else:
            self.steps = [self.ctrl] * n

    def _command(self, q_command: list[float]) -> bool:
        q = [lo if v < lo else (hi if v > hi else v)
             for v, lo, hi in zip(q_command, self.lower, self.upper)]
        clamped = q != q_command
        if clamped:
            self.clamp_count += 1
        if self.delay:
            self.queue.append(q)
            q = self.queue.popleft()
        self.v_ff = [(a - b) * self.ff_gain for a, b in zip(q, self.q_applied)]
        self.q_applied = q
        self._update_ctrl()
        return clamped

    def _friction(self, v: list[float]) -> tuple[list[float], list[float]]:
        slope, applied = [], []
        for x, fc, fv, dfs in zip(v, self.fc, self.fv, self.dfs):
            th = math.tanh(x * self.inv_s)
            u = x * self.inv_vs
            excess = dfs * math.exp(-u * u)
            level = fc + excess
            s = fv + level * (1.0 - th * th) * self.inv_s - 2.0 * u * self.inv_vs * excess * th
            s = max(s, 0.0)
            slope.append(s)
            applied.append((s - fv) * x - level * th)
        return slope, applied

    def step(self, q_command: Any) -> dict[str, Any]:
        q_cmd = np.asarray(q_command, dtype=np.float64).tolist()
        clamped = self._command(q_cmd)
        m, d, n = self.model, self.data, self.n
        slope, applied = self._friction(d.qvel[:n].tolist())
        m.dof_damping[:n] = slope
        d.qfrc_applied[:n] = applied
        flags = m.opt.disableflags
        tau_sum = np.zeros(n)
        for j in range(self.n_sub):
            m.opt.disableflags = flags if j == self.n_sub - 1 else flags | _SENSOR_OFF
            d.ctrl[:n] = self.steps[j]
            mujoco.mj_step(m, d)
            if j == 0:
                tau_sum[:] = d.actuator_force[:n]
            else:
                tau_sum += d.actuator_force[:n]
        tau_avg = (tau_sum * (1.0 / self.n_sub)).tolist()
        self.integral = [t + self.alpha * (u - t) for t, u in zip(self.integral, tau_avg)]
        self.t_s += self.profile.control_dt_s
        return self._measure(d.qpos[:n].tolist(), d.qvel[:n].tolist(), tau_avg, clamped)

    def _measure(self, q: list[float], dq: list[float], tau: list[float],
                 clamped: bool) -> dict[str, Any]:
        d, w = self.data, self.world
        sd = d.sensordata.tolist()
        raw = [-1.0 * x for x in sd[w.force_adr:w.force_adr + 6]]
        r0, r1, r2 = d.site_xmat[w.sensor_site].tolist()[6:9]
        wt = self.weight
        cx, cy, cz = self.com
        gx, gy, gz = wt * r0, wt * r1, wt * r2
        f0, f1, f2, m0, m1, m2 = raw
        noise = self.noise_ft.draw()
        n0, n1, n2, n3, n4, n5 = noise
        ft = [x + e for x, e in zip(raw, noise)]
        comp = [(f0 - gx) + n0, (f1 - gy) + n1, (f2 - gz) + n2,
                (m0 - (cy * gz - cz * gy)) + n3, (m1 - (cz * gx - cx * gz)) + n4,
                (m2 - (cx * gy - cy * gx)) + n5]
        ca = w.contact_adr
        in_contact = ca >= 0 and sd[ca] > 0.0
        contact = self._contact(sd) if in_contact else [0.0] * 6
        noise_v, noise_t = self.noise_v.draw(), self.noise_t.draw()
        enc = ([math.floor(x * inv + 0.5) * r for x, inv, r in zip(q, self.inv_res, self.res)]
               if self.quantize else list(q))
        vel = [v + e for v, e in zip(dq, noise_v)]
        if self.ripple_on:
            eff = [t + e + a * math.sin(f * x + p) for t, e, a, f, x, p in
                   zip(tau, noise_t, self.amp, self.freq, q, self.phase)]
        else:
            eff = [t + e for t, e in zip(tau, noise_t)]
        values = (enc, vel, eff, ft, comp, contact, q, dq, tau, raw)
        out: dict[str, Any] = {k: np.array(v) for k, v in zip(FIELDS, values)}
        out.update(t_s=self.t_s, command_clamped=clamped, clamp_count=self.clamp_count,
                   in_contact=in_contact)
        return out

    def _contact(self, sd: list[float]) -> list[float]:
        w, d = self.world, self.data
        a = w.contact_adr
        _, sfx, sfy, sfz, stx, sty, stz, px, py, pz = sd[a:a + 10]
        fx, fy, fz = -sfx, -sfy, -sfz
        t0, t1, t2 = d.site_xpos[w.tool_site].tolist()
        rx, ry, rz = px - t0, py - t1, pz - t2
        mx = ry * fz - rz * fy - stx
        my = rz * fx - rx * fz - sty
        mz = rx * fy - ry * fx - stz
        r = d.site_xmat[w.tool_site].tolist()
        return [r[0] * fx + r[3] * fy + r[6] * fz, r[1] * fx + r[4] * fy + r[7] * fz,
                r[2] * fx + r[5] * fy + r[8] * fz, r[0] * mx + r[3] * my + r[6] * mz,
                r[1] * mx + r[4] * my + r[7] * mz, r[2] * mx + r[5] * my + r[8] * mz]
