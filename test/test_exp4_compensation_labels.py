"""Regression: the comparison runs of the iterative compensation name the table's kind.

``run_compensation(..., controller_types=('impedance',))`` used the controller type as the
observer compensation kind (the loop variable shadowed the table's kind), so the impedance
run of experiment 4 failed with ``compensation_kind: expected one of ... got 'impedance'``
and the report lost every experiment-4 result. The simulator is replaced by a stub here (the
test checks the bookkeeping, not the physics); the real validation is
:data:`sim_bridge.experiment.COMPENSATION_KINDS`.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest

from dobhsmic.core.errors import ConfigError
from sim_bridge import compensation, experiment


class _Run:
    def __init__(self, kind: str | None) -> None:
        self.metrics = {'pairs': {'sensor_filtered_vs_desired': {'max_dev_n': 1.0,
                                                                 'rmse_n': 0.5},
                                  'observer_vs_sensor_filtered': None},
                        'observer_compensation': kind}
        q = np.zeros((501, 6))
        q[:, 0] = np.linspace(0.0, 0.1, 501)
        self.series = {'q': q}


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
            if kind not in experiment.COMPENSATION_KINDS:
                raise ConfigError(f'compensation_kind: expected one of '
                                  f'{experiment.COMPENSATION_KINDS}, got {kind!r}')
        calls.append({'type': scenario.controller.type, 'kind': kind})
        return _Run(kind)

    def fake_calibration(scenario: Any, **kw: Any) -> tuple[Any, dict[str, Any]]:
        from dobhsmic.core.observer import TorqueCompensation

        return TorqueCompensation.zeros_along(_Run(None).series['q'][::100]), {}

    monkeypatch.setattr(experiment, 'run_experiment', fake_run)
    monkeypatch.setattr(experiment, 'free_space_calibration', fake_calibration)
    overrides = ['observer.free_space_calibration=true'] if calibrated else []
    scn = experiment.load_scenario('exp4', overrides)
    result = compensation.run_compensation(scn, 0, tmp_path / 'comp.npz', progress=False,
                                           planned=_Planned(),
                                           controller_types=('impedance',))
    assert [c['type'] for c in calls] == ['hsmic', 'impedance']
    expected = 'calibrated_iterative_ft' if calibrated else 'iterative_ft'
    assert calls[-1]['kind'] == expected
    assert result.history[-1]['controller'] == 'impedance'
    assert (tmp_path / 'comp.npz').exists()
