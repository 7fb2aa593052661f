"""In-process and batch speed: one experiment's sim time over wall time, the report's time.

Both go through the ``dobhsmic`` command as a user runs it (a subprocess, so an import or
start-up cost is seen as the user sees it); the experiment's own ``wall_time_s`` (the run,
calibration included, without the process start-up) comes from its ``metrics.json``.
"""

from __future__ import annotations

import json
import os
from pathlib import Path
import resource
import shutil
import subprocess
import sys
import tempfile
import time

ROOT = Path(__file__).resolve().parents[1]


def dobhsmic_command() -> list[str]:
    """The ``dobhsmic`` console script of this interpreter's environment."""
    exe = Path(sys.executable).parent / 'dobhsmic'
    if exe.is_file():
        return [str(exe)]
    found = shutil.which('dobhsmic')
    if found is None:
        raise RuntimeError('expected the dobhsmic command (make setup), found none')
    return [found]


def experiment(calibrate: bool, scenario: str = 'exp3', seed: int = 0,
               timeout_s: float = 1800.0) -> dict[str, float]:
    """Run one in-process experiment (no bag, no plots) and return its timing.

    Args:
        calibrate: With the scenario's free-space calibration pass.
        scenario: Scenario name.
        seed: Seed.
        timeout_s: Upper bound of the run.

    Returns:
        ``sim_over_wall`` (the run's sim time over its wall time), ``wall_s`` (the run),
        ``process_s`` (the whole command), ``sim_s``, ``sim_over_cpu`` (sim time over the
        command's CPU time, start-up included: what an idle core would give at the least,
        little affected by other load).
    """
    with tempfile.TemporaryDirectory(prefix='dobhsmic-bench-') as tmp:
        out = Path(tmp) / 'run'
        cmd = dobhsmic_command() + [
            'experiment', scenario, '--seed', str(seed), '--no-bag', '--no-plots',
            '--set', 'controller.desired_force_n=-40', '--set', 'controller.gain_set=sim_tuned',
            '--set', f'observer.free_space_calibration={"true" if calibrate else "false"}',
            '--out', str(out)]
        t0 = time.perf_counter()
        cpu0 = _children_cpu_s()
        subprocess.run(cmd, check=True, cwd=ROOT, stdout=subprocess.DEVNULL,
                       stderr=subprocess.PIPE, timeout=timeout_s, env=dict(os.environ))
        cpu_s = _children_cpu_s() - cpu0
        process_s = time.perf_counter() - t0
        metrics = json.loads((out / 'metrics.json').read_text())
    sim_s = float(metrics['sim_time_s'])
    wall_s = float(metrics['wall_time_s'])
    return {'sim_over_wall': sim_s / wall_s, 'wall_s': wall_s, 'process_s': process_s,
            'sim_s': sim_s, 'sim_over_cpu': sim_s / cpu_s}


def _children_cpu_s() -> float:
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return float(usage.ru_utime + usage.ru_stime)


def report(seeds: str = '0-4', workers: int = 2, timeout_s: float = 7200.0) -> dict[str, float]:
    """Time ``dobhsmic report --seeds SEEDS`` into a scratch directory.

    Args:
        seeds: The seeds argument.
        workers: Worker processes.
        timeout_s: Upper bound.

    Returns:
        ``wall_s``: the command's wall time, s.
    """
    with tempfile.TemporaryDirectory(prefix='dobhsmic-bench-report-') as tmp:
        cmd = dobhsmic_command() + [
            'report', '--seeds', seeds, '--workers', str(workers),
            '--out', str(Path(tmp) / 'RESULTS.md'), '--work-dir', str(Path(tmp) / 'work')]
        t0 = time.perf_counter()
        subprocess.run(cmd, check=True, cwd=ROOT, stdout=subprocess.DEVNULL,
                       stderr=subprocess.PIPE, timeout=timeout_s)
        return {'wall_s': time.perf_counter() - t0}
