"""sim_experiments.sweep and executors: the grid, and parallel runs equal to the serial run.

The same tiny grid (two desired forces, a 0.5 s motion) runs serially in this process, on
two local worker processes and on a local two-worker Dask cluster started here; every point's
metrics (apart from the wall-clock ones) must be identical, in grid order.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pytest

from dobhsmic.core.errors import ConfigError
from sim_experiments.executors import Job, executor, run_jobs
from sim_experiments.sweep import (
    WALL_CLOCK_KEYS,
    Axis,
    grid,
    parse_axis,
    point_name,
    point_overrides,
    run_sweep,
)

SHORT = ('motion.length_m=0.005', 'timing.engage_delay_s=0.1', 'timing.ramp_s=0.1',
         'timing.window_start_s=0.3')
AXES = (Axis('controller.desired_force_n', (-30.0, -45.0)),)


def test_axis_parsing_and_grid_order() -> None:
    assert parse_axis('controller.desired_force_n=-30,-40').values == (-30, -40)
    assert parse_axis('observer.k_i=[[1, 2], [3, 4]]').values == ([1, 2], [3, 4])
    assert parse_axis('controller.type=hsmic,impedance').values == ('hsmic', 'impedance')
    points = grid([Axis('a', (1, 2)), Axis('b', ('x', 'y', 'z'))])
    assert points[:4] == [{'a': 1, 'b': 'x'}, {'a': 1, 'b': 'y'}, {'a': 1, 'b': 'z'},
                          {'a': 2, 'b': 'x'}]
    assert point_overrides({'o.k_i': [1, 2.5], 'c.type': 'hsmic'}) == [
        'o.k_i=[1, 2.5]', 'c.type="hsmic"']
    assert point_name({'controller.desired_force_n': -40.0}) == 'desired_force_n_-40.0'
    for bad in ('novalue', '=1,2', 'k=[]', 'k=[1, 2'):
        with pytest.raises(ConfigError):
            parse_axis(bad)
    with pytest.raises(ConfigError):
        grid([Axis('a', (1,)), Axis('a', (2,))])


def _failing(x: int) -> int:
    if x == 2:
        raise ValueError('two')
    return x * 10


def test_run_jobs_collects_results_and_errors_by_key() -> None:
    jobs = [Job(('k', i), _failing, (i,)) for i in range(4)]
    for workers in (0, 2):
        with executor(workers) as pool:
            results, errors = run_jobs(jobs, pool)
        assert results == {('k', 0): 0, ('k', 1): 10, ('k', 3): 30}
        assert errors == {('k', 2): 'ValueError: two'}


def _comparable(result: dict[str, Any]) -> list[Any]:
    out = []
    for entry in result['points']:
        metrics = {k: v for k, v in entry['metrics'].items() if k not in WALL_CLOCK_KEYS}
        out.append((entry['point'], json.dumps(metrics, sort_keys=True, default=float)))
    return out


@pytest.fixture(scope='module')
def serial(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Any]:
    out = tmp_path_factory.mktemp('serial')
    result = run_sweep('exp3', AXES, SHORT, out, workers=0, progress=False)
    assert (out / 'sweep.csv').read_text().count('\n') == 3
    assert all('metrics' in p for p in result['points'])
    return result


def test_local_processes_equal_the_serial_run(serial: dict[str, Any], tmp_path: Path) -> None:
    parallel = run_sweep('exp3', AXES, SHORT, tmp_path, workers=2, progress=False)
    assert _comparable(parallel) == _comparable(serial)
    saved = json.loads((tmp_path / 'sweep.json').read_text())
    assert [p['point'] for p in saved['points']] == [p['point'] for p in serial['points']]
    assert len(list((tmp_path / 'runs').iterdir())) == 2


def test_dask_cluster_equals_the_serial_run(serial: dict[str, Any], tmp_path: Path) -> None:
    distributed = pytest.importorskip('distributed')
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as cluster:
        result = run_sweep('exp3', AXES, SHORT, tmp_path, scheduler=cluster.scheduler_address,
                           progress=False)
    assert result['executor'].startswith('tcp://')
    assert _comparable(result) == _comparable(serial)


def test_unreachable_scheduler_is_a_clear_error() -> None:
    pytest.importorskip('distributed')
    with pytest.raises(ConfigError, match='reachable Dask scheduler'):
        with executor(2, 'tcp://127.0.0.1:9', connect_timeout_s=2.0):
            pass
