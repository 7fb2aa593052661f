"""Metrics of DESIGN.md section 9, shared by the in-process runner and the bag analyser.

Definitions:

- *filtered sensor*: the sensor wrench transformed to tool0 (the caller does that with
  :mod:`dobhsmic.core.wrench`), then a zero-phase 2nd-order Butterworth low-pass at 10 Hz
  (``scipy.signal.butter`` + ``filtfilt``, sample rate from the median sample interval, odd
  extension of ``3 fs / cutoff`` samples at both ends);
- *max deviation* ``max |a - b|`` and *RMSE* ``sqrt(mean((a - b)^2))`` over the window
  ``t0 <= t <= t1`` (the window starts 6 s after motion start and ends with the motion);
- *settle time*: the first sample time ``t >= t0`` from which ``|a - b| <= band`` holds for
  every later sample of the record (None when the last sample is outside the band).
  ``observer_settle_time_s`` is that of the observer fz against the filtered sensor fz, with
  ``band`` = ``settle_band_n`` (3 N by default, the paper's +-3 N band), measured from motion
  start; per-axis values are under ``observer_settle_time_per_axis_s``.

:func:`compute_metrics` takes arrays (time since motion start, wrenches (N, 6) in tool0 ON the
robot) and returns the ``metrics.json`` dictionary; a pair the run cannot have is None.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.signal import butter, filtfilt

from dobhsmic.core.errors import InputError, require

Array = NDArray[np.float64]
AXES: tuple[str, ...] = ('fx', 'fy', 'fz', 'mx', 'my', 'mz')
PAIRS: tuple[str, ...] = ('sensor_filtered_vs_desired', 'observer_vs_desired',
                          'observer_vs_sensor_filtered', 'truth_vs_desired',
                          'naive_vs_sensor_filtered')


def sample_rate_hz(t_s: ArrayLike) -> float:
    """Sample rate from the median interval of strictly increasing times.

    Args:
        t_s: Sample times (at least 2).

    Returns:
        ``1 / median(diff(t_s))``.

    Raises:
        InputError: Fewer than two samples or non-increasing times.
    """
    t = np.asarray(t_s, dtype=float)
    require(t.ndim == 1 and t.size >= 2, InputError,
            f't_s: expected at least 2 sample times, got shape {t.shape}')
    dt = np.diff(t)
    require(bool(np.all(dt > 0.0)), InputError,
            't_s: expected strictly increasing times, got a non-positive step at index '
            f'{int(np.argmin(dt))}')
    return float(1.0 / np.median(dt))


def lowpass_zero_phase(t_s: ArrayLike, signal: ArrayLike, cutoff_hz: float = 10.0,
                       order: int = 2) -> Array:
    """Zero-phase Butterworth low-pass (``filtfilt``) along axis 0.

    Args:
        t_s: Sample times (N,).
        signal: Samples (N,) or (N, k).
        cutoff_hz: Cut-off frequency (below Nyquist).
        order: Butterworth order of the designed filter (filtfilt doubles the effective
            order and squares the magnitude response).

    Returns:
        Filtered samples, same shape.
    """
    fs = sample_rate_hz(t_s)
    x = np.asarray(signal, dtype=float)
    require(x.shape[0] == len(np.asarray(t_s)), InputError,
            f'signal: expected {len(np.asarray(t_s))} samples, got {x.shape[0]}')
    require(0.0 < cutoff_hz < 0.5 * fs, InputError,
            f'cutoff_hz: expected a value in (0, {0.5 * fs}), got {cutoff_hz}')
    b, a = butter(order, cutoff_hz, btype='low', fs=fs)
    # Odd extension over three time constants of the filter (3 fs / cutoff samples) keeps
    # the end transients of filtfilt small (scipy's default pads only 9 samples).
    padlen = min(int(3.0 * fs / cutoff_hz), x.shape[0] - 1)
    return np.asarray(filtfilt(b, a, x, axis=0, padlen=padlen), dtype=float)


def filtered_sensor(t_s: ArrayLike, sensor_wrench_tool0: ArrayLike, cutoff_hz: float = 10.0,
                    order: int = 2) -> Array:
    """DESIGN.md's "filtered sensor": 2nd-order 10 Hz zero-phase Butterworth of the wrench.

    Args:
        t_s: Sample times (N,).
        sensor_wrench_tool0: Sensor wrench already transformed to tool0 (N, 6).
        cutoff_hz: Cut-off frequency.
        order: Butterworth order.

    Returns:
        The filtered wrench (N, 6).
    """
    return lowpass_zero_phase(t_s, sensor_wrench_tool0, cutoff_hz, order)


def max_deviation(a: ArrayLike, b: ArrayLike) -> float:
    """``max |a - b|`` (b may be a scalar).

    Args:
        a: Samples.
        b: Samples or a scalar.

    Returns:
        The maximum absolute difference (NaN for an empty window).
    """
    d = np.abs(np.asarray(a, dtype=float) - np.asarray(b, dtype=float))
    return float(d.max()) if d.size else float('nan')


def rmse(a: ArrayLike, b: ArrayLike) -> float:
    """Root-mean-square of ``a - b`` (b may be a scalar).

    Args:
        a: Samples.
        b: Samples or a scalar.

    Returns:
        ``sqrt(mean((a - b)^2))`` (NaN for an empty window).
    """
    d = np.asarray(a, dtype=float) - np.asarray(b, dtype=float)
    return float(np.sqrt(np.mean(d * d))) if d.size else float('nan')


def window_mask(t_s: ArrayLike, t0_s: float, t1_s: float) -> NDArray[np.bool_]:
    """Boolean mask of the samples with ``t0 <= t <= t1``.

    Args:
        t_s: Sample times.
        t0_s: Window start.
        t1_s: Window end.

    Returns:
        The mask.
    """
    t = np.asarray(t_s, dtype=float)
    return (t >= t0_s) & (t <= t1_s)


def settle_time(t_s: ArrayLike, a: ArrayLike, b: ArrayLike, band: float,
                t0_s: float = 0.0) -> float | None:
    """First time ``>= t0`` after which ``|a - b| <= band`` for the rest of the record.

    Args:
        t_s: Sample times (N,).
        a: Samples (N,).
        b: Samples (N,) or a scalar.
        band: Half-width of the band (>= 0).
        t0_s: Earliest time considered (e.g. motion start).

    Returns:
        The settle time (a sample time), or None when the last sample is outside the band
        or no sample is at or after ``t0``.
    """
    t = np.asarray(t_s, dtype=float)
    d = np.abs(np.asarray(a, dtype=float) - np.asarray(b, dtype=float))
    d = np.broadcast_to(d, t.shape)
    sel = t >= t0_s
    if not sel.any():
        return None
    t, d = t[sel], d[sel]
    outside = np.nonzero(d > band)[0]
    if outside.size == 0:
        return float(t[0])
    last = int(outside[-1])
    if last == t.size - 1:
        return None
    return float(t[last + 1])


def _pair(a: Array | None, b: Array | float | None, mask: NDArray[np.bool_]
          ) -> dict[str, float] | None:
    if a is None or b is None:
        return None
    bb = b[mask] if isinstance(b, np.ndarray) else b
    return {'max_dev_n': max_deviation(a[mask], bb), 'rmse_n': rmse(a[mask], bb)}


def _wrench(name: str, value: ArrayLike | None, n: int) -> Array | None:
    if value is None:
        return None
    arr = np.asarray(value, dtype=float)
    require(arr.shape == (n, 6), InputError,
            f'{name}: expected shape ({n}, 6), got {arr.shape}')
    return arr


def _fz_pairs(filt: Array | None, obs: Array | None, truth: Array | None,
              naive: Array | None, desired: float | None, mask: NDArray[np.bool_],
              ) -> dict[str, dict[str, float] | None]:
    """The tool0 Fz comparisons of the metrics window (None where a side is missing)."""
    def fz(w: Array | None) -> Array | None:
        return None if w is None else w[:, 2]

    return {
        'sensor_filtered_vs_desired': _pair(fz(filt), desired, mask),
        'observer_vs_desired': _pair(fz(obs), desired, mask),
        'observer_vs_sensor_filtered': _pair(fz(obs), fz(filt), mask),
        'truth_vs_desired': _pair(fz(truth), desired, mask),
        'naive_vs_sensor_filtered': _pair(fz(naive), fz(filt), mask),
    }


def _observer_axes(t: Array, obs: Array, filt: Array, mask: NDArray[np.bool_],
                   bands: tuple[float, float], motion_start_s: float,
                   ) -> tuple[dict[str, Any], dict[str, float | None]]:
    """Per-axis observer vs filtered sensor: window max deviation and RMSE, settle times.

    Args:
        t: Sample times (N,), s.
        obs: Observer wrench (N, 6) in tool0.
        filt: Filtered sensor wrench (N, 6) in tool0.
        mask: Metrics window (N,).
        bands: Settle bands ``(force_n, moment_nm)``.
        motion_start_s: Motion start; settle times are reported relative to it.

    Returns:
        ``{axis: {'max_dev', 'rmse'}}`` and ``{axis: settle time s or None}``.
    """
    axes: dict[str, Any] = {}
    settle_axes: dict[str, float | None] = {}
    for i, name in enumerate(AXES):
        axes[name] = {'max_dev': max_deviation(obs[mask, i], filt[mask, i]),
                      'rmse': rmse(obs[mask, i], filt[mask, i])}
        band = bands[0] if i < 3 else bands[1]
        st = settle_time(t, obs[:, i], filt[:, i], band, motion_start_s)
        settle_axes[name] = None if st is None else st - motion_start_s
    return axes, settle_axes


def compute_metrics(t_s: ArrayLike, *, observer_wrench_tool0: ArrayLike | None,
                    sensor_wrench_tool0: ArrayLike | None, truth_wrench_tool0: ArrayLike | None,
                    naive_wrench_tool0: ArrayLike | None, desired_force_n: float | None,
                    window_s: tuple[float, float] | None = None, scenario: str = '',
                    profile: str = '', gain_set: str | None = None, controller: str = 'none',
                    force_source: str | None = None, seed: int | None = None,
                    compensation_iterations: int = 0, sim_time_s: float | None = None,
                    wall_time_s: float | None = None, settle_band_n: float = 3.0,
                    settle_band_nm: float = 0.3, cutoff_hz: float = 10.0,
                    motion_start_s: float = 0.0, window_start_after_motion_s: float = 6.0,
                    ) -> dict[str, Any]:
    """Build the ``metrics.json`` dictionary of DESIGN.md section 9.

    Args:
        t_s: Sample times (N,), seconds since motion start.
        observer_wrench_tool0: Observer estimate (N, 6), or None (observer off).
        sensor_wrench_tool0: Raw sensor wrench transformed to tool0 (N, 6), or None.
        truth_wrench_tool0: Exact contact wrench (N, 6), or None.
        naive_wrench_tool0: Naive estimate ``J^-T (tau - tau_model)`` (N, 6), or None.
        desired_force_n: Desired tool0 fz, or None without a force controller.
        window_s: ``(t0, t1)``; default ``(motion_start + 6 s, last sample)``.
        scenario: Scenario name.
        profile: Simulation profile name.
        gain_set: Gain-set name (None without a controller).
        controller: ``hsmic``, ``impedance``, ``proportional`` or ``none``.
        force_source: ``observer`` or ``sensor`` (None without a controller).
        seed: Random seed.
        compensation_iterations: Iterative compensation steps applied (experiment 4).
        sim_time_s: Simulated time (default: span of ``t_s``).
        wall_time_s: Wall-clock time of the run.
        settle_band_n: Band for the force settle times.
        settle_band_nm: Band for the moment settle times.
        cutoff_hz: Filter cut-off of the "filtered sensor".
        motion_start_s: Motion start on the ``t_s`` axis (settle times are measured from it
            and reported relative to it).
        window_start_after_motion_s: Default window start after motion start.

    Returns:
        The metrics dictionary (JSON-serialisable; missing pairs are None).
    """
    t = np.asarray(t_s, dtype=float)
    n = t.size
    obs = _wrench('observer_wrench_tool0', observer_wrench_tool0, n)
    sensor = _wrench('sensor_wrench_tool0', sensor_wrench_tool0, n)
    truth = _wrench('truth_wrench_tool0', truth_wrench_tool0, n)
    naive = _wrench('naive_wrench_tool0', naive_wrench_tool0, n)
    if window_s is None:
        window_s = (motion_start_s + window_start_after_motion_s, float(t[-1]))
    t0, t1 = float(window_s[0]), float(window_s[1])
    mask = window_mask(t, t0, t1)
    filt = filtered_sensor(t, sensor, cutoff_hz) if sensor is not None else None
    desired = None if desired_force_n is None else float(desired_force_n)
    pairs = _fz_pairs(filt, obs, truth, naive, desired, mask)
    axes, settle_axes = None, None
    if obs is not None and filt is not None:
        axes, settle_axes = _observer_axes(t, obs, filt, mask, (settle_band_n, settle_band_nm),
                                           motion_start_s)
    sim_time = float(t[-1] - t[0]) if sim_time_s is None else float(sim_time_s)
    rtf = None
    if wall_time_s is not None and wall_time_s > 0.0:
        rtf = sim_time / float(wall_time_s)
    return {
        'scenario': scenario,
        'profile': profile,
        'gain_set': gain_set,
        'controller': controller,
        'force_source': force_source,
        'desired_force_n': desired,
        'seed': seed,
        'window_s': [t0, t1],
        'compensation_iterations': int(compensation_iterations),
        'pairs': pairs,
        'axes': axes,
        'observer_settle_time_s': None if settle_axes is None else settle_axes['fz'],
        'observer_settle_time_per_axis_s': settle_axes,
        'settle_band_n': settle_band_n,
        'sim_time_s': sim_time,
        'wall_time_s': None if wall_time_s is None else float(wall_time_s),
        'realtime_factor': rtf,
    }
