"""Run-time checks of a contact pass (dobhsmic.core.contact_safety): each check, its reason."""

from __future__ import annotations

import numpy as np
import pytest

from dobhsmic.core.contact_safety import ContactSafety
from dobhsmic.core.dynamics import RobotDynamics
from dobhsmic.core.errors import ConfigError
from dobhsmic.core.identification.limits import WorkspaceBox
from dobhsmic.core.identification.robot_interface import JointSample

Q = np.array([0.0, 0.3, -0.8, 0.0, 1.0, 0.0])
PRESS = np.array([0.0, 0.0, -10.0, 0.0, 0.0, 0.0])
TOOL = np.array([0.3, -0.05, 0.25])


@pytest.fixture(scope='module')
def dyn() -> RobotDynamics:
    return RobotDynamics.from_urdf('description/rb03a1_like_nominal_paper_like.urdf')


def _sample(q: np.ndarray = Q, dq: np.ndarray | None = None,
            tau: np.ndarray | None = None) -> JointSample:
    return JointSample(0.0, q, np.zeros(6) if dq is None else dq,
                       np.zeros(6) if tau is None else tau)


def test_a_nominal_sample_passes(dyn: RobotDynamics) -> None:
    box = WorkspaceBox((0.0, -0.5, 0.1), (0.8, 0.5, 0.6))
    assert ContactSafety(workspace=box).violation(dyn, _sample(), TOOL, PRESS, PRESS) is None


def test_each_check_names_what_broke(dyn: RobotDynamics) -> None:
    safety = ContactSafety(force_limit_n=30.0, position_margin_rad=0.02, speed_fraction=0.5,
                           workspace=WorkspaceBox((0.0, -0.5, 0.1), (0.8, 0.5, 0.6)))
    q = Q.copy()
    q[2] = dyn.upper_rad[2] - 0.01
    assert 'position: expected within' in safety.violation(dyn, _sample(q), TOOL, PRESS, PRESS)
    dq = np.zeros(6)
    dq[1] = -0.51 * dyn.velocity_limit_rad_s[1]
    reason = safety.violation(dyn, _sample(dq=dq), TOOL, PRESS, PRESS)
    assert reason is not None and f'{dyn.joint_names[1]} speed' in reason
    tau = np.zeros(6)
    tau[0] = 0.96 * dyn.effort_limit_nm[0]
    assert 'effort' in safety.violation(dyn, _sample(tau=tau), TOOL, PRESS, PRESS)
    reason = safety.violation(dyn, _sample(), np.array([0.3, -0.05, 0.05]), PRESS, PRESS)
    assert reason is not None and 'workspace box' in reason
    hard = np.array([0.0, 0.0, -31.0, 0.0, 0.0, 0.0])
    assert 'F/T sensor force' in safety.violation(dyn, _sample(), TOOL, PRESS, hard)
    assert 'observer force' in safety.violation(dyn, _sample(), TOOL, hard, PRESS)
    nan = PRESS.copy()
    nan[0] = np.nan
    assert 'finite' in safety.violation(dyn, _sample(), TOOL, nan, PRESS)


def test_settings_are_validated() -> None:
    for bad in ({'force_limit_n': 0.0}, {'speed_fraction': 1.2}, {'effort_fraction': 0.0},
                {'position_margin_rad': -0.1}):
        with pytest.raises(ConfigError):
            ContactSafety(**bad)  # type: ignore[arg-type]
