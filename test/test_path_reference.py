"""Start, replace, stop and stream paths at run time (dobhsmic.core.path_reference)."""

from __future__ import annotations

import numpy as np
import pytest

from dobhsmic.core.errors import InputError
from dobhsmic.core.path_reference import PathReference
from dobhsmic.core.timed_path import TimedPath
from dobhsmic.core.trajectory import LinearSegment, hold

DOWN = np.diag([1.0, -1.0, -1.0])


def _pose(x: float, y: float = 0.0, z: float = 0.25) -> np.ndarray:
    pose = np.eye(4)
    pose[:3, :3] = DOWN
    pose[:3, 3] = (x, y, z)
    return pose


START = _pose(0.3)


def _line(x0: float = 0.3, length: float = 0.05) -> LinearSegment:
    return LinearSegment(_pose(x0), _pose(x0 + length), speed_m_s=0.01, blend_s=0.5)


def _x(ref: PathReference, tau: float) -> float:
    return float(ref.sample(tau).pose[0, 3])


def test_initial_path_plays_from_zero_and_rests_at_its_end() -> None:
    line = _line()
    ref = PathReference(line)
    assert _x(ref, 0.0) == pytest.approx(0.3)
    assert _x(ref, 2.0) == pytest.approx(float(line.sample(2.0).pose[0, 3]))
    assert _x(ref, 100.0) == pytest.approx(0.35)
    assert ref.duration_s == pytest.approx(line.duration_s)
    assert ref.moving(1.0) and not ref.moving(line.duration_s + 0.1)


def test_a_replacing_path_is_anchored_at_the_reference_time_of_its_start() -> None:
    ref = PathReference(hold(START, 1.0), label='rest')
    line = _line()
    ref.start(line, 10.0, delay_s=1.5)
    assert ref.label == 'path' and ref.generation == 1
    assert _x(ref, 11.0) == pytest.approx(0.3)          # waits at its first pose
    for tau in (11.5, 12.7, 15.0):
        np.testing.assert_array_equal(ref.sample(tau).pose, line.sample(tau - 11.5).pose)
    assert ref.duration_s == pytest.approx(11.5 + line.duration_s)
    assert 'starts in 1.500 s' in ref.describe(10.0)


def test_stop_decelerates_along_the_path_with_continuous_velocity() -> None:
    line = _line(length=0.1)
    ref = PathReference(line)
    assert ref.stop(4.0)
    dt = 1e-4
    v_before = line.sample(4.0).twist_tool0[0]   # tool0 x = base x (tool down)
    for tau in (4.0 + dt, 4.25, 4.5):
        # velocity from positions (base frame) against the reported twist
        fd = (_x(ref, tau + dt) - _x(ref, tau - dt)) / (2 * dt)
        assert ref.sample(tau).twist_tool0[0] == pytest.approx(fd, abs=1e-6)
    assert ref.sample(4.0 + dt).twist_tool0[0] == pytest.approx(v_before, rel=1e-3)
    assert ref.sample(4.25).twist_tool0[0] == pytest.approx(0.5 * v_before, rel=1e-6)
    assert ref.sample(4.6).twist_tool0[0] == 0.0
    # It comes to rest half a stop time further along the path, and stays there.
    assert _x(ref, 9.0) == pytest.approx(float(line.sample(4.25).pose[0, 3]), abs=1e-12)
    assert not ref.moving(4.6) and 'stopped at 4.000 s' in ref.describe(9.0)
    assert not ref.stop(9.0)                             # already at rest


def test_a_stream_reaches_each_setpoint_at_its_stamp_and_rests_when_dry() -> None:
    ref = PathReference(hold(START, 1.0), label='rest')
    # Node clock 100 s <-> reference time 3 s at the stream's start.
    ref.stream(101.0, _pose(0.31), tau_now_s=3.0, t_now_s=100.0)
    ref.stream(101.5, _pose(0.31, 0.01), tau_now_s=3.2, t_now_s=100.2)
    assert ref.label == 'setpoint stream'
    assert _x(ref, 3.5) == pytest.approx(0.305)
    np.testing.assert_allclose(ref.sample(4.0).pose[:3, 3], (0.31, 0.0, 0.25), atol=1e-12)
    np.testing.assert_allclose(ref.sample(4.25).pose[:3, 3], (0.31, 0.005, 0.25), atol=1e-12)
    np.testing.assert_allclose(ref.sample(9.0).pose[:3, 3], (0.31, 0.01, 0.25), atol=1e-12)
    np.testing.assert_allclose(ref.sample(9.0).twist_tool0, 0.0)
    with pytest.raises(InputError, match='after the last setpoint'):
        ref.stream(101.4, _pose(0.32), tau_now_s=3.3, t_now_s=100.3)


def test_a_stream_starts_only_with_a_future_stamp() -> None:
    ref = PathReference(hold(START, 1.0))
    with pytest.raises(InputError, match='after now'):
        ref.stream(99.0, _pose(0.31), tau_now_s=0.0, t_now_s=100.0)
    assert ref.generation == 0


def test_a_path_after_a_stream_replaces_it() -> None:
    ref = PathReference(hold(START, 1.0))
    ref.stream(1.0, _pose(0.31), tau_now_s=0.0, t_now_s=0.0)
    path = TimedPath([0.0, 2.0], [_pose(0.305), _pose(0.3)])
    ref.start(path, 0.5, label='nav_msgs/Path')
    assert ref.label == 'nav_msgs/Path'
    assert _x(ref, 2.5) == pytest.approx(0.3)
    # A setpoint after the path starts a new stream from the current reference pose.
    ref.stream(10.0, _pose(0.32), tau_now_s=1.5, t_now_s=9.0)
    assert _x(ref, 1.5) == pytest.approx(float(path.sample(1.0).pose[0, 3]))
