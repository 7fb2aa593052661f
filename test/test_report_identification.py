"""Issue-14 section: stop-transient table and figure (sim_experiments.report.identification)."""

import numpy as np

from sim_experiments.report.identification import (
    STOP_S,
    identification_section,
    stop_transient_table,
)


def _exp1(stop_error_n: float, noise: dict[str, float]) -> dict:
    """A run whose observer is 0.1 N off everywhere and ``stop_error_n`` off in Fx at the end."""
    t = np.arange(0.0, 15.5 + 1e-9, 0.005)
    sensor = np.zeros((t.size, 6))
    observer = sensor + 0.1
    observer[t > 15.5 - 0.2, 0] += stop_error_n
    observer[t < 6.0, 2] += 5.0                       # before the window: not counted
    series = {'t_s': t, 'observer_wrench': observer, 'sensor_filtered_tool0': sensor,
              'sensor_tool0': sensor, 'naive_wrench': sensor}
    return {'metrics': {'window_s': [6.0, 15.5], 'observer_noise_above_10hz': noise,
                        'axes': {ax: {'max_dev': 0.1, 'rmse': 0.1} for ax in ('fx', 'fy', 'fz')}},
            'series': series}


def test_the_stop_table_separates_the_last_half_second_and_shows_the_noise():
    results = {('exp1', 'identified', 0): _exp1(1.9, {'fx': 0.068, 'fz': 0.035}),
               ('exp1', 'identified_fast', 0): _exp1(0.9, {'fx': 0.005, 'fz': 0.038})}
    lines = stop_transient_table(results, 0)
    assert f'last {STOP_S:g} s' in lines[0]
    ident = next(x for x in lines if x.startswith('| `identified` '))
    fast = next(x for x in lines if x.startswith('| `identified_fast`'))
    assert ident == '| `identified` | 0.10 / 2.00 | 0.10 / 0.10 | 0.10 / 0.10 | 0.068 / 0.035 |'
    assert fast.split(' | ')[1] == '0.10 / 1.00' and fast.endswith('0.005 / 0.038 |')
    assert not any('`paper`' in x for x in lines)      # variants that did not run: no row
    assert stop_transient_table({}, 0) == []


def test_the_section_links_the_stop_figure(tmp_path):
    results = {('exp1', 'identified', 0): _exp1(1.9, {}),
               ('exp1', 'identified_fast', 0): _exp1(0.9, {})}
    lines = identification_section(results, ['sim_tuned'], [-40.0], 0, fig_dir=tmp_path,
                                   out_dir=tmp_path)
    assert (tmp_path / 'fig14_exp1_stop_transient.png').stat().st_size > 0
    assert '![stop transient, seed 0](fig14_exp1_stop_transient.png)' in lines
