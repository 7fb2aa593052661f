"""dobhsmic.core.path_validation: every check rejects with a message naming it."""

import numpy as np
import pytest

from dobhsmic.core.dynamics import RobotDynamics
from dobhsmic.core.ik import IKConfig, IKSolver
from dobhsmic.core.path_validation import PathLimits, PathRejectedError, validate_path

Q0 = np.array([0.0, 0.405688623745745, 0.0328761305715929, 0.0, 1.1322315724775585, 0.0])


@pytest.fixture(scope='module')
def setup() -> tuple[RobotDynamics, IKSolver, np.ndarray]:
    dyn = RobotDynamics.from_urdf('description/rb03a1_like_nominal_paper_like.urdf')
    ik = IKSolver(RobotDynamics.from_urdf('description/rb03a1_like_nominal_paper_like.urdf'),
                  IKConfig(max_iterations=20))
    return dyn, ik, dyn.frame_pose(Q0)


def _line(start: np.ndarray, dx_m: float, duration_s: float, k: int = 11) -> list:
    poses = []
    for s in np.linspace(0.0, 1.0, k):
        pose = start.copy()
        pose[0, 3] += s * dx_m
        poses.append(pose)
    return poses


def test_a_good_path_is_accepted(setup: tuple) -> None:
    _, ik, start = setup
    limits = PathLimits(base_frame='base_link')
    path = validate_path('base_link', np.linspace(3.0, 8.0, 11), _line(start, 0.05, 5.0),
                         limits, current_pose=start, ik=ik, q_current=Q0)
    assert path.duration_s == pytest.approx(5.0)


@pytest.mark.parametrize('case, match', [
    ('frame', "frame: expected frame_id 'base_link', got 'world'"),
    ('untimed', 'time: times_s: expected strictly increasing'),
    ('start', 'start: expected the first pose within 5.0 mm'),
    ('speed', 'speed: expected at most 0.05 m/s'),
    ('workspace', 'workspace: expected poses inside'),
    ('unreachable', 'reachable: expected IK to converge'),
])
def test_each_check_rejects_clearly(setup: tuple, case: str, match: str) -> None:
    _, ik, start = setup
    limits = PathLimits(base_frame='base_link', workspace_min_m=(0.0, -0.5, 0.0),
                        workspace_max_m=(0.8, 0.5, 1.0), max_speed_m_s=0.05)
    frame, times, poses, current = 'base_link', np.linspace(0.0, 5.0, 11), \
        _line(start, 0.05, 5.0), start
    if case == 'frame':
        frame = 'world'
    elif case == 'untimed':
        times = np.zeros(11)
    elif case == 'start':
        current = start.copy()
        current[1, 3] += 0.02
    elif case == 'speed':
        times = np.linspace(0.0, 0.5, 11)
    elif case == 'workspace':
        poses = _line(start, 0.5, 5.0)
        times = np.linspace(0.0, 50.0, 11)
    elif case == 'unreachable':
        poses = _line(start, 0.0, 5.0)
        poses[-1] = start.copy()
        poses[-1][2, 3] = 0.9       # above the arm's reach
        limits = PathLimits(base_frame='base_link', max_speed_m_s=10.0)
        times = np.linspace(0.0, 200.0, 11)
    with pytest.raises(PathRejectedError, match=match):
        validate_path(frame, times, poses, limits, current_pose=current, ik=ik, q_current=Q0)
