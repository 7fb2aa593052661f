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
of :data:`BLOCK_CYCLES` cycles for speed; the sequence depends only on the seed.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from dobhsmic.core.errors import ConfigError, require
from sim_bridge.profile import FtSensorConfig, SignalConfig

Array = NDArray[np.float64]

STREAMS = {'torque_noise': 0, 'velocity_noise': 1, 'ft_noise': 2, 'ripple_phase': 3}
"""Child-stream index of each random signal (append new signals, never renumber)."""
N_STREAMS = 16
BLOCK_CYCLES = 1024


class _NoiseBlock:
    """Scaled standard-normal draws of one stream, delivered one row (a list) per cycle."""

    def __init__(self, rng: np.random.Generator, width: int, scale: Array) -> None:
        self._rng = rng
        self._scale = np.asarray(scale, dtype=np.float64)
        self._buffer = np.zeros((BLOCK_CYCLES, width))
        self._rows: list[list[float]] = []
        self._next = BLOCK_CYCLES
        self.active = bool(np.any(self._scale > 0.0))
        self._zero = [0.0] * width

    def draw(self) -> list[float]:
        if not self.active:
            return self._zero
        if self._next >= BLOCK_CYCLES:
            self._rng.standard_normal(out=self._buffer)
            self._buffer *= self._scale
            self._rows = self._buffer.tolist()
            self._next = 0
        row = self._rows[self._next]
        self._next += 1
        return row


class SignalModel:
    """Encoder, velocity, effort and F/T measurement models with seeded noise.

    The per-cycle methods work on Python float lists of ``n`` elements, one per joint
    (faster than numpy); ``n`` is the length of ``reduction_ratio``.
    """

    def __init__(self, signals: SignalConfig, ft_sensor: FtSensorConfig,
                 reduction_ratio: Array, seed: int) -> None:
        """Create the models.

        Args:
            signals: Motor-signal configuration.
            ft_sensor: F/T sensor noise.
            reduction_ratio: N per joint (its length is the number of joints).
            seed: The one seed of every random draw.

        Raises:
            ConfigError: When the per-joint profile vectors do not have one value per joint.
        """
        self.n = n = int(np.asarray(reduction_ratio).shape[0])
        for key in ('torque_noise_std_nm', 'torque_ripple_amplitude_nm'):
            size = len(getattr(signals, key))
            require(size == n, ConfigError,
                    f'signals.{key}: expected {n} values (one per joint), got {size}')
        self.signals = signals
        self.ft_sensor = ft_sensor
        self.reduction_ratio = np.asarray(reduction_ratio, dtype=np.float64).copy()
        bits = signals.encoder_bits_per_motor_rev
        self._quantize = bits > 0
        self.encoder_resolution_rad = (2.0 * math.pi / (2.0 ** bits * self.reduction_ratio)
                                       if bits > 0 else np.zeros(n))
        self._res = self.encoder_resolution_rad.tolist()
        self._inv_res = [1.0 / r if r > 0.0 else 0.0 for r in self._res]
        self.ripple_amplitude_nm = np.array(signals.torque_ripple_amplitude_nm)
        self._amp = self.ripple_amplitude_nm.tolist()
        self._freq = (signals.torque_ripple_harmonic * self.reduction_ratio).tolist()
        self._ripple_on = bool(np.any(self.ripple_amplitude_nm > 0.0))
        self.seed = int(seed)
        self.reset()

    def reset(self, seed: int | None = None) -> None:
        """Restart every stream from the seed (or a new seed)."""
        if seed is not None:
            self.seed = int(seed)
        children = np.random.SeedSequence(self.seed).spawn(N_STREAMS)
        gens = [np.random.Generator(np.random.PCG64(c)) for c in children]
        n = self.n
        self._torque = _NoiseBlock(gens[STREAMS['torque_noise']], n,
                                   np.array(self.signals.torque_noise_std_nm))
        self._velocity = _NoiseBlock(gens[STREAMS['velocity_noise']], n,
                                     np.full(n, self.signals.velocity_noise_std_rad_s))
        self._ft = _NoiseBlock(gens[STREAMS['ft_noise']], 6,
                               np.array(self.ft_sensor.force_noise_std_n
                                        + self.ft_sensor.torque_noise_std_nm))
        self.ripple_phase_rad = gens[STREAMS['ripple_phase']].uniform(0.0, 2.0 * math.pi, n)
        self._phase = self.ripple_phase_rad.tolist()

    @property
    def ft_noise_active(self) -> bool:
        """The F/T sensor has noise."""
        return self._ft.active

    def encoder(self, q_true_rad: list[float]) -> list[float]:
        """Quantized joint positions (nearest multiple of the resolution)."""
        if not self._quantize:
            return list(q_true_rad)
        return [math.floor(q * inv + 0.5) * r
                for q, inv, r in zip(q_true_rad, self._inv_res, self._res)]

    def velocity(self, dq_true_rad_s: list[float]) -> list[float]:
        """Velocity signal."""
        return [v + n for v, n in zip(dq_true_rad_s, self._velocity.draw())]

    def ripple(self, q_true_rad: list[float]) -> list[float]:
        """Torque ripple ``a * sin(h*N*q + phi)``, N m."""
        sin = math.sin
        return [a * sin(f * q + p) for a, f, q, p in
                zip(self._amp, self._freq, q_true_rad, self._phase)]

    def effort(self, tau_drive_nm: list[float], q_true_rad: list[float]) -> list[float]:
        """Measured joint torque: drive torque + noise + ripple."""
        noise = self._torque.draw()
        if not self._ripple_on:
            return [t + n for t, n in zip(tau_drive_nm, noise)]
        sin = math.sin
        return [t + n + a * sin(f * q + p) for t, n, a, f, q, p in
                zip(tau_drive_nm, noise, self._amp, self._freq, q_true_rad, self._phase)]

    def joint_signals(self, q_true_rad: list[float], dq_true_rad_s: list[float],
                      tau_drive_nm: list[float]) -> tuple[list[float], list[float], list[float]]:
        """``(encoder(q), velocity(dq), effort(tau, q))`` in one pass (same draws, same values).

        Args:
            q_true_rad: True joint positions (n floats).
            dq_true_rad_s: True joint velocities (n floats).
            tau_drive_nm: Drive torques (n floats).

        Returns:
            Encoder positions, velocity signal and measured joint torque (lists of n floats).
        """
        if not (self._quantize and self._ripple_on):
            return (self.encoder(q_true_rad), self.velocity(dq_true_rad_s),
                    self.effort(tau_drive_nm, q_true_rad))
        noise_v = self._velocity.draw()
        noise_t = self._torque.draw()
        floor, sin = math.floor, math.sin
        enc: list[float] = []
        vel: list[float] = []
        eff: list[float] = []
        add_enc, add_vel, add_eff = enc.append, vel.append, eff.append
        for q, dq, t, inv, r, nv, nt, a, f, p in zip(
                q_true_rad, dq_true_rad_s, tau_drive_nm, self._inv_res, self._res, noise_v,
                noise_t, self._amp, self._freq, self._phase):
            add_enc(floor(q * inv + 0.5) * r)
            add_vel(dq + nv)
            add_eff(t + nt + a * sin(f * q + p))
        return enc, vel, eff

    def ft_noise(self) -> list[float]:
        """This cycle's F/T noise (6 values, sensor frame)."""
        return self._ft.draw()
