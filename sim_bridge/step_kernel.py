"""The compiled arithmetic of one simulator control cycle (:meth:`SimulatedRobot.step`).

One cycle is ``pre_step`` (clamp and queue the command, drive controls, the linearised
friction), then for each of the ``m`` physics steps ``mj_step`` (with ``between_steps``
before each step after the first: sum the applied torque, next interpolated control), then
``post_step`` (cycle-average torque, drive integrator, every signal of
:class:`sim_bridge.step_signals.StepSignals`). The formulas are those of
:mod:`sim_bridge.simulator`, :mod:`sim_bridge.servo` and :mod:`sim_bridge.signals`, written
as plain loops over float64 buffers in the order of the reference expressions, so the
compiled result is bit-identical to them (``test/test_sim_step_kernel.py``).

The kernels take a :class:`StepKernel`'s address table (:mod:`dobhsmic.core.jit`): one
``int64`` argument instead of twenty arrays, which keeps the dispatch cost of the three
calls per cycle near 1 us in total.

Output layout (:data:`OUT_FIELDS`, one float64 vector per cycle): ``q_rad, dq_rad_s,
tau_nm`` (n each), ``ft_wrench_sensor, ft_wrench_sensor_compensated,
contact_wrench_tool0`` (6 each), ``q_true, dq_true, tau_drive_nm`` (n each),
``ft_wrench_sensor_true`` (6).
"""

from __future__ import annotations

import math
from typing import Any

import mujoco
import numpy as np
from numpy.typing import NDArray

from dobhsmic.core.errors import ConfigError, require
from dobhsmic.core.jit import address, f64_at, i64_at, njit
from sim_bridge.servo import CLAMPS, CascadeServo, servo_command, servo_integrate
from sim_bridge.signals import BLOCK_CYCLES, FT_WIDTH, SignalModel, joint_signals_into

Array = NDArray[np.float64]

FT_SENSOR_SIGN = -1.0
"""MuJoCo's force/torque sensors report what the parent exerts on the sensor body (the
shaft); the wrench on the robot side is its negative."""

# Slots of the address table.
(QPOS, QVEL, CTRL, FORCE, DAMPING, QFRC, SENSOR, XMAT, XPOS, SERVO_P, SERVO_S, SERVO_C,
 FRICTION_P, SIGNAL_P, NOISE_T, NOISE_V, NOISE_FT, CURSOR, WORK, CONFIG) = range(20)
N_SLOTS = 20
# Entries of the int64 configuration vector.
(C_N, C_SUB, C_DELAY, C_QUANT, C_RIPPLE, C_FORCE_ADR, C_CONTACT_ADR, C_SENSOR_SITE,
 C_TOOL_SITE, C_NSENSOR, C_NSITE) = range(11)
N_CONFIG = 11
# Entries of the float64 work vector after the torque sum (n): 1/m, shaft weight, shaft CoM.
W_INV_SUB, W_WEIGHT, W_COM = 0, 1, 2
N_WORK_EXTRA = 5

OUT_FIELDS = ('q_rad', 'dq_rad_s', 'tau_nm', 'ft_wrench_sensor',
              'ft_wrench_sensor_compensated', 'contact_wrench_tool0', 'q_true', 'dq_true',
              'tau_drive_nm', 'ft_wrench_sensor_true')
"""The vectors of one cycle's output, in order."""
_JOINT_FIELDS = {'q_rad', 'dq_rad_s', 'tau_nm', 'q_true', 'dq_true', 'tau_drive_nm'}


def out_offsets(n: int) -> list[tuple[int, int]]:
    """``(start, stop)`` of each :data:`OUT_FIELDS` vector in the output of ``n`` joints."""
    spans = []
    start = 0
    for name in OUT_FIELDS:
        stop = start + (n if name in _JOINT_FIELDS else FT_WIDTH)
        spans.append((start, stop))
        start = stop
    return spans


class StepKernel:
    """The address table of one simulator and the kernel calls of its cycle.

    Holds references to every array it addresses (MuJoCo's buffers never move; the servo,
    signal model and this object only write theirs in place).

    Attributes:
        table: The int64 address table (:data:`N_SLOTS`).
        n: Number of joints.
        out_size: Length of one cycle's output vector.
    """

    def __init__(self, model: mujoco.MjModel, data: mujoco.MjData, servo: CascadeServo,
                 signals: SignalModel, friction_params: Array, shaft_weight_n: float,
                 shaft_com_m: Any, sites: tuple[int, int], sensor_adr: tuple[int, int]) -> None:
        """Collect the buffers.

        Args:
            model: The MuJoCo model (its ``dof_damping`` is written every cycle).
            data: The MuJoCo data stepped.
            servo: The drives.
            signals: The measurement models.
            friction_params: ``[f_c | f_v | f_s - f_c]`` (3 n), then ``1/sign_velocity`` and
                ``1/v_s`` (see :func:`friction_into`).
            shaft_weight_n: Mass of the flange shaft times gravity's z component, N.
            shaft_com_m: Shaft centre of mass in ``ft_sensor`` axes (3,), m.
            sites: ``(sensor site, tool site)`` ids.
            sensor_adr: ``(force sensor address, contact sensor address or -1)``.

        The arm's ``n`` joints and motors come first in ``qpos``, ``qvel`` and the
        actuators; the kernels touch only those (extra joints, e.g. a gripper's, are held
        by their own actuators).

        Raises:
            ConfigError: When the model's sizes do not match the drives.
        """
        n = servo.n
        require(model.nq >= n and model.nv >= n and model.nu >= n and signals.n == n,
                ConfigError, f'simulator: expected at least {n} joints and motors first, '
                f'got nq={model.nq}, nv={model.nv}, nu={model.nu}, signals for {signals.n}')
        self.n = n
        self.out_size = out_offsets(n)[-1][1]
        self.work = np.zeros(n + N_WORK_EXTRA)
        self.work[n + W_INV_SUB] = 1.0 / servo.substeps
        self.work[n + W_WEIGHT] = shaft_weight_n
        self.work[n + W_COM:n + W_COM + 3] = np.asarray(shaft_com_m, dtype=np.float64)
        self.config = np.zeros(N_CONFIG, dtype=np.int64)
        self.config[:] = [n, servo.substeps, servo.delay_cycles, int(signals.quantize),
                          int(signals.ripple_on), sensor_adr[0], sensor_adr[1], sites[0],
                          sites[1], model.nsensordata, model.nsite]
        self.friction_params = np.ascontiguousarray(friction_params, dtype=np.float64)
        require(self.friction_params.shape == (3 * n + 2,), ConfigError,
                f'friction parameters: expected {3 * n + 2}, got {self.friction_params.shape}')
        # Keep every addressed array alive for the lifetime of the table.
        self._arrays = [data.qpos, data.qvel, data.ctrl, data.actuator_force,
                        model.dof_damping, data.qfrc_applied, data.sensordata, data.site_xmat,
                        data.site_xpos, servo.params, servo.state, servo.counters,
                        self.friction_params, signals.params, signals.noise_torque,
                        signals.noise_velocity, signals.noise_ft, signals.cursor, self.work,
                        self.config]
        self._owners = (model, data, servo, signals)
        self.table = np.array([address(a) for a in self._arrays], dtype=np.int64)


@njit('void(float64[::1], float64[::1], float64[::1], float64[::1])')
def friction_into(params: Array, v: Array, slope_out: Array, applied_out: Array) -> None:
    """Linearised true friction at ``v``: slope into ``dof_damping``, the rest applied.

    ``tau_f(v) = (f_c + (f_s - f_c) e^{-(v/v_s)^2}) tanh(v / s) + f_v v``; ``slope =
    max(dtau_f/dv, 0)`` and ``applied = -tau_f(v) + slope v`` (module docstring of
    :mod:`sim_bridge.simulator`).

    Args:
        params: ``[f_c | f_v | f_s - f_c | 1/s | 1/v_s]`` (3 n + 2).
        v: Joint velocities (n), rad/s.
        slope_out: Written: the slope (n), N m s/rad.
        applied_out: Written: the generalized force to apply (n), N m.
    """
    n = v.shape[0]
    inv_s = params[3 * n]
    inv_vs = params[3 * n + 1]
    for i in range(n):
        x = v[i]
        fv = params[n + i]
        th = math.tanh(x * inv_s)
        u = x * inv_vs
        excess = params[2 * n + i] * math.exp(-u * u)
        level = params[i] + excess
        s = fv + level * (1.0 - th * th) * inv_s - 2.0 * u * inv_vs * excess * th
        if s < 0.0:
            s = 0.0
        slope_out[i] = s
        applied_out[i] = (s - fv) * x - level * th


@njit('int64(int64[::1], float64[:])')
def pre_step(table: Any, q_command: Array) -> int:
    """Before the first physics step: command, drive controls, friction (kernel).

    Args:
        table: :attr:`StepKernel.table`.
        q_command: The command (n), rad.

    Returns:
        -1 when the command does not have n finite values (nothing changed), 1 when it was
        clamped, else 0.
    """
    cfg = i64_at(table[CONFIG], N_CONFIG)
    n, sub, delay = cfg[C_N], cfg[C_SUB], cfg[C_DELAY]
    if q_command.shape[0] != n:
        return -1
    for i in range(n):
        if not math.isfinite(q_command[i]):
            return -1
    state = f64_at(table[SERVO_S], (5 + sub + max(delay, 1)) * n)
    clamped = servo_command(f64_at(table[SERVO_P], 4 * n + 3), state,
                            i64_at(table[SERVO_C], 2), q_command, sub, delay)
    friction_into(f64_at(table[FRICTION_P], 3 * n + 2), f64_at(table[QVEL], n),
                  f64_at(table[DAMPING], n), f64_at(table[QFRC], n))
    ctrl = f64_at(table[CTRL], n)
    for i in range(n):
        ctrl[i] = state[5 * n + i]
    return clamped


@njit('void(int64[::1], int64)')
def between_steps(table: Any, step: int) -> None:
    """Before physics step ``step`` >= 1: sum the applied torque, set the next control.

    Args:
        table: :attr:`StepKernel.table`.
        step: Index of the physics step about to run (1 .. m - 1).
    """
    cfg = i64_at(table[CONFIG], N_CONFIG)
    n, sub, delay = cfg[C_N], cfg[C_SUB], cfg[C_DELAY]
    force = f64_at(table[FORCE], n)
    work = f64_at(table[WORK], n + N_WORK_EXTRA)
    state = f64_at(table[SERVO_S], (5 + sub + max(delay, 1)) * n)
    ctrl = f64_at(table[CTRL], n)
    for i in range(n):
        work[i] = force[i] if step == 1 else work[i] + force[i]
        ctrl[i] = state[(5 + step) * n + i]


@njit('boolean(int64[::1], int64[::1], float64[::1], int64, int64, float64[::1])')
def _wrenches(table: Any, cfg: Any, work: Array, n: int, row: int, out: Array) -> bool:
    """F/T (raw, noisy, shaft-compensated) and contact wrench into ``out``; in contact?"""
    sd = f64_at(table[SENSOR], cfg[C_NSENSOR])
    xmat = f64_at(table[XMAT], cfg[C_NSITE] * 9)
    noise = f64_at(table[NOISE_FT], (BLOCK_CYCLES, FT_WIDTH))[row]
    fa = cfg[C_FORCE_ADR]
    ft, comp, raw = 3 * n, 3 * n + FT_WIDTH, 6 * n + 3 * FT_WIDTH
    for i in range(FT_WIDTH):
        x = FT_SENSOR_SIGN * sd[fa + i]
        out[raw + i] = x
        out[ft + i] = x + noise[i]
    # Row 2 of the sensor orientation = world Z in sensor axes (gravity is along -Z).
    r = cfg[C_SENSOR_SITE] * 9
    wt = work[n + W_WEIGHT]
    cx, cy, cz = work[n + W_COM], work[n + W_COM + 1], work[n + W_COM + 2]
    gx, gy, gz = wt * xmat[r + 6], wt * xmat[r + 7], wt * xmat[r + 8]
    out[comp] = (out[raw] - gx) + noise[0]
    out[comp + 1] = (out[raw + 1] - gy) + noise[1]
    out[comp + 2] = (out[raw + 2] - gz) + noise[2]
    out[comp + 3] = (out[raw + 3] - (cy * gz - cz * gy)) + noise[3]
    out[comp + 4] = (out[raw + 4] - (cz * gx - cx * gz)) + noise[4]
    out[comp + 5] = (out[raw + 5] - (cx * gy - cy * gx)) + noise[5]
    ca = cfg[C_CONTACT_ADR]
    contact = 3 * n + 2 * FT_WIDTH
    in_contact = ca >= 0 and sd[ca] > 0.0
    if not in_contact:
        for i in range(FT_WIDTH):
            out[contact + i] = 0.0
        return False
    # Sensor: force/torque that geom1 (tool tip) exerts on geom2, global axes, about pos.
    fx, fy, fz = -sd[ca + 1], -sd[ca + 2], -sd[ca + 3]
    stx, sty, stz = sd[ca + 4], sd[ca + 5], sd[ca + 6]
    xpos = f64_at(table[XPOS], cfg[C_NSITE] * 3)
    t = cfg[C_TOOL_SITE]
    rx = sd[ca + 7] - xpos[3 * t]
    ry = sd[ca + 8] - xpos[3 * t + 1]
    rz = sd[ca + 9] - xpos[3 * t + 2]
    mx = ry * fz - rz * fy - stx
    my = rz * fx - rx * fz - sty
    mz = rx * fy - ry * fx - stz
    r = 9 * t
    # tool0 axes = columns of R: component = column . vector.
    out[contact] = xmat[r] * fx + xmat[r + 3] * fy + xmat[r + 6] * fz
    out[contact + 1] = xmat[r + 1] * fx + xmat[r + 4] * fy + xmat[r + 7] * fz
    out[contact + 2] = xmat[r + 2] * fx + xmat[r + 5] * fy + xmat[r + 8] * fz
    out[contact + 3] = xmat[r] * mx + xmat[r + 3] * my + xmat[r + 6] * mz
    out[contact + 4] = xmat[r + 1] * mx + xmat[r + 4] * my + xmat[r + 7] * mz
    out[contact + 5] = xmat[r + 2] * mx + xmat[r + 5] * my + xmat[r + 8] * mz
    return True


@njit('int64(int64[::1], float64[::1], boolean)')
def post_step(table: Any, out: Array, stepped: bool) -> int:
    """After the last physics step: drive integrator and every signal into ``out`` (kernel).

    Args:
        table: :attr:`StepKernel.table`.
        out: Written: the cycle's output vector (module docstring).
        stepped: A cycle ran (average torque from the physics steps, integrator advanced);
            false after a reset (the current actuator force is the drive torque).

    Returns:
        Bit 0: the tool touches the workpiece; bit 1: the noise block is used up (call
        :meth:`SignalModel.refill` before the next cycle); the bits from 2 up: the clamp
        count (``info >> 2``).
    """
    cfg = i64_at(table[CONFIG], N_CONFIG)
    n, sub, delay = cfg[C_N], cfg[C_SUB], cfg[C_DELAY]
    force = f64_at(table[FORCE], n)
    work = f64_at(table[WORK], n + N_WORK_EXTRA)
    tau = out[5 * n + 3 * FT_WIDTH:6 * n + 3 * FT_WIDTH]
    if stepped:
        inv_sub = work[n + W_INV_SUB]
        for i in range(n):
            total = force[i] if sub == 1 else work[i] + force[i]
            tau[i] = total * inv_sub
        state = f64_at(table[SERVO_S], (5 + sub + max(delay, 1)) * n)
        servo_integrate(f64_at(table[SERVO_P], 4 * n + 3), state, tau)
    else:
        for i in range(n):
            tau[i] = force[i]
    cursor = i64_at(table[CURSOR], 1)
    row = cursor[0]
    in_contact = _wrenches(table, cfg, work, n, row, out)
    q = f64_at(table[QPOS], n)
    dq = f64_at(table[QVEL], n)
    base = 3 * n + 3 * FT_WIDTH
    for i in range(n):
        out[base + i] = q[i]
        out[base + n + i] = dq[i]
    joint_signals_into(f64_at(table[SIGNAL_P], 5 * n), q, dq, tau,
                       f64_at(table[NOISE_V], (BLOCK_CYCLES, n))[row],
                       f64_at(table[NOISE_T], (BLOCK_CYCLES, n))[row],
                       cfg[C_QUANT] != 0, cfg[C_RIPPLE] != 0, out[0:n], out[n:2 * n],
                       out[2 * n:3 * n])
    cursor[0] = row + 1
    clamps = i64_at(table[SERVO_C], 2)[CLAMPS]
    return (1 if in_contact else 0) | (2 if row + 1 >= BLOCK_CYCLES else 0) | (clamps << 2)
