"""The report's figures, like the paper's Figs. 7, 8, 10 and 13 (first seed)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from sim_experiments.plots import draw_force, plot_six_axes, pyplot


def figure_exp1(results: dict[tuple[Any, ...], dict[str, Any]], seed: int,
                fig_dir: Path, variant: str = 'paper') -> Path | None:
    """Fig. 7 analog of one experiment-1 variant (first seed), or None without its series."""
    r = results.get(('exp1', variant, seed))
    if not r or r.get('series') is None:
        return None
    s = r['series']
    m = r['metrics']
    suffix = '' if variant == 'paper' else f'_{variant}'
    label = (m.get('observer_variant') or {}).get('label', variant)
    return plot_six_axes(fig_dir / f'fig07_exp1_observer_vs_sensor{suffix}.png', s['t_s'],
                         s['sensor_tool0'], s['sensor_filtered_tool0'], s['observer_wrench'],
                         m['window_s'], f'Experiment 1 (Fig. 7 analog), {m["profile"]}, seed '
                         f'{seed}\n{label}', naive_tool0=s['naive_wrench'])


def figure_forces(results: dict[tuple[Any, ...], dict[str, Any]], exp: str, gs: str,
                  forces: list[float], seed: int, fig_dir: Path,
                  kind: str | None) -> Path | None:
    """Fig. 8 (exp2) or Fig. 10 (exp3) analog: one Fz panel per desired force."""
    keys = []
    for f in forces:
        key = (exp, gs, seed, f) + ((kind,) if kind else ())
        if key in results and results[key].get('series') is not None:
            keys.append((f, key))
    if not keys:
        return None
    plt = pyplot()
    fig, axes = plt.subplots(len(keys), 1, figsize=(9, 3.2 * len(keys)))
    axes = np.atleast_1d(axes)
    for ax, (f, key) in zip(axes, keys):
        s = results[key]['series']
        m = results[key]['metrics']
        draw_force(ax, s['t_s'], s['sensor_tool0'][:, 2], s['sensor_filtered_tool0'][:, 2],
                   s['observer_wrench'][:, 2] if exp == 'exp3' else None, f, m['window_s'],
                   f'{exp} F_d = {f:g} N, {m["controller"]} ({m["force_source"]}-fed), gain set '
                   f'{gs}, seed {seed}')
    fig.tight_layout()
    name = {'exp2': 'fig08_exp2_sensor_fed', 'exp3': 'fig10_exp3_observer_fed'}[exp]
    path = fig_dir / f'{name}_{gs}.png'
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


def figure_exp4(results: dict[tuple[Any, ...], dict[str, Any]], gs: str, seed: int,
                fig_dir: Path) -> Path | None:
    """Fig. 13 analog: planned path without control, HSMIC before/after, impedance."""
    r = results.get(('exp4', gs, seed))
    if not r or r.get('series') is None:
        return None
    plt = pyplot()
    fig, axes = plt.subplots(4, 1, figsize=(9, 12))
    titles = (('no_controller', '(a) planned trajectory, no force controller'),
              ('uncompensated', '(b) HSMIC without compensation'),
              ('compensated', f'(c) HSMIC, {r["iterations"]} compensation iterations'),
              ('impedance', f'(d) ordinary impedance, {r["iterations"]} iterations'))
    for ax, (key, title) in zip(axes, titles):
        s = r['series'][key]
        m = r['metrics'][key]
        draw_force(ax, s['t_s'], s['sensor_tool0'][:, 2], s['sensor_filtered_tool0'][:, 2],
                   s['observer_wrench'][:, 2], None if key == 'no_controller' else -10.0,
                   m['window_s'], f'{title} (gain set {gs}, seed {seed})')
    fig.tight_layout()
    path = fig_dir / f'fig13_exp4_curved_{gs}.png'
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


def figure_stop_transient(results: dict[tuple[Any, ...], dict[str, Any]], seed: int,
                          fig_dir: Path, variants: tuple[str, ...], last_s: float = 2.0,
                          ) -> Path | None:
    """Issue 14, item 3: observer minus filtered sensor, Fx and Fz, the window's last seconds.

    One line per experiment-1 variant (first seed); None without their series.
    """
    have = [v for v in variants
            if (results.get(('exp1', v, seed)) or {}).get('series') is not None]
    if not have:
        return None
    plt = pyplot()
    fig, axes = plt.subplots(2, 1, figsize=(9, 6), sharex=True)
    end = 0.0
    for v in have:
        r = results[('exp1', v, seed)]
        s, w_end = r['series'], float(r['metrics']['window_s'][1])
        end = w_end
        sel = (s['t_s'] > w_end - last_s) & (s['t_s'] <= w_end)
        err = s['observer_wrench'] - s['sensor_filtered_tool0']
        for ax, i in zip(axes, (0, 2)):
            ax.plot(s['t_s'][sel], err[sel, i], label=v, lw=1.0)
    for ax, name in zip(axes, ('Fx', 'Fz')):
        ax.axvline(end - 0.5, color='k', lw=0.6, ls='--')
        ax.set_ylabel(f'{name} observer - filtered sensor (N)')
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=8)
    axes[1].set_xlabel(f't (s); the motion stops at the window end ({end:.1f} s); dashed: '
                       'its last 0.5 s')
    fig.suptitle(f'Experiment 1, seed {seed}: the stop transient (issue 14, item 3)')
    fig.tight_layout()
    path = fig_dir / 'fig14_exp1_stop_transient.png'
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path
