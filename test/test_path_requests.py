"""dobhsmic.core.path_requests: run-time paths, setpoints and stops, checked in the cycle."""

from __future__ import annotations

import numpy as np
import pytest

from dobhsmic.core.dynamics import RobotDynamics
from dobhsmic.core.ik import IKConfig, IKSolver
from dobhsmic.core.path_reference import PathReference
from dobhsmic.core.path_requests import PathRequests
from dobhsmic.core.path_settings import PathInputSettings
from dobhsmic.core.trajectory import hold

URDF = 'description/rb03a1_like_nominal_paper_like.urdf'
Q0 = np.array([0.0, 0.405688623745745, 0.0328761305715929, 0.0, 1.1322315724775585, 0.0])


@pytest.fixture(scope='module')
def model() -> tuple[IKSolver, np.ndarray]:
    dyn = RobotDynamics.from_urdf(URDF)
    return IKSolver(RobotDynamics.from_urdf(URDF), IKConfig(max_iterations=20)), dyn.frame_pose(Q0)


def _line(start: np.ndarray, dx_m: float, k: int = 11, dy_m: float = 0.0) -> list[np.ndarray]:
    poses = []
    for s in np.linspace(0.0, 1.0, k):
        pose = start.copy()
        pose[0, 3] += s * dx_m
        pose[1, 3] += s * dy_m
        poses.append(pose)
    return poses


def _setup(start: np.ndarray) -> tuple[PathRequests, PathReference]:
    return (PathRequests(PathInputSettings(), 'base_link'),
            PathReference(hold(start, 1.0), label='rest'))


def test_a_path_starts_at_its_first_stamp_and_plays_in_reference_time(model: tuple) -> None:
    ik, start = model
    req, ref = _setup(start)
    req.submit_path('base_link', list(np.linspace(0.5, 2.5, 11)), _line(start, 0.02), 0.0)
    verdicts = req.cycle(ref, 0.0, 0.0, Q0, ik)
    assert [v.accepted for v in verdicts] == [True]
    assert 'path accepted: 11 poses over 2.000 s' in verdicts[0].text
    assert 'starts in 0.500 s' in verdicts[0].text
    np.testing.assert_allclose(ref.sample(0.4).pose, start, atol=1e-12)   # waits at its start
    assert ref.sample(2.5).pose[0, 3] == pytest.approx(start[0, 3] + 0.02, abs=1e-12)
    assert ref.sample(1.5).pose[0, 3] == pytest.approx(start[0, 3] + 0.01, abs=1e-6)
    assert req.accepted == 1 and req.pending == 0


@pytest.mark.parametrize('case, match', [
    ('frame', "path rejected: frame: expected frame_id 'base_link', got 'world'"),
    ('late', 'path rejected: time: expected the first stamp at most 50 ms before its arrival, '
             'got 100.0 ms'),
    ('speed', 'path rejected: speed: expected at most 0.05 m/s'),
    ('start', 'path rejected: start: expected the first pose within 5.0 mm'),
    ('unreachable', 'path rejected: reachable: expected IK to converge'),
])
def test_a_rejected_path_leaves_the_reference_alone(model: tuple, case: str, match: str) -> None:
    ik, start = model
    req, ref = _setup(start)
    frame, times, poses, received = 'base_link', list(np.linspace(1.0, 3.0, 11)), \
        _line(start, 0.02), 1.0
    if case == 'frame':
        frame = 'world'
    elif case == 'late':
        times = list(np.linspace(0.9, 2.9, 11))
    elif case == 'speed':
        poses = _line(start, 0.3)
    elif case == 'start':
        poses = [p.copy() for p in poses]
        for p in poses:
            p[2, 3] += 0.01
    else:
        poses = _line(start, 1.5, k=41)
        times = list(np.linspace(1.0, 61.0, 41))
    req.submit_path(frame, times, poses, received)
    verdicts = req.cycle(ref, 1.0, 1.0, Q0, ik)
    assert len(verdicts) == 1 and not verdicts[0].accepted
    assert match in verdicts[0].text and verdicts[0].severity == 'error'
    assert ref.generation == 0 and req.rejected == 1


def test_real_time_spreads_the_reach_check_and_later_requests_wait(model: tuple) -> None:
    ik, start = model
    req = PathRequests(PathInputSettings(reach_checks_per_cycle=4), 'base_link', spread=True)
    ref = PathReference(hold(start, 1.0), label='rest')
    req.submit_path('base_link', list(np.linspace(0.0, 1.0, 11)), _line(start, 0.01), 0.0)
    target = start.copy()
    target[0, 3] += 0.0101
    req.submit_setpoint('base_link', 1.5, target, 0.0)
    cycles, verdicts = 0, []
    while not verdicts:
        verdicts = req.cycle(ref, cycles * 0.001, cycles * 0.001, Q0, ik)
        cycles += 1
    # 21 samples (every 50 ms over 1 s), 4 per cycle: accepted in the 6th cycle, then the
    # setpoint queued behind it is handled in the same cycle (it extends the path's end).
    assert cycles == 6
    assert [(v.source, v.accepted) for v in verdicts] == [('path', True), ('setpoint', True)]
    assert 'started 5.0 ms after its first stamp' in verdicts[0].text
    assert ref.label == 'setpoint stream'


def test_setpoints_stream_from_the_current_reference_and_are_checked(model: tuple) -> None:
    ik, start = model
    req, ref = _setup(start)
    target = start.copy()
    target[0, 3] += 0.001
    req.submit_setpoint('base_link', 0.1, target, 0.0)
    further = target.copy()
    further[1, 3] += 0.001
    req.submit_setpoint('base_link', 0.2, further, 0.0)
    too_fast = further.copy()
    too_fast[1, 3] += 0.01                            # 10 mm in 10 ms
    req.submit_setpoint('base_link', 0.21, too_fast, 0.0)
    req.submit_setpoint('base_link', 0.15, further, 0.0)   # not after the last setpoint
    v = req.cycle(ref, 0.0, 0.0, Q0, ik)
    assert [x.accepted for x in v] == [True, True, False, False]
    assert 'stream started' in v[0].text and not v[0].quiet and v[1].quiet
    assert 'speed: expected at most 0.05 m/s' in v[2].text
    assert 'time: expected a stamp after 0.200000 s' in v[3].text
    np.testing.assert_allclose(ref.sample(0.1).pose, target, atol=1e-12)
    np.testing.assert_allclose(ref.sample(0.5).pose, further, atol=1e-12)
    # A stamp not after the current sample is rejected too.
    req.submit_setpoint('base_link', 0.3, further, 0.3)
    assert 'expected a stamp after 0.300000 s' in req.cycle(ref, 0.3, 0.3, Q0, ik)[0].text


def test_a_stop_drops_the_check_in_progress(model: tuple) -> None:
    ik, start = model
    req = PathRequests(PathInputSettings(reach_checks_per_cycle=1), 'base_link', spread=True)
    ref = PathReference(hold(start, 1.0), label='rest')
    req.submit_path('base_link', list(np.linspace(0.0, 1.0, 11)), _line(start, 0.01), 0.0)
    assert req.cycle(ref, 0.0, 0.0, Q0, ik) == []
    req.submit_stop()
    v = req.cycle(ref, 0.001, 0.001, Q0, ik)
    assert len(v) == 1 and v[0].text.startswith('stop: rest ')
    assert v[0].text.endswith('(1 request(s) before it dropped)')
    np.testing.assert_allclose(ref.sample(5.0).pose, start, atol=1e-12)
    assert ref.label == 'rest' and req.pending == 0      # the checked path never started


def test_settings_reject_bad_boxes() -> None:
    from dobhsmic.core.errors import ConfigError

    with pytest.raises(ConfigError, match='path.workspace_min_m: expected 0 or 3 values'):
        PathInputSettings(workspace_min_m=(0.0, 0.0))
    with pytest.raises(ConfigError, match='expected both or neither'):
        PathInputSettings(workspace_min_m=(0.0, 0.0, 0.0))
