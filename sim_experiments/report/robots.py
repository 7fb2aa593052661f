"""The report's table of robots: an exp3-like scenario on each arm through the ROS nodes.

Issue 13: experiment 3 at ``F_d = -40 N`` (``sim_tuned`` gains, the sensor-free free-space
calibration, ``paper_like`` scaled to the arm) on the RB03A1-like arm, the UR5 and the
Panda, each through ``servo_bridge``, ``disturbance_observer`` and ``hsmic_controller`` in
lockstep (:func:`sim_experiments.ros_run.run_through_ros`), the bag analysed by
``dobhsmic analyze``. One job per arm (the report's executor runs them beside the other
jobs), each in a ROS domain of its own so that parallel runs never see each other. Target:
filtered sensor vs desired RMSE <= 0.5 N and max <= 2.0 N over the metrics window.
"""

from __future__ import annotations

import os
from pathlib import Path
import random
from typing import Any

import numpy as np

from sim_experiments.report.stats import Results, fmt

ARMS = (('rb03a1_like', 'RB03A1-like', '6'), ('ur5', 'UR5', '6'),
        ('panda', 'Panda', '7 (+2 fingers)'))
"""Arm YAML name, label, joints."""
OVERRIDES = ('controller.desired_force_n=-40', 'controller.gain_set=sim_tuned',
             'observer.free_space_calibration=true')
TARGET_RMSE_N = 0.5
TARGET_MAX_N = 2.0
PAIRS = (('sensor_filtered_vs_desired', 'filtered sensor vs desired'),
         ('truth_vs_desired', 'true contact vs desired'),
         ('observer_vs_sensor_filtered', 'observer vs filtered sensor'))
FIGURE_DECIMATION = 10


def robot_domains(count: int, base: int | None = None) -> list[int]:
    """``count`` distinct ROS domains after ``base`` (default: this process's, or random)."""
    if base is None:
        text = os.environ.get('ROS_DOMAIN_ID', '')
        base = int(text) if text.isdigit() else random.randint(1, 101)
    return [(base + 1 + i) % 101 + 1 for i in range(count)]


def job_robot(arm: str, seed: int, quick: bool, work_dir: str, domain: int) -> dict[str, Any]:
    """One arm's exp3-like run through the three ROS nodes (in a worker process)."""
    from sim_experiments.report.jobs import _scenario
    from sim_experiments.ros_run import run_through_ros

    os.environ['ROS_DOMAIN_ID'] = str(domain)
    os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    scenario = _scenario('exp3', seed, quick, (*OVERRIDES, f'arm={arm}'))
    out = Path(work_dir) / f'robot_{arm}_s{seed}'
    with open(out.parent / f'robot_{arm}_s{seed}_nodes.log', 'w', encoding='utf-8') as log:
        metrics = run_through_ros(scenario, out, plots=False, output=log)
    series: dict[str, Any] | None = None
    series_file = out / 'series.npz'
    if series_file.exists():
        with np.load(series_file) as data:
            sl = slice(None, None, FIGURE_DECIMATION)
            series = {k: np.asarray(data[k][sl]) for k in ('t_s', 'sensor_filtered_tool0')
                      if k in data.files}
    return {'metrics': metrics, 'series': series, 'arm': arm}


def robot_jobs(seed: int, quick: bool, work: Path) -> list[tuple[tuple[Any, ...], Any,
                                                                  tuple[Any, ...]]]:
    """``(key, function, args)`` of the robot rows: one job per arm, own ROS domain each."""
    domains = robot_domains(len(ARMS))
    return [(('robot', arm, seed), job_robot, (arm, seed, quick, str(work), domain))
            for (arm, _, _), domain in zip(ARMS, domains)]


def _cells(metrics: dict[str, Any], pair: str) -> str:
    p = (metrics.get('pairs') or {}).get(pair)
    return '-' if not p else f'{fmt(p["rmse_n"], 3)} / {fmt(p["max_dev_n"], 3)}'


def _verdict(metrics: dict[str, Any]) -> str:
    p = (metrics.get('pairs') or {}).get('sensor_filtered_vs_desired')
    if not p:
        return '-'
    ok = p['rmse_n'] <= TARGET_RMSE_N and p['max_dev_n'] <= TARGET_MAX_N
    return 'met' if ok else 'missed'


def robots_section(results: Results, errors: dict[tuple[Any, ...], str],
                   fig_dir: Path, out_dir: Path) -> list[str]:
    """The table of robots (module docstring) and its figure; nothing without robot jobs."""
    keys = [k for k in list(results) + list(errors) if k[0] == 'robot']
    if not keys:
        return []
    seed = keys[0][2]
    lines = ['## Robots: an exp3-like scenario on three arms through the ROS nodes\n',
             f'Experiment 3 at F_d = -40 N (`sim_tuned`, sensor-free free-space calibration, '
             f'`paper_like` scaled to each arm, seed {seed}) through `servo_bridge`, '
             '`disturbance_observer` and `hsmic_controller` in lockstep, the bag analysed by '
             '`dobhsmic analyze` (docs/ANY_ARM.md). Target (issue 13): filtered sensor vs '
             f'desired RMSE <= {TARGET_RMSE_N} N and max <= {TARGET_MAX_N} N.\n',
             '| arm | joints | ' + ' | '.join(f'{label} RMSE / max (N)' for _, label in PAIRS)
             + ' | target | ROS run wall (s) |',
             '|---|---|' + '---|' * (len(PAIRS) + 2)]
    for arm, label, joints in ARMS:
        key = ('robot', arm, seed)
        if key in errors:
            lines.append(f'| {label} | {joints} | failed: {errors[key][:120]} |'
                         + ' |' * (len(PAIRS) + 1))
            continue
        if key not in results:
            continue
        m = results[key]['metrics']
        cells = ' | '.join(_cells(m, pair) for pair, _ in PAIRS)
        lines.append(f'| {label} | {joints} | {cells} | {_verdict(m)} | '
                     f'{fmt(m.get("wall_time_s"), 0)} |')
    fig = _figure(results, seed, fig_dir)
    if fig is not None:
        lines.append(f'\n![Robots: filtered sensor Fz]({fig.relative_to(out_dir).as_posix()})\n')
    lines.append('')
    return lines


def _figure(results: Results, seed: int, fig_dir: Path) -> Path | None:
    """Filtered sensor Fz of each arm over time (None without series)."""
    import matplotlib

    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    curves: list[tuple[str, dict[str, Any]]] = []
    for arm, label, _ in ARMS:
        series = results.get(('robot', arm, seed), {}).get('series')
        if series and 'sensor_filtered_tool0' in series:
            curves.append((label, series))
    if not curves:
        return None
    fig, ax = plt.subplots(figsize=(8, 3.5))
    for label, s in curves:
        ax.plot(s['t_s'], np.asarray(s['sensor_filtered_tool0'])[:, 2], label=label, lw=0.9)
    ax.axhline(-40.0, color='k', lw=0.6, ls='--', label='desired')
    ax.set_xlabel('time since motion start (s)')
    ax.set_ylabel('filtered sensor Fz (N)')
    ax.set_ylim(-44.0, -36.0)
    ax.legend(loc='lower right', fontsize=8)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    path = fig_dir / 'robots_fz.png'
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
