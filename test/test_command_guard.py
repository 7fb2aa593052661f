"""CommandGuard: the command's lead over the measured pose and its rate stay bounded."""

from __future__ import annotations

import numpy as np
import numpy.testing as npt
import pinocchio as pin
import pytest

from dobhsmic.core.command_guard import CommandBounds, CommandGuard
from dobhsmic.core.errors import ConfigError
from dobhsmic.core.force_controller import apply_offset_tool0

BOUNDS = CommandBounds(max_press_lead_m=0.001, max_lateral_lead_m=0.003,
                       max_lead_rot_rad=0.02, max_command_speed_m_s=0.05)


def pose(p: list[float], rot: list[float]) -> np.ndarray:
    out = np.eye(4)
    out[:3, :3] = pin.exp3(np.array(rot))
    out[:3, 3] = p
    return out


def lead(ref: np.ndarray, offset: np.ndarray, measured: np.ndarray) -> tuple[np.ndarray, float]:
    cmd = apply_offset_tool0(ref, offset)
    pos = ref[:3, :3].T @ (cmd[:3, 3] - measured[:3, 3])
    rot = pin.log3(measured[:3, :3].T @ cmd[:3, :3])
    return pos, float(np.linalg.norm(rot))


def test_within_bounds_the_offset_is_returned_unchanged() -> None:
    guard = CommandGuard(BOUNDS, -40.0)
    ref = pose([0.3, 0.0, 0.25], [np.pi, 0, 0])
    offset = np.array([0.001, -0.001, 0.0005, 0.01, 0.0, 0.0])
    out = guard.limit(ref, offset, ref, None, 0.001)
    assert out.offset_tool0 is offset and not out.lead_limited and not out.rate_limited


def test_pressing_lead_is_bounded_and_retraction_is_not() -> None:
    guard = CommandGuard(BOUNDS, -40.0)
    ref = pose([0.3, 0.0, 0.25], [np.pi, 0, 0])
    measured = pose([0.3002, 0.0, 0.2501], [np.pi, 0.001, 0])
    out = guard.limit(ref, np.array([0.01, -0.02, 0.005, 0, 0, 0]), measured, None, 0.001)
    pos, _ = lead(ref, out.offset_tool0, measured)
    npt.assert_allclose(pos, [0.003, -0.003, 0.001], atol=1e-12)
    npt.assert_allclose(out.lead_m, pos, atol=1e-12)
    assert out.lead_limited
    deep = guard.limit(ref, np.array([0, 0, -0.05, 0, 0, 0]), measured, None, 0.001)
    pos, _ = lead(ref, deep.offset_tool0, measured)
    assert pos[2] < -0.049 and not deep.lead_limited  # backing off is never limited


def test_pulling_reverses_the_pressing_direction() -> None:
    guard = CommandGuard(BOUNDS, +20.0)
    ref = pose([0.3, 0.0, 0.25], [np.pi, 0, 0])
    out = guard.limit(ref, np.array([0, 0, -0.004, 0, 0, 0]), ref, None, 0.001)
    assert lead(ref, out.offset_tool0, ref)[0][2] == pytest.approx(-0.001, abs=1e-12)
    free = guard.limit(ref, np.array([0, 0, 0.02, 0, 0, 0]), ref, None, 0.001)
    assert not free.lead_limited


def test_rotational_lead_is_bounded_keeping_its_axis() -> None:
    guard = CommandGuard(BOUNDS, -40.0)
    ref = pose([0.3, 0.0, 0.25], [np.pi, 0, 0])
    offset = np.array([0, 0, 0, 0.06, -0.08, 0.0])
    out = guard.limit(ref, offset, ref, None, 0.001)
    cmd = apply_offset_tool0(ref, out.offset_tool0)
    rot = pin.log3(ref[:3, :3].T @ cmd[:3, :3])
    assert np.linalg.norm(rot) == pytest.approx(0.02, abs=1e-9)
    npt.assert_allclose(rot / np.linalg.norm(rot), [0.6, -0.8, 0.0], atol=1e-9)


def test_rate_of_the_command_is_bounded_from_the_previous_command() -> None:
    guard = CommandGuard(BOUNDS, -40.0)
    previous = pose([0.3, 0.0, 0.25], [np.pi, 0, 0])
    ref = pose([0.302, 0.0, 0.25], [np.pi, 0, 0])  # the reference jumped 2 mm
    out = guard.limit(ref, np.zeros(6), ref, previous, 0.002)
    cmd = apply_offset_tool0(ref, out.offset_tool0)
    assert np.linalg.norm(cmd[:3, 3] - previous[:3, 3]) == pytest.approx(0.05 * 0.002)
    assert out.rate_limited


def test_random_requests_always_end_within_the_bounds() -> None:
    rng = np.random.default_rng(1)
    guard = CommandGuard(BOUNDS, -40.0)
    for _ in range(200):
        ref = pose(list(rng.uniform(-0.5, 0.5, 3)), list(rng.uniform(-2, 2, 3)))
        measured = ref.copy()
        measured[:3, 3] += rng.normal(0, 0.002, 3)
        measured[:3, :3] = measured[:3, :3] @ pin.exp3(rng.normal(0, 0.01, 3))
        offset = np.concatenate((rng.normal(0, 0.01, 3), rng.normal(0, 0.05, 3)))
        out = guard.limit(ref, offset, measured, None, 0.001)
        pos, angle = lead(ref, out.offset_tool0, measured)
        assert abs(pos[0]) <= 0.003 + 1e-12 and abs(pos[1]) <= 0.003 + 1e-12
        assert pos[2] <= 0.001 + 1e-12
        assert angle <= 0.02 + 1e-9


@pytest.mark.parametrize('field', ['max_press_lead_m', 'max_lateral_lead_m',
                                   'max_lead_rot_rad', 'max_command_speed_m_s'])
def test_bounds_must_be_positive(field: str) -> None:
    with pytest.raises(ConfigError, match=field):
        CommandBounds(**{field: 0.0})
