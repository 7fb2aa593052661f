"""The compiled IK loop and chain kinematics against Pinocchio and the Python loop.

``IKSolver`` (compiled loop where it applies) and ``IKSolver(compiled=False)`` (the Python
loop on Pinocchio, the reference) solve the same sequences: 1 kHz warm starts along a moving
target, targets near the joint limits, unreachable targets (max iterations), step-limited
jumps and large errors (handed back to the Python loop), on the six-joint arm and the
seven-joint Panda; solutions to 1e-12, statuses and iteration counts equal.
"""

from __future__ import annotations

import numpy as np
import numpy.testing as npt
import pinocchio as pin
import pytest

from dobhsmic.core.chain_kinematics import fk_jacobian_into, serial_chain
from dobhsmic.core.dynamics import RobotDynamics
from dobhsmic.core.ik import IKConfig, IKSolver
from dobhsmic.core.small_math import log6_into

URDF = 'description/rb03a1_like_nominal_paper_like.urdf'
Q0 = np.deg2rad([0.0, 30.0, -30.0, 0.0, 90.0, 0.0])


@pytest.fixture(scope='module')
def dyn() -> RobotDynamics:
    return RobotDynamics.from_urdf(URDF)


def _panda() -> RobotDynamics:
    from dobhsmic.core.robot_model import load_robot_model

    return load_robot_model('panda').dynamics()


def test_chain_kinematics_match_pinocchio(dyn: RobotDynamics) -> None:
    m = pin.buildModelFromUrdf(URDF)       # an independent raw Pinocchio reference
    fid = m.getFrameId('tool0')
    chain = serial_chain(m, fid)
    assert chain is not None and chain.n == 6
    data = m.createData()
    rng = np.random.default_rng(1)
    work, pose, jac = np.zeros((chain.n + 5, 6)), np.empty((4, 4)), np.empty((6, chain.n))
    for _ in range(100):
        q = rng.uniform(-3.0, 3.0, chain.n)
        fk_jacobian_into(chain.placements, chain.axes, chain.axis_index, chain.tool,
                         chain.support, q, work, pose, jac)
        npt.assert_allclose(jac, pin.computeFrameJacobian(m, data, q, fid, pin.LOCAL),
                            rtol=0, atol=1e-13)
        pin.framesForwardKinematics(m, data, q)
        npt.assert_allclose(pose, data.oMf[fid].homogeneous, rtol=0, atol=1e-13)


@pytest.mark.parametrize('scale', [1e-8, 1e-5, 1e-3, 0.01, 0.3, 2.0])
def test_log6_matches_pinocchio(scale: float) -> None:
    rng = np.random.default_rng(int(scale * 1e3))
    out = np.empty(6)
    for _ in range(50):
        m = pin.exp6(pin.Motion(rng.normal(size=6) * scale))
        log6_into(m.rotation, m.translation, out)
        npt.assert_allclose(out, pin.log6(m).vector, rtol=0, atol=1e-13)


def _compare(ours: IKSolver, ref: IKSolver, target: np.ndarray, seed: np.ndarray) -> None:
    a, b = ours.solve(target, seed), ref.solve(target, seed)
    assert a.status == b.status and a.iterations == b.iterations
    npt.assert_allclose(a.q, b.q, rtol=0, atol=1e-12)
    npt.assert_allclose([a.position_error_m, a.orientation_error_rad],
                        [b.position_error_m, b.orientation_error_rad], rtol=1e-9, atol=1e-15)


def _solvers(dyn: RobotDynamics, **cfg: float) -> tuple[IKSolver, IKSolver]:
    config = IKConfig(**cfg)  # type: ignore[arg-type]
    ours = IKSolver(dyn, config)
    assert ours._chain is not None   # the compiled path is the one under test
    return ours, IKSolver(dyn, config, compiled=False)


def test_warm_starts_along_a_moving_target(dyn: RobotDynamics) -> None:
    ours, ref = _solvers(dyn)
    rng = np.random.default_rng(0)
    pose, q = dyn.frame_pose(Q0), Q0.copy()
    for _ in range(500):
        step = np.eye(4)
        step[:3, 3] = rng.normal(scale=2e-5, size=3)
        step[:3, :3] = pin.exp3(rng.normal(scale=2e-5, size=3))
        pose = pose @ step
        _compare(ours, ref, pose, q)
        q = ref.solve(pose, q).q


def test_limits_unreachable_step_limited_and_large_errors(dyn: RobotDynamics) -> None:
    ours, ref = _solvers(dyn, max_step_rad=0.002, tolerance_m=1e-9, max_iterations=3)
    rng = np.random.default_rng(5)
    limit_q = np.minimum(Q0 + 5.0, dyn.upper_rad - 0.0105)     # a joint at its upper limit
    limit_q[1:] = Q0[1:]
    for seed in (Q0, limit_q):
        base = dyn.frame_pose(seed)
        for scale in (1e-7, 1e-5, 3e-4, 5e-3, 0.05):
            for _ in range(10):
                target = base.copy()
                target[:3, 3] += rng.normal(scale=scale, size=3)
                target[:3, :3] = base[:3, :3] @ pin.exp3(rng.normal(scale=scale, size=3))
                _compare(ours, ref, target, seed)


def test_seven_joint_arm_without_posture() -> None:
    dyn = _panda()
    ours, ref = _solvers(dyn, posture_gain=0.0)
    assert ours._chain is not None and ours._chain.n == 7
    q = 0.5 * (dyn.lower_rad + dyn.upper_rad)
    pose = dyn.frame_pose(q)
    rng = np.random.default_rng(3)
    for _ in range(200):
        pose = pose.copy()
        pose[:3, 3] += rng.normal(scale=3e-5, size=3)
        _compare(ours, ref, pose, q)
        q = ref.solve(pose, q).q
