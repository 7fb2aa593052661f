"""Additive joint-torque term of the momentum observer (the iterative compensation table).

:class:`TorqueCompensation` is the ``tau_comp(q)`` of :mod:`dobhsmic.core.observer`'s
``beta``; :func:`compensation_increment` turns observer-minus-sensor wrenches into the joint
torque increments it accumulates (paper section 6.2.4).
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from dobhsmic.core.dynamics import RobotDynamics
from dobhsmic.core.errors import (
    ConfigError,
    InputError,
    as_vector,
    check_keys,
    describe,
    require,
)
from dobhsmic.core.paths import read_yaml

Array = NDArray[np.float64]


class TorqueCompensation:
    """Additive joint-torque term ``tau_comp(q)`` of the observer (iterative compensation).

    A table of joint-space samples ``q_samples`` (N, n) with torques ``tau`` (N, n) taken as a
    polyline through joint space (the recorded path of the planning trajectory). Lookup:

    * ``mode='interpolate'`` (default): the point of the polyline closest to ``q`` (Euclidean
      in rad), and the torque interpolated linearly along that segment;
    * ``mode='nearest'``: the torque of the nearest sample;
    * one sample (:meth:`constant`): the same torque everywhere.

    The search is local: it starts around the segment found by the previous call (window of
    ``window`` segments each side) and falls back to a global search at the first call, when
    the best point lies on the window edge, or when it is farther than ``jump_rad`` from
    ``q`` (a jump along the path), so following a path costs O(window) per call. A path that
    comes back within ``jump_rad`` of itself may therefore match the nearer branch.

    Sign: ``tau_comp`` is the estimated model error; the observer residual converges to
    ``tau_ext + model_error - tau_comp``.
    """

    MODES = ('interpolate', 'nearest')

    def __init__(self, q_samples_rad: ArrayLike, tau_nm: ArrayLike, *,
                 mode: str = 'interpolate', window: int = 16, jump_rad: float = 0.02) -> None:
        """Create a table.

        Args:
            q_samples_rad: Joint samples (N, n), rad, N >= 1.
            tau_nm: Compensation torques (N, n), N m.
            mode: ``'interpolate'`` or ``'nearest'``.
            window: Segments searched on each side of the previous match (>= 1).
            jump_rad: Distance from the local match beyond which the whole table is searched.

        Raises:
            ConfigError: On inconsistent shapes, non-finite values or an unknown mode.
        """
        q_arr = np.array(q_samples_rad, dtype=np.float64)
        tau = np.array(tau_nm, dtype=np.float64)
        if q_arr.ndim == 1:
            q_arr = q_arr[None, :]
        if tau.ndim == 1:
            tau = tau[None, :]
        require(q_arr.ndim == 2 and q_arr.shape[1] >= 1 and q_arr.shape[0] >= 1,
                ConfigError, f'q_samples_rad: expected shape (N, n) with N >= 1, got '
                f'{q_arr.shape}')
        require(tau.shape == q_arr.shape, ConfigError,
                f'tau_nm: expected shape {q_arr.shape} like q_samples_rad, got {tau.shape}')
        require(bool(np.all(np.isfinite(q_arr)) and np.all(np.isfinite(tau))), ConfigError,
                'compensation table: expected finite numbers, got NaN or Inf')
        require(mode in self.MODES, ConfigError,
                f'mode: expected one of {self.MODES}, got {mode!r}')
        require(int(window) >= 1, ConfigError, f'window: expected >= 1, got {window!r}')
        self.q_samples_rad = q_arr
        self.tau_nm = tau
        self.mode = mode
        self.window = int(window)
        self.jump_rad = float(jump_rad)
        require(self.jump_rad > 0.0, ConfigError, f'jump_rad: expected > 0, got {jump_rad!r}')
        self._jump2 = self.jump_rad * self.jump_rad
        self._last = -1
        self._seg_d = np.diff(q_arr, axis=0)                   # (N-1, n)
        self._seg_len2 = np.einsum('ij,ij->i', self._seg_d, self._seg_d)
        self._seg_len2[self._seg_len2 == 0.0] = np.inf           # repeated samples
        self._seg_dtau = np.diff(tau, axis=0)

    @property
    def n(self) -> int:
        """Number of joints of the table."""
        return int(self.q_samples_rad.shape[1])

    @classmethod
    def constant(cls, tau_nm: ArrayLike) -> TorqueCompensation:
        """The constant-offset case: ``tau_comp(q) = tau_nm`` everywhere."""
        tau = as_vector('tau_nm', tau_nm, max(int(np.size(tau_nm)), 1))
        return cls(np.zeros((1, tau.size)), tau[None, :])

    @classmethod
    def zeros_along(cls, q_samples_rad: ArrayLike) -> TorqueCompensation:
        """A zero table on the given samples (iteration 1 of the paper's procedure)."""
        q_arr = np.array(q_samples_rad, dtype=np.float64)
        return cls(q_arr, np.zeros_like(q_arr))

    @property
    def is_constant(self) -> bool:
        """True when the table has a single sample."""
        return self.q_samples_rad.shape[0] == 1

    def __len__(self) -> int:
        return int(self.q_samples_rad.shape[0])

    def torque(self, q: Array) -> Array:
        """Compensation torque at ``q`` (n,), N m (``q`` is not re-validated)."""
        if self.q_samples_rad.shape[0] == 1:
            return self.tau_nm[0].copy()
        if self.mode == 'nearest':
            diff = self.q_samples_rad - q
            idx = int(np.argmin(np.einsum('ij,ij->i', diff, diff)))
            self._last = idx
            return self.tau_nm[idx].copy()
        n_seg = self._seg_d.shape[0]
        if self._last >= 0:
            lo = max(self._last - self.window, 0)
            hi = min(self._last + self.window + 1, n_seg)
            idx, t, dist2 = self._best_segment(q, lo, hi)
            if (idx == lo and lo > 0) or (idx == hi - 1 and hi < n_seg) or dist2 > self._jump2:
                idx, t, dist2 = self._best_segment(q, 0, n_seg)
        else:
            idx, t, dist2 = self._best_segment(q, 0, n_seg)
        self._last = idx
        return np.asarray(self.tau_nm[idx] + t * self._seg_dtau[idx])

    def lookup(self, q_samples_rad: ArrayLike) -> Array:
        """Torques at many configurations (M, n) (a fresh global search for each)."""
        qs = np.array(q_samples_rad, dtype=np.float64).reshape(-1, self.n)
        out = np.empty_like(qs)
        for i, q in enumerate(qs):
            self._last = -1
            out[i] = self.torque(q)
        self._last = -1
        return out

    def reset_search(self) -> None:
        """Forget the previous match (the next lookup searches the whole table)."""
        self._last = -1

    def _best_segment(self, q: Array, lo: int, hi: int) -> tuple[int, float, float]:
        a = self.q_samples_rad[lo:hi]
        d = self._seg_d[lo:hi]
        rel = q - a
        t = np.einsum('ij,ij->i', rel, d) / self._seg_len2[lo:hi]
        np.clip(t, 0.0, 1.0, out=t)
        res = rel - t[:, None] * d
        dist2 = np.einsum('ij,ij->i', res, res)
        k = int(np.argmin(dist2))
        return lo + k, float(t[k]), float(dist2[k])

    def accumulate(self, q_samples_rad: ArrayLike, delta_tau_nm: ArrayLike,
                   ) -> TorqueCompensation:
        """One step of the paper's iterative compensation (section 6.2.4, steps 2-3).

        The new table lives on ``q_samples_rad`` (the path just run) and holds
        ``self(q_i) + delta_tau_i``. To make the observer match a reference sensor use
        ``delta_tau = J^T (F_observer - F_sensor)`` (see :func:`compensation_increment`),
        because ``r`` converges to ``tau_ext + model_error - tau_comp``.

        Args:
            q_samples_rad: Joint samples of the run (M, n), rad.
            delta_tau_nm: Torque increments at those samples (M, n), N m, or an (n,) constant.

        Returns:
            A new table (same mode and window); ``self`` is unchanged.
        """
        qs = np.array(q_samples_rad, dtype=np.float64)
        if qs.ndim == 1:
            qs = qs[None, :]
        n = self.n
        require(qs.ndim == 2 and qs.shape[1] == n, ConfigError,
                f'q_samples_rad: expected shape (M, {n}), got {qs.shape}')
        delta = np.array(delta_tau_nm, dtype=np.float64)
        if delta.shape == (n,):
            delta = np.broadcast_to(delta, qs.shape)
        require(delta.shape == qs.shape, ConfigError,
                f'delta_tau_nm: expected shape {qs.shape}, got {delta.shape}')
        return TorqueCompensation(qs, self.lookup(qs) + delta, mode=self.mode,
                                  window=self.window, jump_rad=self.jump_rad)

    # ------------------------------------------------------------------------ files
    def save(self, path: str | Path) -> Path:
        """Write the table to an ``.npz`` file (keys q_samples_rad, tau_nm, mode)."""
        out = Path(path)
        np.savez(out, q_samples_rad=self.q_samples_rad, tau_nm=self.tau_nm,
                 mode=np.array(self.mode))
        return out if out.suffix == '.npz' else out.with_name(out.name + '.npz')

    @classmethod
    def load(cls, path: str | Path) -> TorqueCompensation:
        """Read a table written by :meth:`save` (``.npz``) or a YAML file (``.yaml``)."""
        p = Path(path)
        if p.suffix in ('.yaml', '.yml'):
            return cls.from_yaml(p)
        try:
            with np.load(p, allow_pickle=False) as data:
                mode = str(data['mode']) if 'mode' in data else 'interpolate'
                return cls(data['q_samples_rad'], data['tau_nm'], mode=mode)
        except (OSError, KeyError, ValueError) as exc:
            raise ConfigError(f'compensation file: expected an .npz with q_samples_rad and '
                              f'tau_nm, got {str(p)!r}: {exc}') from exc

    @classmethod
    def from_yaml(cls, path: str | Path) -> TorqueCompensation:
        """Read ``{constant_nm: [6]}`` or ``{q_samples_rad: [[6]...], tau_nm: [[6]...]}``."""
        return cls.from_mapping(read_yaml(path, 'compensation YAML'))

    @classmethod
    def from_mapping(cls, raw: Any) -> TorqueCompensation:
        """Build from a mapping (see :meth:`from_yaml`)."""
        require(isinstance(raw, Mapping), ConfigError,
                f'compensation: expected a mapping, got {describe(raw)}')
        check_keys('compensation', raw,
                   {'constant_nm', 'q_samples_rad', 'tau_nm', 'mode', 'window'})
        if 'constant_nm' in raw:
            require('q_samples_rad' not in raw and 'tau_nm' not in raw, ConfigError,
                    'compensation: expected either constant_nm or a table, got both')
            return cls.constant(raw['constant_nm'])
        require('q_samples_rad' in raw and 'tau_nm' in raw, ConfigError,
                f'compensation: expected constant_nm or q_samples_rad + tau_nm, got '
                f'{sorted(raw)}')
        return cls(raw['q_samples_rad'], raw['tau_nm'], mode=raw.get('mode', 'interpolate'),
                   window=raw.get('window', 16))


def compensation_increment(dynamics: RobotDynamics, q_samples_rad: ArrayLike,
                           wrench_observer_tool0: ArrayLike,
                           wrench_sensor_tool0: ArrayLike) -> Array:
    """Joint-torque increments ``J(q_i)^T (F_observer_i - F_sensor_i)`` (M, n).

    Feeding them to :meth:`TorqueCompensation.accumulate` moves the observer estimate onto
    the sensor value (paper section 6.2.4, step 2), given the sign convention of this module.

    Args:
        dynamics: Nominal dynamics (the observer's).
        q_samples_rad: Joint samples (M, n), rad.
        wrench_observer_tool0: Observer wrenches at those samples (M, 6).
        wrench_sensor_tool0: Reference wrenches in tool0 (M, 6).

    Returns:
        Torque increments (M, n), N m.
    """
    qs = np.array(q_samples_rad, dtype=np.float64).reshape(-1, dynamics.n)
    diff = (np.array(wrench_observer_tool0, dtype=np.float64).reshape(-1, 6)
            - np.array(wrench_sensor_tool0, dtype=np.float64).reshape(-1, 6))
    require(diff.shape == (qs.shape[0], 6), InputError,
            f'wrenches: expected shape ({qs.shape[0]}, 6), got {diff.shape}')
    return np.array([dynamics.jacobian(q).T.dot(w) for q, w in zip(qs, diff)])
