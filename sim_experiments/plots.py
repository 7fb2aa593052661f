"""Paper-style plots of a run: Fig. 7 (six wrench axes) and Figs. 8, 10, 13 (tool0 Fz)."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from sim_experiments.result import RunResult

Array = NDArray[np.float64]

AXIS_NAMES = ('fx', 'fy', 'fz', 'mx', 'my', 'mz')
AXIS_UNITS = ('N', 'N', 'N', 'N m', 'N m', 'N m')


def pyplot() -> Any:
    """matplotlib.pyplot with the non-interactive Agg backend."""
    import matplotlib

    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    return plt


def plot_six_axes(path: Path, t_s: Array, sensor_raw_tool0: Array, sensor_filtered_tool0: Array,
                  observer_tool0: Array, window_s: Sequence[float], title: str,
                  naive_tool0: Array | None = None) -> Path:
    """Paper Fig. 7 style: raw sensor (blue), filtered sensor (black dashed), observer (red).

    Args:
        path: PNG file to write.
        t_s: Time since motion start (N,).
        sensor_raw_tool0: Raw sensor in tool0 (N, 6).
        sensor_filtered_tool0: Filtered sensor in tool0 (N, 6).
        observer_tool0: Observer estimate (N, 6).
        window_s: Metrics window, shaded.
        title: Figure title.
        naive_tool0: The naive estimate (N, 6), drawn faintly when given.

    Returns:
        ``path``.
    """
    plt = pyplot()
    fig, axes = plt.subplots(3, 2, figsize=(12, 9), sharex=True)
    letters = 'abcdef'
    for i in range(6):
        ax = axes[i % 3, i // 3]
        if naive_tool0 is not None:
            ax.plot(t_s, naive_tool0[:, i], color='0.75', lw=0.5, label='naive J^-T tau')
        ax.plot(t_s, sensor_raw_tool0[:, i], color='tab:blue', lw=0.5, label='sensor (raw)')
        ax.plot(t_s, sensor_filtered_tool0[:, i], 'k--', lw=1.0, label='sensor (filtered)')
        ax.plot(t_s, observer_tool0[:, i], color='tab:red', lw=1.0, label='observer')
        ax.axvspan(window_s[0], window_s[1], color='0.93', zorder=0)
        ax.set_ylabel(f'{AXIS_NAMES[i]} ({AXIS_UNITS[i]})')
        ax.set_title(f'({letters[i]}) {AXIS_NAMES[i]}', fontsize=9)
        ax.grid(True, lw=0.3)
        finite = np.concatenate([sensor_filtered_tool0[:, i], observer_tool0[:, i]])
        lo, hi = float(np.min(finite)), float(np.max(finite))
        pad = max(0.25 * (hi - lo), 0.5 if i < 3 else 0.05)
        ax.set_ylim(lo - pad, hi + pad)
    for ax in axes[-1]:
        ax.set_xlabel('time since motion start (s)')
    axes[0, 0].legend(loc='best', fontsize=7)
    fig.suptitle(title)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def draw_force(ax: Any, t_s: Array, sensor_raw_fz: Array, sensor_filtered_fz: Array,
               observer_fz: Array | None, desired_n: float | None,
               window_s: Sequence[float], title: str, band_n: float = 3.0) -> None:
    """Paper Figs. 8, 10, 13 style into ``ax``: tool0 Fz, sensor, observer, F_d +/- band.

    Args:
        ax: Matplotlib axes to draw into.
        t_s: Time since motion start (N,).
        sensor_raw_fz: Raw sensor Fz in tool0 (N,).
        sensor_filtered_fz: Filtered sensor Fz (N,).
        observer_fz: Observer Fz (N,) or None.
        desired_n: Desired force (None: no band).
        window_s: Metrics window, shaded.
        title: Title.
        band_n: Half width of the green band (the paper: 3 N).
    """
    ax.plot(t_s, sensor_raw_fz, color='tab:blue', lw=0.5, label='sensor (raw)')
    ax.plot(t_s, sensor_filtered_fz, 'k--', lw=1.0, label='sensor (filtered)')
    if observer_fz is not None:
        ax.plot(t_s, observer_fz, color='tab:red', lw=1.0, label='observer')
    if desired_n is not None:
        for sign in (-1.0, 1.0):
            ax.axhline(desired_n + sign * band_n, color='tab:green', ls=':', lw=1.2,
                       label=f'desired +/- {band_n:g} N' if sign < 0 else None)
    ax.axvspan(window_s[0], window_s[1], color='0.93', zorder=0)
    ax.set_xlabel('time since motion start (s)')
    ax.set_ylabel('tool0 Fz (N)')
    ax.set_title(title, fontsize=10)
    ax.grid(True, lw=0.3)
    ax.legend(loc='best', fontsize=7)


def plot_force(path: Path, t_s: Array, sensor_raw_fz: Array, sensor_filtered_fz: Array,
               observer_fz: Array | None, desired_n: float | None,
               window_s: Sequence[float], title: str, band_n: float = 3.0) -> Path:
    """:func:`draw_force` as its own PNG figure.

    Args:
        path: PNG file to write.
        t_s: Time since motion start (N,).
        sensor_raw_fz: Raw sensor Fz in tool0 (N,).
        sensor_filtered_fz: Filtered sensor Fz (N,).
        observer_fz: Observer Fz (N,) or None.
        desired_n: Desired force (None: no band).
        window_s: Metrics window, shaded.
        title: Title.
        band_n: Half width of the green band (the paper: 3 N).

    Returns:
        ``path``.
    """
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(9, 4))
    draw_force(ax, t_s, sensor_raw_fz, sensor_filtered_fz, observer_fz, desired_n, window_s,
               title, band_n)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def plot_run(result: RunResult, out: Path) -> dict[str, Path]:
    """The paper-style plots of one run (Fig. 7 six axes; Figs. 8/10/13 force)."""
    s = result.series
    m = result.metrics
    t = s['t_s']
    window = m['window_s']
    scn = result.scenario
    files: dict[str, Path] = {}
    title = (f'{scn.name}: {m["controller"]}'
             + (f' ({m["force_source"]}-fed, F_d = {m["desired_force_n"]:g} N, gain set '
                f'{m["gain_set"]})' if m['controller'] != 'none' else ' (observer only)')
             + f', {m["profile"]}, seed {m["seed"]}')
    files['plot_axes'] = plot_six_axes(out / 'wrench_axes.png', t, s['sensor_tool0'],
                                       s['sensor_filtered_tool0'], s['observer_wrench'],
                                       window, title)
    files['plot_force'] = plot_force(
        out / 'force_z.png', t, s['sensor_tool0'][:, 2], s['sensor_filtered_tool0'][:, 2],
        s['observer_wrench'][:, 2], m['desired_force_n'], window, title)
    return files
