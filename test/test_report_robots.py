"""The report's table of robots (sim_experiments.report.robots): jobs, domains, the table."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from sim_experiments.report import robots


def _metrics(rmse: float, peak: float) -> dict[str, Any]:
    pair = {'rmse_n': rmse, 'max_dev_n': peak}
    return {'pairs': {'sensor_filtered_vs_desired': pair, 'truth_vs_desired': pair,
                      'observer_vs_sensor_filtered': pair}, 'wall_time_s': 12.0}


def test_one_job_per_arm_each_in_its_own_domain(tmp_path: Path) -> None:
    jobs = robots.robot_jobs(3, False, tmp_path)
    assert [key for key, _, _ in jobs] == [('robot', arm, 3) for arm, _, _ in robots.ARMS]
    domains = [args[-1] for _, _, args in jobs]
    assert len(set(domains)) == len(domains)
    assert all(1 <= d <= 101 for d in domains)
    assert robots.robot_domains(3, base=100) == [1, 2, 3]
    assert robots.robot_domains(2, base=29) == [31, 32]


def test_job_runs_the_arms_scenario_through_ros_in_its_domain(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    seen: dict[str, Any] = {}

    def fake_run(scenario: Any, out: Path, *, plots: bool, output: Any) -> dict[str, Any]:
        seen.update(arm=scenario.arm, force=scenario.controller.desired_force_n,
                    gains=scenario.controller.gain_set,
                    calibrated=scenario.observer.free_space_calibration,
                    domain=os.environ['ROS_DOMAIN_ID'], out=out)
        out.mkdir(parents=True)
        t = np.arange(0.0, 1.0, 0.001)
        np.savez(out / 'series.npz', t_s=t, sensor_filtered_tool0=np.zeros((len(t), 6)))
        return _metrics(0.2, 0.6)

    monkeypatch.setattr('sim_experiments.ros_run.run_through_ros', fake_run)
    monkeypatch.setenv('ROS_DOMAIN_ID', '7')
    result = robots.job_robot('panda', 0, True, str(tmp_path), 42)
    assert seen == {'arm': 'panda', 'force': -40.0, 'gains': 'sim_tuned', 'calibrated': True,
                    'domain': '42', 'out': tmp_path / 'robot_panda_s0'}
    assert result['metrics']['pairs']['sensor_filtered_vs_desired']['rmse_n'] == 0.2
    assert len(result['series']['t_s']) == 100


def test_table_rows_verdicts_failures_and_figure(tmp_path: Path) -> None:
    t = np.arange(0.0, 10.0, 0.01)
    fz = np.zeros((len(t), 6))
    fz[:, 2] = -40.0
    results = {('robot', 'rb03a1_like', 0): {'metrics': _metrics(0.196, 0.541),
                                             'series': {'t_s': t, 'sensor_filtered_tool0': fz}},
               ('robot', 'ur5', 0): {'metrics': _metrics(0.6, 0.9), 'series': None}}
    errors = {('robot', 'panda', 0): 'ConfigError: ROS run of exp3: expected the bridge'}
    lines = robots.robots_section(results, errors, tmp_path, tmp_path)
    text = '\n'.join(lines)
    assert '| RB03A1-like | 6 | 0.196 / 0.541 |' in text and '| met |' in text
    assert '| UR5 | 6 | 0.600 / 0.900 |' in text and '| missed |' in text
    assert '| Panda | 7 (+2 fingers) | failed: ConfigError' in text
    assert (tmp_path / 'robots_fz.png').exists() and 'robots_fz.png' in text
    assert robots.robots_section({}, {}, tmp_path, tmp_path) == []
