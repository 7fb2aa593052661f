"""Measurement models of the simulated drives and F/T sensor (DESIGN.md section 7).

Every number comes from the profile (:class:`sim_bridge.profile.SignalConfig`,
:class:`sim_bridge.profile.FtSensorConfig`):

* Encoder: ``bits`` per *motor* revolution, so the joint resolution is
  ``2*pi / (2**bits * N)`` (N = reduction ratio); the reading is the true joint angle
  rounded to that grid (``bits = 0``: no quantization).
* Velocity signal: true joint velocity + white Gaussian noise ``velocity_noise_std_rad_s``.
* Effort (joint torque from motor current): the torque the drive applied (averaged over the
  control cycle, as a current sample of the drive is) + white noise ``torque_noise_std_nm``
  + ripple ``a * sin(h * N * q + phi)`` (``h = torque_ripple_harmonic`` per motor revolution,
  ``phi`` per joint drawn once from the seed, uniform in [0, 2 pi)).
* F/T sensor: the raw wrench + white noise per axis (sensor frame).

Random numbers: one integer seed, a :class:`numpy.random.SeedSequence` spawned into
independent child streams with a fixed index per signal (:data:`STREAMS`), so adding a new
signal (a new index) never changes the draws of the existing ones. Noise is drawn in blocks
of :data:`BLOCK_CYCLES` cycles (one vectorised draw per stream and block, one row per cycle);
the sequence depends only on the seed.

Per cycle, :func:`joint_signals_into` (a compiled kernel, :mod:`dobhsmic.core.jit`) turns
the true state into the three joint signals, reading this cycle's noise rows; the simulator
step calls it (:mod:`sim_bridge.step_kernel`).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from dobhsmic.core.errors import ConfigError, require
from dobhsmic.core.jit import njit
from sim_bridge.profile import FtSensorConfig, SignalConfig

Array = NDArray[np.float64]

STREAMS = {'torque_noise': 0, 'velocity_noise': 1, 'ft_noise': 2, 'ripple_phase': 3}
"""Child-stream index of each random signal (append new signals, never renumber)."""
N_STREAMS = 16
BLOCK_CYCLES = 1024
FT_WIDTH = 6


class SignalModel:
    """Encoder, velocity, effort and F/T measurement models with seeded noise.

    The arrays the step kernel reads (:attr:`params`, the noise blocks, :attr:`cursor`) are
    allocated once and only ever written in place (their addresses are handed to the kernel).

    Attributes:
        params: ``[resolution | 1/resolution | ripple amplitude | h N | ripple phase]``
            (5 n), the per-joint constants of the kernel.
        noise_torque: This block's torque noise (BLOCK_CYCLES, n), N m.
        noise_velocity: This block's velocity noise (BLOCK_CYCLES, n), rad/s.
        noise_ft: This block's F/T noise (BLOCK_CYCLES, 6), sensor frame.
        cursor: ``[row]``: the block row of the next cycle.
    """

    def __init__(self, signals: SignalConfig, ft_sensor: FtSensorConfig,
                 reduction_ratio: ArrayLike, seed: int) -> None:
        """Create the models.

        Args:
            signals: Motor-signal configuration.
            ft_sensor: F/T sensor noise.
            reduction_ratio: N per joint (its length is the number of joints).
            seed: The one seed of every random draw.

        Raises:
            ConfigError: When the per-joint profile vectors do not have one value per joint.
        """
        self.signals = signals
        self.ft_sensor = ft_sensor
        self.reduction_ratio = np.asarray(reduction_ratio, dtype=np.float64).copy()
        n = self.n = int(self.reduction_ratio.size)
        for key in ('torque_noise_std_nm', 'torque_ripple_amplitude_nm'):
            size = len(getattr(signals, key))
            require(size == n, ConfigError,
                    f'signals.{key}: expected {n} values (one per joint), got {size}')
        bits = signals.encoder_bits_per_motor_rev
        self.quantize = bits > 0
        self.encoder_resolution_rad = (2.0 * math.pi / (2.0 ** bits * self.reduction_ratio)
                                       if bits > 0 else np.zeros(n))
        self.ripple_amplitude_nm = np.array(signals.torque_ripple_amplitude_nm, dtype=float)
        self.ripple_on = bool(np.any(self.ripple_amplitude_nm > 0.0))
        res = self.encoder_resolution_rad
        self.params = np.concatenate([
            res, [1.0 / r if r > 0.0 else 0.0 for r in res.tolist()], self.ripple_amplitude_nm,
            signals.torque_ripple_harmonic * self.reduction_ratio, np.zeros(n)])
        self._scale_torque = np.array(signals.torque_noise_std_nm, dtype=np.float64)
        self._scale_velocity = np.full(n, signals.velocity_noise_std_rad_s)
        self._scale_ft = np.array(ft_sensor.force_noise_std_n + ft_sensor.torque_noise_std_nm,
                                  dtype=np.float64)
        self.noise_torque = np.zeros((BLOCK_CYCLES, n))
        self.noise_velocity = np.zeros((BLOCK_CYCLES, n))
        self.noise_ft = np.zeros((BLOCK_CYCLES, FT_WIDTH))
        self.cursor = np.zeros(1, dtype=np.int64)
        # (block, scale, generator index) of each active stream, in STREAMS order.
        self._blocks = [(buf, scale, i) for i, (buf, scale) in enumerate((
            (self.noise_torque, self._scale_torque), (self.noise_velocity, self._scale_velocity),
            (self.noise_ft, self._scale_ft))) if bool(np.any(scale > 0.0))]
        self._generators: list[np.random.Generator] = []
        self.seed = int(seed)
        self.reset()

    def reset(self, seed: int | None = None, *, keep_ripple_phase: bool = False) -> None:
        """Restart every stream from the seed (or a new seed) and draw the first block.

        Args:
            seed: New seed (default: keep the current one).
            keep_ripple_phase: Keep the ripple phases (a property of the motors) and restart
                only the noise streams from ``seed``.
        """
        if seed is not None:
            self.seed = int(seed)
        children = np.random.SeedSequence(self.seed).spawn(N_STREAMS)
        gens = [np.random.Generator(np.random.PCG64(c)) for c in children]
        self._generators = [gens[STREAMS['torque_noise']], gens[STREAMS['velocity_noise']],
                            gens[STREAMS['ft_noise']]]
        if not keep_ripple_phase:
            self.ripple_phase_rad = gens[STREAMS['ripple_phase']].uniform(
                0.0, 2.0 * math.pi, self.n)
        self.refill()

    def refill(self) -> None:
        """Draw the next block of every active noise stream (in place); cursor to row 0.

        An inactive stream (all scales zero) is never drawn: its block stays zeros.
        """
        for buf, scale, index in self._blocks:
            self._generators[index].standard_normal(out=buf)
            buf *= scale
        self.cursor[0] = 0

    @property
    def ripple_phase_rad(self) -> Array:
        """Ripple phase per joint, rad (a copy)."""
        return self.params[4 * self.n:].copy()

    @ripple_phase_rad.setter
    def ripple_phase_rad(self, phase_rad: ArrayLike) -> None:
        """Set the ripple phases (n values, rad)."""
        self.params[4 * self.n:] = np.asarray(phase_rad, dtype=np.float64).reshape(self.n)

    @property
    def ft_noise_active(self) -> bool:
        """The F/T sensor has noise."""
        return bool(np.any(self._scale_ft > 0.0))

    def ripple(self, q_true_rad: ArrayLike) -> list[float]:
        """Torque ripple ``a * sin(h*N*q + phi)``, N m (the term the effort signal adds).

        Args:
            q_true_rad: True joint positions (n), rad.

        Returns:
            The ripple per joint (n floats), N m.
        """
        p, n, sin = self.params.tolist(), self.n, math.sin
        q = np.asarray(q_true_rad, dtype=np.float64).tolist()
        return [a * sin(f * x + ph) for a, f, x, ph in
                zip(p[2 * n:3 * n], p[3 * n:4 * n], q, p[4 * n:])]


@njit('void(float64[::1], float64[::1], float64[::1], float64[::1], float64[::1], '
      'float64[::1], boolean, boolean, float64[::1], float64[::1], float64[::1])')
def joint_signals_into(params: Array, q: Array, dq: Array, tau: Array, noise_v: Array,
                       noise_t: Array, quantize: bool, ripple_on: bool, encoder_out: Array,
                       velocity_out: Array, effort_out: Array) -> None:
    """Encoder, velocity and effort signals of one cycle (compiled kernel).

    ``encoder = floor(q / res + 1/2) res`` (or ``q`` when not quantized),
    ``velocity = dq + noise_v``, ``effort = tau + noise_t + a sin(h N q + phi)``
    (evaluated in this order, so the bits do not depend on compilation).

    Args:
        params: :attr:`SignalModel.params` (5 n).
        q: True joint positions (n), rad.
        dq: True joint velocities (n), rad/s.
        tau: Drive torque (n), N m.
        noise_v: This cycle's velocity noise row (n).
        noise_t: This cycle's torque noise row (n).
        quantize: Encoder quantization on.
        ripple_on: Torque ripple on.
        encoder_out: Written: the encoder reading (n).
        velocity_out: Written: the velocity signal (n).
        effort_out: Written: the effort signal (n).
    """
    n = q.shape[0]
    for i in range(n):
        x = q[i]
        encoder_out[i] = math.floor(x * params[n + i] + 0.5) * params[i] if quantize else x
        velocity_out[i] = dq[i] + noise_v[i]
        if ripple_on:
            effort_out[i] = tau[i] + noise_t[i] + params[2 * n + i] * math.sin(
                params[3 * n + i] * x + params[4 * n + i])
        else:
            effort_out[i] = tau[i] + noise_t[i]
