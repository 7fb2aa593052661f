"""The paper's numbers (section 6.2, Tables 3-6) and the targets the report checks."""

from __future__ import annotations

EXP1_TARGETS = (('fz', 1.5), ('fy', 1.5), ('fx', 3.0))
EXP1_SETTLE_TARGET_S = 1.0
EXP1_NAIVE_RATIO_TARGET = 1.0 / 3.0
EXP3_TARGETS_N = (1.5, 0.5)
"""Experiment 3: filtered sensor vs desired (max deviation, RMSE), N."""
EXP4_TARGETS_N = (1.5, 0.5)
"""Experiment 4 after the iterative compensation: (max deviation, RMSE), N."""
EXP4_HALVING_TARGET = 0.5
"""Experiment 4: compensated / uncompensated RMSE at most this."""

# Issue 14 (identify once, track any path): worst over seeds.
ISSUE14_EXP1_MAX_N = {'fz': 1.0, 'fy': 1.0, 'fx': 2.0}
"""Experiment 1: observer vs filtered sensor, max per axis, N."""
ISSUE14_EXP2_MAX_N = 0.2
"""Experiment 2 (sensor-fed): max fluctuation over the whole window, N."""
ISSUE14_EXP3_TARGETS_N = (1.0, 0.25)
"""Experiment 3: (max deviation, RMSE), N."""
ISSUE14_EXP4_TARGETS_N = (0.7, 0.2)
"""Experiment 4 without iterative compensation: (max deviation, RMSE), N."""
ISSUE14_RATIO_TARGET = 0.8
"""HSMIC / impedance RMSE on experiment 4 at most this."""

# The paper's numbers (section 6.2; Tables 3-6).
PAPER_EXP1 = {'fx': 7.0, 'fy': 2.5, 'fz': 3.0, 'mx': 2.5, 'my': 3.0, 'mz': 0.1}
PAPER_EXP1_SETTLE = {'fx': 6.0, 'fy': 6.0, 'fz': 2.0}
PAPER_EXP2_BAND_N = 0.2
PAPER_TABLE3 = {  # desired: (sensor-desired max, rmse, observer-desired max, rmse, obs-sensor)
    -30.0: (2.97, 1.37, 2.91, 1.35, 3.60, 1.59),
    -40.0: (3.39, 1.29, 2.67, 0.87, 4.15, 1.41),
    -60.0: (3.17, 1.05, 3.05, 0.87, 3.96, 1.16),
}
PAPER_TABLE4 = {'observer_vs_desired': (4.5435, 0.8250),
                'sensor_filtered_vs_desired': (5.6338, 1.7167),
                'observer_vs_sensor_filtered': (5.6250, 1.9019)}
PAPER_TABLE5 = {'observer_vs_desired': (1.1515, 0.4122),
                'sensor_filtered_vs_desired': (2.7768, 0.8402),
                'observer_vs_sensor_filtered': (2.6767, 0.8482)}
PAPER_TABLE6 = {'observer_vs_desired': (1.2890, 0.4028),
                'sensor_filtered_vs_desired': (2.8464, 1.0827),
                'observer_vs_sensor_filtered': (3.0292, 1.1311)}
AXES = ('fx', 'fy', 'fz', 'mx', 'my', 'mz')
PAIR_LABELS = {'sensor_filtered_vs_desired': 'filtered sensor vs desired',
               'observer_vs_desired': 'observer vs desired',
               'observer_vs_sensor_filtered': 'observer vs filtered sensor',
               'naive_vs_sensor_filtered': 'naive J^-T tau vs filtered sensor',
               'truth_vs_desired': 'exact contact vs desired'}
