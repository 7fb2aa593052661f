"""The ROS closed loop: the three node processes in lockstep and in real time, and the ring.

Lockstep: ``servo_bridge``, ``disturbance_observer`` and ``hsmic_controller`` as separate
processes (:class:`dobhsmic.tools.bringup.BringUp`) on exp3; the bridge measures itself (its
final ``timing:`` line): the wall time of the cycles after the start-up handshake, so sim
time over wall time, and per cycle the latency from ``/joint_states`` published to the
command received. No extra subscriber perturbs the loop.

Real time: the bridge paced at 1 kHz; its late-cycle count from its ``finished`` line, and,
when it reports one, the joint state -> command latency.

Composed: the same nodes in one ``dobhsmic_container`` process on one executor.

Baseline, same run: the bare ring of :mod:`benchmarks.ring` (same topology and messages,
no compute), as three processes.
"""

from __future__ import annotations

import os
import re
import subprocess
import sys
import time
from typing import Any

TIMING_RE = re.compile(r'timing: (\d+) cycles in ([\d.]+) s wall, sim/wall ([\d.naN]+)'
                       r'(?:; latency joint state -> command over (\d+) cycles: median '
                       r'([\d.]+) ms, p99 ([\d.]+) ms, max ([\d.]+) ms)?')
RING_RE = re.compile(r'ring: (\d+) cycles in ([\d.]+) s, sim/wall ([\d.]+), latency median '
                     r'([\d.]+) ms, p99 ([\d.]+) ms')
LATE_RE = re.compile(r'(\d+) late cycles')


def _env() -> dict[str, str]:
    from dobhsmic.tools.bringup import ensure_ros_environment

    env = ensure_ros_environment(dict(os.environ))
    env['PYTHONUNBUFFERED'] = '1'
    return env


def ring(cycles: int = 3000, timeout_s: float = 120.0) -> dict[str, float]:
    """Run the bare ring once; return ``sim_over_wall``, ``latency_ms_median``/``_p99``."""
    env = _env()
    procs: list[subprocess.Popen[str]] = []
    try:
        for role in ('observer', 'controller', 'bridge'):
            procs.append(subprocess.Popen(
                [sys.executable, '-m', 'benchmarks.ring', role, '--cycles', str(cycles)],
                env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                start_new_session=True))
        out, _ = procs[-1].communicate(timeout=timeout_s)
    finally:
        for proc in procs:
            if proc.poll() is None:
                proc.terminate()
        for proc in procs:
            try:
                proc.wait(10.0)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait(5.0)
    match = RING_RE.search(out or '')
    if match is None:
        raise RuntimeError(f'ring: expected a timing line from the bridge, got {out!r}')
    return {'sim_over_wall': float(match.group(3)),
            'latency_ms_median': float(match.group(4)),
            'latency_ms_p99': float(match.group(5))}


def loop(mode: str, sim_s: float, profile: str = 'paper_like',
         extra: dict[str, dict[str, Any]] | None = None, *, composed: bool = False,
         rt_priority: int = 0) -> dict[str, float]:
    """Run the three nodes once in ``mode`` for ``sim_s`` of sim time; return the figures.

    Args:
        mode: ``lockstep`` or ``realtime``.
        sim_s: Sim time of the run.
        profile: Simulation profile.
        extra: More parameter overrides per node.
        composed: The three nodes in one process on one executor.
        rt_priority: ``SCHED_FIFO`` priority of the bridge and the controller (0: none).

    Returns:
        Lockstep: ``sim_over_wall``, ``latency_ms_median``, ``latency_ms_p99``. Real time:
        ``late_fraction`` (and the latency figures when the bridge reports them).

    Raises:
        RuntimeError: When the run fails or its bridge reports no figures.
    """
    from dobhsmic.tools.bringup import BringUp

    overrides: dict[str, dict[str, Any]] = {
        'servo_bridge': {'duration_s': sim_s, 'scenario': 'exp3', 'profile': profile},
        'hsmic_controller': {'startup.engage_delay_s': 0.5, 'startup.ramp_s': 0.5}}
    if rt_priority:
        for node in ('servo_bridge', 'hsmic_controller'):
            overrides.setdefault(node, {})['realtime.priority'] = int(rt_priority)
    for node, values in (extra or {}).items():
        overrides.setdefault(node, {}).update(values)
    os.environ.update({k: v for k, v in _env().items() if k.startswith('ROS_')})
    up = BringUp(mode=mode, overrides=overrides, output=None, composed=composed)
    up.start()
    try:
        ok = up.wait(timeout_s=600.0)
    finally:
        up.stop()
    lines = up.lines['servo_bridge']
    if not ok:
        raise RuntimeError(f'{mode} run failed: {lines[-5:]}')
    res: dict[str, float] = {}
    timing = next((m for m in map(TIMING_RE.search, lines) if m), None)
    if timing is not None:
        res['sim_over_wall'] = float(timing.group(3))
        if timing.group(4):
            res['latency_ms_median'] = float(timing.group(5))
            res['latency_ms_p99'] = float(timing.group(6))
    finished = next((ln for ln in lines if 'finished at' in ln), '')
    late = LATE_RE.search(finished)
    if mode == 'realtime' and late is not None:
        res['late_fraction'] = int(late.group(1)) / max(1, int(round(sim_s * 1000)))
    if not res:
        raise RuntimeError(f'{mode} run: expected timing lines, got {lines[-5:]}')
    return res


def settle_between_runs(seconds: float = 1.0) -> None:
    """Give DDS a moment to forget the last run's participants."""
    time.sleep(seconds)
