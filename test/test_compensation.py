"""The iterative compensation of experiment 4 (sim_experiments.compensation).

A short experiment 4 checks that one iteration helps; a stubbed simulator checks the
bookkeeping: the comparison runs (``controller_types``) label the observer with the table's
kind (:data:`sim_experiments.models.COMPENSATION_KINDS`), not with their controller type.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest

from dobhsmic.core.errors import ConfigError
from sim_experiments import compensation
from sim_experiments.loading import load_scenario
from sim_experiments.models import COMPENSATION_KINDS

SHORT_CONTROL = ('motion.length_m=0.05', 'timing.engage_delay_s=1.0', 'timing.ramp_s=1.5',
                 'timing.window_start_s=3.0')


class _Run:
    def __init__(self, kind: str | None) -> None:
        self.metrics = {'pairs': {'sensor_filtered_vs_desired': {'max_dev_n': 1.0,
                                                                 'rmse_n': 0.5},
                                  'observer_vs_sensor_filtered': None},
                        'observer_compensation': kind}
        q = np.zeros((501, 6))
        q[:, 0] = np.linspace(0.0, 0.1, 501)
        tool = np.zeros((501, 3))
        tool[:, 0] = np.linspace(0.3, 0.35, 501)
        self.series = {'t_s': np.linspace(0.0, 5.0, 501), 'q': q, 'dq': np.zeros((501, 6)),
                       'tau': np.zeros((501, 6)), 'observer_wrench': np.zeros((501, 6)),
                       'sensor_tool0': np.zeros((501, 6)), 'tool_position_m': tool}


class _Planned:
    file = None


@pytest.mark.parametrize('calibrated', [False, True])
def test_comparison_runs_use_the_table_kind_not_the_controller_type(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch, calibrated: bool) -> None:
    calls: list[dict[str, Any]] = []

    def fake_run(scenario: Any, out_dir: Any, progress: bool = True, **kw: Any) -> _Run:
        kind = kw.get('compensation_kind')
        if kw.get('compensation') is not None:
            # What run_experiment validates for a given table.
            if kind not in COMPENSATION_KINDS:
                raise ConfigError(f'compensation_kind: expected one of '
                                  f'{COMPENSATION_KINDS}, got {kind!r}')
        calls.append({'type': scenario.controller.type, 'kind': kind})
        return _Run(kind)

    def fake_calibration(scenario: Any, **kw: Any) -> tuple[Any, dict[str, Any]]:
        from dobhsmic.core.observer import TorqueCompensation

        return TorqueCompensation.zeros_along(_Run(None).series['q'][::100]), {}

    monkeypatch.setattr(compensation, 'run_experiment', fake_run)
    monkeypatch.setattr(compensation, 'free_space_calibration', fake_calibration)
    overrides = ['observer.free_space_calibration=true'] if calibrated else []
    scn = load_scenario('exp4', overrides)
    result = compensation.run_compensation(scn, 0, tmp_path / 'comp.npz', progress=False,
                                           planned=_Planned(),
                                           controller_types=('impedance',))
    assert [c['type'] for c in calls] == ['hsmic', 'impedance']
    expected = 'calibrated_iterative_ft' if calibrated else 'iterative_ft'
    assert calls[-1]['kind'] == expected
    assert result.history[-1]['controller'] == 'impedance'
    assert (tmp_path / 'comp.npz').exists()


def test_exp4_compensation_helps(tmp_path: Path) -> None:
    scn = load_scenario('exp4', SHORT_CONTROL)
    result = compensation.run_compensation(scn, 1, tmp_path / 'comp.npz', progress=False)
    assert (tmp_path / 'comp.npz').exists()
    before: Any = result.history[0]['observer_vs_sensor_filtered']
    after: Any = result.history[1]['observer_vs_sensor_filtered']
    # One iteration must cut the observer's error against the sensor by at least 30 %.
    assert after['rmse_n'] < 0.7 * before['rmse_n']
    first, second = result.runs[0], result.runs[1]
    assert second.metrics['compensation_iterations'] == 1
    assert np.abs(first.series['tau_compensation']).max() == 0.0
    assert np.abs(second.series['tau_compensation']).max() > 0.0
    # The planned path is linear in X and Y and follows the curved surface in Z.
    assert result.planned_path_file is not None
    planned = np.load(result.planned_path_file)['positions_m']
    xy = planned[:, :2] - planned[0, :2]
    direction = np.array([1.0, 0.3]) / np.hypot(1.0, 0.3)
    lateral = xy[:, 0] * direction[1] - xy[:, 1] * direction[0]
    assert np.abs(lateral).max() < 1e-3
    assert np.ptp(planned[:, 2]) > 5e-4
