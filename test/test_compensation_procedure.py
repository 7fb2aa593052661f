"""The iterative compensation loop (dobhsmic.core.compensation_procedure), no simulator.

A scripted contact runner stands in for the robot: along a joint path the arm has a model
error ``tau_e(q)``; the observer it reports converged to ``tau_ext + tau_e - tau_comp``, so
its wrench is the sensor's plus ``(J^T)^+ (tau_e(q) - table(q))``. The paper's correction
must then remove the model error: all of it with gain 1 in one step (up to the binning),
a fraction ``gain`` per iteration otherwise (geometric convergence).
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from dobhsmic.core.compensation_procedure import (
    CompensationSettings,
    ContactRecording,
    binned_increment,
    path_coordinate,
    run_iterative_compensation,
)
from dobhsmic.core.dynamics import RobotDynamics
from dobhsmic.core.errors import ConfigError
from dobhsmic.core.observer import TorqueCompensation

DT_S = 0.005
SENSOR_TOOL0 = np.array([0.5, -0.3, -10.0, 0.01, 0.02, 0.0])


@pytest.fixture(scope='module')
def dyn() -> RobotDynamics:
    return RobotDynamics.from_urdf('description/rb03a1_like_nominal_paper_like.urdf')


class ScriptedRunner:
    """Passes along a fixed joint path with a model error the observer sees."""

    def __init__(self, dynamics: RobotDynamics, model_error: Any, duration_s: float = 8.0,
                 corrupt_before_s: float = 0.0) -> None:
        self.dyn = dynamics
        self.t = np.arange(0.0, duration_s, DT_S)
        s = self.t / duration_s
        q0 = np.resize([0.0, 0.3, 1.2, 0.0, 1.0, 0.0, 0.4], dynamics.n)
        self.q = q0 + np.outer(s, np.linspace(0.15, -0.1, dynamics.n))
        self.model_error = model_error
        self.corrupt_before_s = corrupt_before_s
        self.tables: list[TorqueCompensation | None] = []
        self.errors_nm: list[float] = []

    def run_pass(self, iteration: int, table: TorqueCompensation | None) -> ContactRecording:
        self.tables.append(table)
        tau_e = np.array([self.model_error(q) for q in self.q])
        comp = np.zeros_like(tau_e) if table is None else table.lookup(self.q)
        left = tau_e - comp
        obs = np.array([SENSOR_TOOL0 + np.linalg.pinv(self.dyn.jacobian(q).T) @ e
                        for q, e in zip(self.q, left)])
        obs[self.t < self.corrupt_before_s] += 500.0
        self.errors_nm.append(float(np.sqrt(np.mean(left[self.t >= 2.0] ** 2))))
        tool = np.array([self.dyn.frame_pose(q)[:3, 3] for q in self.q])
        return ContactRecording(self.t, self.q, obs, np.tile(SENSOR_TOOL0, (len(self.t), 1)),
                                tool, {'iteration': iteration})


def _error_in_range(dynamics: RobotDynamics) -> Any:
    """A smooth model error a tool wrench can produce (``J^T f(q)``)."""
    def tau(q: np.ndarray) -> np.ndarray:
        f = np.array([2.0 * np.sin(3 * q[0]), 1.0 + q[1], -3.0 * q[2], 0.2, -0.1 * q[0], 0.05])
        return dynamics.jacobian(q).T @ f
    return tau


def test_full_gain_removes_the_model_error_in_one_correction(dyn: RobotDynamics) -> None:
    runner = ScriptedRunner(dyn, _error_in_range(dyn))
    outcome = run_iterative_compensation(runner, dyn, CompensationSettings(iterations=1))
    before, after = runner.errors_nm
    assert before > 0.3
    # Bin averages of a smooth error along 150 bins: a few per mille remain.
    assert after < 0.01 * before
    assert outcome.table is not None and len(outcome.passes) == 2


def test_partial_gain_converges_geometrically(dyn: RobotDynamics) -> None:
    runner = ScriptedRunner(dyn, _error_in_range(dyn))
    run_iterative_compensation(runner, dyn, CompensationSettings(iterations=3, gain=0.5))
    ratios = np.array(runner.errors_nm[1:]) / np.array(runner.errors_nm[:-1])
    np.testing.assert_allclose(ratios, 0.5, atol=0.02)


def test_tables_handed_on_once_per_correction(dyn: RobotDynamics) -> None:
    runner = ScriptedRunner(dyn, _error_in_range(dyn), duration_s=4.0)
    initial = TorqueCompensation.constant(np.full(6, 0.1))
    seen: list[tuple[int, TorqueCompensation]] = []
    outcome = run_iterative_compensation(runner, dyn, CompensationSettings(iterations=2),
                                         initial=initial,
                                         on_table=lambda t, it: seen.append((it, t)))
    assert [it for it, _ in seen] == [1, 2]
    assert runner.tables[0] is initial
    assert runner.tables[1] is seen[0][1] and runner.tables[2] is seen[1][1]
    assert outcome.table is seen[-1][1]
    assert [row['iteration'] for row in outcome.history] == [0, 1, 2]


def test_samples_before_settle_are_not_used(dyn: RobotDynamics) -> None:
    clean = ScriptedRunner(dyn, _error_in_range(dyn))
    corrupt = ScriptedRunner(dyn, _error_in_range(dyn), corrupt_before_s=1.9)
    a = run_iterative_compensation(clean, dyn, CompensationSettings(iterations=1))
    b = run_iterative_compensation(corrupt, dyn, CompensationSettings(iterations=1))
    assert a.table is not None and b.table is not None
    np.testing.assert_allclose(b.table.tau_nm, a.table.tau_nm, atol=1e-9)


def test_seven_joints_correct_the_part_a_tool_wrench_can_explain() -> None:
    from dobhsmic.core.robot_model import load_robot_model

    dyn = load_robot_model('panda').dynamics()
    runner = ScriptedRunner(dyn, _error_in_range(dyn))
    run_iterative_compensation(runner, dyn, CompensationSettings(iterations=1))
    before, after = runner.errors_nm
    assert after < 0.01 * before


def test_binned_increment_is_jt_of_the_wrench_difference(dyn: RobotDynamics) -> None:
    t = np.arange(0.0, 3.0, DT_S)
    q = np.tile([0.0, 0.3, 1.2, 0.0, 1.0, 0.0], (len(t), 1))
    q[:, 0] += 0.05 * t
    diff = np.array([1.0, 2.0, -3.0, 0.1, 0.0, -0.2])
    obs = np.tile(SENSOR_TOOL0 + diff, (len(t), 1))
    sen = np.tile(SENSOR_TOOL0, (len(t), 1))
    qb, delta = binned_increment(dyn, t, q, obs, sen, t.copy(), bins=10, settle_s=1.0)
    assert qb.shape == (10, 6)
    np.testing.assert_allclose(qb[:, 0], 0.05 * np.linspace(1.1, 2.9, 10), atol=2 * DT_S)
    for qi, di in zip(qb, delta):
        np.testing.assert_allclose(di, dyn.jacobian(qi).T @ diff, atol=1e-9)


def test_path_coordinate_and_refusals(dyn: RobotDynamics) -> None:
    np.testing.assert_allclose(path_coordinate(np.array([[0, 0, 0], [3, 4, 0], [3, 4, 1.0]])),
                               [0.0, 5.0, 6.0])
    with pytest.raises(ConfigError, match='expected samples after'):
        t = np.arange(0.0, 1.0, DT_S)
        q = np.zeros((len(t), 6))
        w = np.zeros((len(t), 6))
        binned_increment(dyn, t, q, w, w, t, bins=5, settle_s=2.0)
    for bad in ({'iterations': -1}, {'bins': 1}, {'gain': 0.0}, {'gain': 1.5},
                {'settle_s': -1.0}):
        with pytest.raises(ConfigError):
            CompensationSettings(**bad)  # type: ignore[arg-type]
