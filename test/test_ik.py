"""Damped-least-squares IK: round trips, warm start, limits, step bound, failures."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from numpy.testing import assert_allclose
import pinocchio as pin
import pytest

from dobhsmic.core.dynamics import RobotDynamics
from dobhsmic.core.errors import ConfigError, InputError
from dobhsmic.core.ik import IKConfig, IKSolver, IKStatus

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope='module')
def dyn() -> RobotDynamics:
    return RobotDynamics.from_urdf(ROOT / 'description' / 'rb03a1_like.urdf')


def pose_error(dyn: RobotDynamics, q: np.ndarray, target: np.ndarray) -> tuple[float, float]:
    delta = pin.SE3(dyn.frame_pose(q)).actInv(pin.SE3(target))
    return float(np.linalg.norm(delta.translation)), float(np.linalg.norm(pin.log3(
        delta.rotation)))


def test_round_trip_at_random_reachable_poses(dyn: RobotDynamics) -> None:
    config = IKConfig(max_iterations=20, max_step_rad=0.2)
    solver = IKSolver(dyn, config)
    rng = np.random.default_rng(2024)
    done = 0
    while done < 20:
        q_true = rng.uniform(dyn.lower_rad + 0.2, dyn.upper_rad - 0.2)
        if np.linalg.svd(dyn.jacobian(q_true), compute_uv=False)[-1] < 0.05:
            continue                                   # away from singularities
        done += 1
        target = dyn.frame_pose(q_true)
        seed = q_true + rng.uniform(-0.05, 0.05, 6)
        result = solver.solve(target, seed)
        assert result.converged and result.status is IKStatus.CONVERGED
        pos, rot = pose_error(dyn, result.q, target)
        assert pos <= config.tolerance_m and rot <= config.tolerance_rad
        assert result.position_error_m == pytest.approx(pos, abs=1e-12)
        assert result.orientation_error_rad == pytest.approx(rot, abs=1e-9)
        assert_allclose(result.q, q_true, atol=1e-4)    # the branch of the seed
        assert np.abs(result.q - seed).max() <= config.max_step_rad
        assert 1 <= result.iterations <= 8


def test_warm_start_small_step_takes_one_or_two_iterations(dyn: RobotDynamics) -> None:
    solver = IKSolver(dyn)
    q = np.array([0.1, 0.4, -0.6, 0.2, 0.9, 0.1])
    target = dyn.frame_pose(q)
    result = solver.solve(target, q)
    assert result.converged and result.iterations == 0
    assert_allclose(result.q, q, atol=0)
    rng = np.random.default_rng(5)
    for _ in range(20):
        step = np.eye(4)
        step[:3, 3] = rng.normal(scale=2e-5, size=3)          # ~20 um per control cycle
        step[:3, :3] = pin.exp3(rng.normal(scale=1e-5, size=3))
        target = target @ step
        result = solver.solve(target, result.q)
        assert result.converged and result.iterations <= 2
        assert pose_error(dyn, result.q, target)[0] <= solver.config.tolerance_m


def test_unreachable_target_reported_without_jump(dyn: RobotDynamics) -> None:
    solver = IKSolver(dyn, IKConfig(max_iterations=15, max_step_rad=0.05))
    seed = np.array([0.0, 0.4, -0.6, 0.0, 0.9, 0.0])
    target = dyn.frame_pose(seed)
    target[:3, 3] = [2.0, 0.0, 0.5]                            # far outside the ~0.6 m reach
    result = solver.solve(target, seed)
    assert not result.converged
    assert result.status in (IKStatus.STEP_LIMITED, IKStatus.MAX_ITERATIONS, IKStatus.SINGULAR)
    assert np.abs(result.q - seed).max() <= 0.05
    assert result.position_error_m > 1.0
    # With an unbounded step the arm stretches out and still reports non-convergence.
    free = IKSolver(dyn, IKConfig(max_iterations=50, max_step_rad=10.0))
    result = free.solve(target, seed)
    assert not result.converged
    assert result.status in (IKStatus.MAX_ITERATIONS, IKStatus.SINGULAR)
    assert np.all(result.q >= dyn.lower_rad) and np.all(result.q <= dyn.upper_rad)


def test_step_limit_and_convergence_over_cycles(dyn: RobotDynamics) -> None:
    solver = IKSolver(dyn, IKConfig(max_step_rad=0.02))
    q_start = np.array([0.0, 0.4, -0.6, 0.0, 0.9, 0.0])
    q_goal = q_start + np.array([0.15, -0.1, 0.1, 0.2, -0.1, 0.3])
    target = dyn.frame_pose(q_goal)
    q = q_start
    statuses = []
    for _ in range(40):
        result = solver.solve(target, q)
        assert np.abs(result.q - q).max() <= 0.02 + 1e-15
        statuses.append(result.status)
        q = result.q
        if result.converged:
            break
    assert statuses[0] is IKStatus.STEP_LIMITED
    assert statuses[-1] is IKStatus.CONVERGED
    assert_allclose(q, q_goal, atol=1e-5)


def test_joint_limits_respected(dyn: RobotDynamics) -> None:
    margin = 0.01
    solver = IKSolver(dyn, IKConfig(max_step_rad=1.0, joint_margin_rad=margin,
                                    max_iterations=30))
    q_beyond = np.array([0.0, 0.4, -0.6, 0.0, 0.9, 0.0])
    q_beyond[4] = dyn.upper_rad[4] + 0.2                      # target only reachable past q5
    target = dyn.frame_pose(q_beyond)
    seed = q_beyond.copy()
    seed[4] = dyn.upper_rad[4] - 0.3
    result = solver.solve(target, seed)
    assert np.all(result.q >= dyn.lower_rad + margin - 1e-12)
    assert np.all(result.q <= dyn.upper_rad - margin + 1e-12)
    assert result.q[4] == pytest.approx(dyn.upper_rad[4] - margin, abs=1e-9)   # clamp binds
    assert not result.converged


def test_invalid_config_and_inputs(dyn: RobotDynamics) -> None:
    with pytest.raises(ConfigError, match='max_iterations'):
        IKConfig(max_iterations=0)
    with pytest.raises(ConfigError, match='max_iterations'):
        IKConfig(max_iterations=2.5)  # type: ignore[arg-type]
    with pytest.raises(ConfigError, match='tolerance_m'):
        IKConfig(tolerance_m=0.0)
    with pytest.raises(ConfigError, match='max_step_rad'):
        IKConfig(max_step_rad=-0.1)
    with pytest.raises(ConfigError, match='damping'):
        IKConfig(damping=-1.0)
    with pytest.raises(ConfigError, match='joint_margin_rad'):
        IKConfig(joint_margin_rad=float('nan'))
    with pytest.raises(ConfigError, match='ik.iterations: expected one of max_iterations'):
        IKConfig.from_mapping({'iterations': 3})
    with pytest.raises(ConfigError, match='joint_margin_rad'):
        IKSolver(dyn, IKConfig(joint_margin_rad=5.0))
    assert IKConfig.from_mapping({'max_step_rad': 0.1}).max_step_rad == 0.1
    solver = IKSolver(dyn)
    q = np.zeros(6)
    with pytest.raises(InputError, match='target_pose'):
        solver.solve(np.diag([1.0, 1.0, 2.0, 1.0]), q)
    bad = np.eye(4)
    bad[0, 3] = np.nan
    with pytest.raises(InputError, match='target_pose'):
        solver.solve(bad, q)
    with pytest.raises(InputError, match='q_seed'):
        solver.solve(np.eye(4), np.zeros(5))
