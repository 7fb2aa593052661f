"""The sensor-free free-space calibration table (dobhsmic.core.calibration), no simulator."""

from __future__ import annotations

import numpy as np
import numpy.testing as npt

from dobhsmic.core.calibration import calibration_table, table_sample_indices
from dobhsmic.core.filters import observer_lowpass
from dobhsmic.core.ripple import ripple_torque

DT_S = 0.001
GAIN = 50.0
LIFT_M = 0.02
Q_OFFSET = np.array([0.0, 0.02, -0.03, 0.0, 0.01, 0.0])   # contact = lifted + offset


def _lifted_run() -> dict[str, np.ndarray]:
    """A lifted run: joints at 50 mrad/s, residual = slow model error + motor ripple."""
    t = np.arange(0.0, 4.0, DT_S)
    q = np.column_stack([0.3 + 0.05 * t] * 6)
    slow = np.outer(0.5 + 0.2 * np.sin(0.4 * t), [1.0, -2.0, 0.5, 0.1, 0.2, 0.0])
    w = np.array([0.0, 6 * 80.9656, 6 * 72.4678, 0.0, 0.0, 0.0])
    coef = np.zeros((6, 2))
    coef[1] = (0.4, -0.1)
    coef[2] = (-0.05, 0.2)
    r = observer_lowpass(slow + ripple_torque(q, coef, w), GAIN, DT_S)
    # tool0 x encodes the time, so the stand-in IK below can tell the sample apart.
    position = np.column_stack([t, np.zeros_like(t), np.full_like(t, 0.3)])
    rotation = np.repeat(np.diag([1.0, -1.0, -1.0])[None], len(t), axis=0)
    return {'t': t, 'q': q, 'slow': slow, 'w': w, 'coef': coef, 'r': r, 'position': position,
            'rotation': rotation}


def test_table_maps_the_model_error_and_the_ripple_onto_the_contact_path() -> None:
    run = _lifted_run()
    targets: list[np.ndarray] = []

    def solve(target: np.ndarray, seed: np.ndarray) -> np.ndarray:
        targets.append(target.copy())
        t = target[0, 3]
        return 0.3 + 0.05 * t + Q_OFFSET            # the contact pose below the lifted one

    q_c, tau = calibration_table(run['q'], run['r'], run['position'], run['rotation'],
                                 lift_m=LIFT_M, smoothing_s=0.3, gain_per_s=GAIN, dt_s=DT_S,
                                 solve_ik=solve, q_seed=run['q'][0] + Q_OFFSET,
                                 ripple_cycles_per_rad=run['w'])
    idx = table_sample_indices(len(run['t']), 0.01, DT_S)
    assert len(q_c) == len(tau) == len(idx) and idx[-1] == len(run['t']) - 1
    # The IK is asked for the recorded tool pose lowered by the lift, nothing else.
    npt.assert_allclose(targets[5][:3, 3], run['position'][idx[5]] - [0.0, 0.0, LIFT_M],
                        atol=1e-12)
    npt.assert_allclose(targets[5][:3, :3], run['rotation'][idx[5]], atol=1e-12)
    npt.assert_allclose(q_c, run['q'][idx] + Q_OFFSET, atol=1e-12)
    # Away from the ends (start transient, edge padding): the slow model error (lagged by
    # the observer, 1/K_I = 20 ms) plus the ripple at the CONTACT configuration.
    expected = run['slow'][idx] + ripple_torque(q_c, run['coef'], run['w'])
    inner = (run['t'][idx] > 0.5) & (run['t'][idx] < 3.5)
    npt.assert_allclose(tau[inner], expected[inner], atol=0.03)


def test_without_the_ripple_model_the_contact_runs_ripple_is_missing() -> None:
    run = _lifted_run()

    def solve(target: np.ndarray, seed: np.ndarray) -> np.ndarray:
        return 0.3 + 0.05 * target[0, 3] + Q_OFFSET

    errors = {}
    for w in (run['w'], None):
        q_c, tau = calibration_table(run['q'], run['r'], run['position'], run['rotation'],
                                     lift_m=LIFT_M, smoothing_s=0.3, gain_per_s=GAIN,
                                     dt_s=DT_S, solve_ik=solve, q_seed=run['q'][0] + Q_OFFSET,
                                     ripple_cycles_per_rad=w)
        idx = table_sample_indices(len(run['t']), 0.01, DT_S)
        inner = (run['t'][idx] > 0.5) & (run['t'][idx] < 3.5)
        expected = run['slow'][idx] + ripple_torque(q_c, run['coef'], run['w'])
        errors['model' if w is not None else 'none'] = float(
            np.abs(tau[inner] - expected[inner]).max())
    # The moving average alone cannot produce the ripple at the contact configuration.
    assert errors['model'] < 0.03
    assert errors['none'] > 0.2
