"""Building blocks of the identification trajectories (dobhsmic.core.identification.trajectory)."""

import math

import numpy as np
import pytest

from dobhsmic.core.errors import InputError
from dobhsmic.core.identification.trajectory import (
    QUINTIC_PEAK_ACCEL,
    QUINTIC_PEAK_SPEED,
    concatenate,
    constant_velocity_pass,
    hold,
    move_duration,
    quintic_move,
)

DT = 1e-3


def _finite_difference_consistent(traj, tol_v, tol_a):
    """Velocity and acceleration agree with central differences of the samples."""
    v_fd = (traj.q_rad[2:] - traj.q_rad[:-2]) / (2 * DT)
    a_fd = (traj.dq_rad_s[2:] - traj.dq_rad_s[:-2]) / (2 * DT)
    assert np.max(np.abs(v_fd - traj.dq_rad_s[1:-1])) < tol_v
    assert np.max(np.abs(a_fd - traj.ddq_rad_s2[1:-1])) < tol_a


def test_quintic_move_rest_to_rest_and_derivatives():
    a, b = np.array([0.0, 1.0, -0.5]), np.array([0.4, 0.2, -0.5])
    traj = quintic_move(a, b, 2.0, DT)
    np.testing.assert_allclose(traj.q_rad[0], a, atol=1e-15)
    np.testing.assert_allclose(traj.q_rad[-1], b, atol=1e-12)
    assert np.all(traj.dq_rad_s[[0, -1]] == 0.0)
    assert np.max(np.abs(traj.ddq_rad_s2[[0, -1]])) < 1e-12
    _finite_difference_consistent(traj, 1e-6, 1e-4)
    peak = np.abs(traj.dq_rad_s).max(0)
    np.testing.assert_allclose(peak, QUINTIC_PEAK_SPEED * np.abs(b - a) / 2.0, rtol=1e-6)


def test_move_duration_respects_speed_and_accel_limits():
    a, b = np.zeros(2), np.array([1.0, -0.1])
    t = move_duration(a, b, speed_rad_s=[0.5, 0.5], accel_rad_s2=[10.0, 10.0], dt_s=DT)
    traj = quintic_move(a, b, t, DT)
    assert np.abs(traj.dq_rad_s).max() <= 0.5 + 1e-9
    t2 = move_duration(a, b, speed_rad_s=10.0, accel_rad_s2=0.2, dt_s=DT)
    assert math.isclose(t2, math.ceil(math.sqrt(QUINTIC_PEAK_ACCEL / 0.2) / DT) * DT,
                        rel_tol=1e-9)
    assert np.abs(quintic_move(a, b, t2, DT).ddq_rad_s2).max() <= 0.2 + 1e-6


def test_constant_velocity_pass_has_a_steady_part_at_the_speed():
    q0 = np.array([0.1, 0.2, 0.3])
    traj = constant_velocity_pass(q0, 1, -0.05, ramp_s=0.3, steady_s=1.0, dt_s=DT, level=4)
    (seg,) = traj.segments
    assert seg.kind == 'sweep' and seg.joint == 1 and seg.level == 4
    k0, k1 = int(round(seg.steady_start_s / DT)), int(round(seg.steady_end_s / DT))
    np.testing.assert_allclose(traj.dq_rad_s[k0:k1 + 1, 1], -0.05, atol=1e-15)
    np.testing.assert_allclose(traj.q_rad[:, [0, 2]], np.tile(q0[[0, 2]], (traj.samples, 1)))
    # Travel = v (T_ramp + T_steady); rest at both ends.
    assert math.isclose(traj.q_rad[-1, 1] - q0[1], -0.05 * 1.3, rel_tol=1e-9)
    assert traj.dq_rad_s[0, 1] == 0.0 and abs(traj.dq_rad_s[-1, 1]) < 1e-15
    _finite_difference_consistent(traj, 1e-6, 1e-3)
    assert np.abs(traj.ddq_rad_s2[:, 1]).max() <= math.pi * 0.05 / (2 * 0.3) + 1e-9


def test_concatenate_shifts_segments_and_refuses_jumps():
    q0 = np.zeros(2)
    first = constant_velocity_pass(q0, 0, 0.1, 0.2, 0.5, DT)
    second = hold(first.q_rad[-1], 0.3, DT)
    joined = concatenate([first, second], 'x')
    assert joined.samples == first.samples + second.samples - 1
    assert joined.segments[1].t_start_s == pytest.approx(first.duration_s)
    assert joined.label == 'x'
    with pytest.raises(InputError, match='jump'):
        concatenate([first, hold(q0, 0.1, DT)])
