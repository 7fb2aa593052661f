"""The fast paths of the 1 ms loop give the same numbers as the reference formulas.

The shortcuts: the LU fast path of :func:`dobhsmic.core.jacobian_inverse.invert_jacobian`
(lazy singular values) that the observer and the controller share, the IK's kept kinematics of
the warm-start seed and the cached constant-orientation branch of ``LinearSegment.sample``.
Each test runs the shortcut against the general formula on seeded inputs.
"""

from __future__ import annotations

import numpy as np
import numpy.testing as npt
import pinocchio as pin
import pytest

from dobhsmic.core.config import ControllerConfig, StartupConfig
from dobhsmic.core.dynamics import RobotDynamics
from dobhsmic.core.friction import FrictionModel
from dobhsmic.core.ik import IKSolver
from dobhsmic.core.jacobian_inverse import JacobianInverse, damped_inverse
from dobhsmic.core.observer import MomentumObserver, ObserverConfig
from dobhsmic.core.pipeline import ForceControlPipeline, make_controller
from dobhsmic.core.terms import CartesianDynamics
from dobhsmic.core.trajectory import LinearSegment, _interp

URDF = 'description/rb03a1_like_nominal_paper_like.urdf'
Q0 = np.deg2rad([0.0, 30.0, -30.0, 0.0, 90.0, 0.0])
FRICTION = FrictionModel([2.0, 2.0, 1.2, 0.3, 0.25, 0.15], [1.2, 1.5, 0.8, 0.25, 0.2, 0.12])


@pytest.fixture(scope='module')
def dyn() -> RobotDynamics:
    return RobotDynamics.from_urdf(URDF)


def _reference_cartesian(dyn: RobotDynamics, q: np.ndarray,
                         dq: np.ndarray) -> CartesianDynamics:
    """CartesianDynamics on the damped formula alone (no LU fast path)."""
    terms = dyn.terms(q, dq)
    return CartesianDynamics(terms, damped_inverse(terms.J, 1e-4, dyn.singular_value_threshold))


def test_fast_inverse_matches_the_damped_formula(dyn: RobotDynamics) -> None:
    rng = np.random.default_rng(3)
    fast_count = 0
    for _ in range(40):
        q = Q0 + rng.normal(scale=0.4, size=6)
        dq = rng.normal(scale=0.5, size=6)
        ref = _reference_cartesian(dyn, q, dq)
        fast = dyn.cartesian(q, dq)
        if fast.damping_applied == 0.0:
            fast_count += 1
            assert ref.damping_applied == 0.0
        for name in ('pose', 'J', 'J_dot', 'M', 'C_r', 'G'):
            npt.assert_array_equal(getattr(fast, name), getattr(ref, name))
        for name in ('J_inv', 'M_x', 'C_x', 'G_x', 'F_f'):
            a, b = getattr(fast, name), getattr(ref, name)
            npt.assert_allclose(a, b, rtol=1e-9, atol=1e-9 * max(1.0, float(np.abs(b).max())))
        npt.assert_allclose(fast.sigma_min, ref.sigma_min, rtol=1e-12)
        npt.assert_allclose(fast.condition_number, ref.condition_number, rtol=1e-12)
        tau = rng.normal(size=6)
        npt.assert_allclose(fast.wrench_from_joint_torque(tau), ref.wrench_from_joint_torque(tau),
                            rtol=1e-9, atol=1e-9)
    assert fast_count >= 30                     # the shortcut is the common case


def test_fast_inverse_falls_back_near_a_singularity(dyn: RobotDynamics) -> None:
    q = np.array([0.0, 0.3, 0.0, 0.0, 0.0, 0.0])          # wrist singular (q5 = 0)
    fast = dyn.cartesian(q, np.zeros(6))
    ref = _reference_cartesian(dyn, q, np.zeros(6))
    assert fast.damping_applied > 0.0
    npt.assert_array_equal(fast.M_x, ref.M_x)
    npt.assert_array_equal(fast.J_inv, ref.J_inv)


def test_ik_kept_kinematics_are_exact(dyn: RobotDynamics) -> None:
    """A solver that recomputes the seed's kinematics every call returns the same bits."""
    cached, fresh = IKSolver(dyn), IKSolver(dyn)
    rng = np.random.default_rng(4)
    pose = dyn.frame_pose(Q0)
    q_a = q_b = Q0.copy()
    for k in range(300):
        step = np.eye(4)
        step[:3, 3] = rng.normal(scale=1e-5 if k % 50 else 3e-2, size=3)
        step[:3, :3] = pin.exp3(rng.normal(scale=1e-5, size=3))
        pose = pose @ step
        fresh._kin.q_list = None                 # forget: full recomputation
        res_a = cached.solve(pose, q_a)
        res_b = fresh.solve(pose, q_b)
        npt.assert_array_equal(res_a.q, res_b.q)
        assert (res_a.status, res_a.iterations) == (res_b.status, res_b.iterations)
        assert res_a.position_error_m == res_b.position_error_m
        q_a, q_b = res_a.q, res_b.q
        if res_a.converged:
            npt.assert_allclose(dyn.frame_pose(q_a)[:3, 3], pose[:3, 3], atol=2e-6)


def test_linear_segment_cache_matches_interp(dyn: RobotDynamics) -> None:
    start = dyn.frame_pose(Q0)
    end = start.copy()
    end[:3, 3] += [0.05, -0.02, 0.01]
    seg = LinearSegment(start, end, speed_m_s=0.02, blend_s=0.3)
    for t in np.linspace(-0.2, seg.duration_s + 0.2, 801):
        ref = seg.sample(float(t))
        s, sd, sdd = seg.timing(float(t))
        expected = _interp(start[:3, 3], end[:3, 3], start[:3, :3], np.zeros(3), s, sd, sdd)
        npt.assert_array_equal(ref.pose, expected.pose)
        npt.assert_array_equal(ref.twist_tool0, expected.twist_tool0)
        npt.assert_array_equal(ref.accel_tool0, expected.accel_tool0)
    a, b = seg.sample(1.0), seg.sample(1.0)
    a.twist_tool0[:] = 99.0                       # outputs are fresh arrays
    assert not np.any(b.twist_tool0 == 99.0) and not np.any(seg.sample(1.0).twist_tool0 == 99.0)


def test_observer_wrench_matches_damped_solve(dyn: RobotDynamics) -> None:
    obs = MomentumObserver(dyn, ObserverConfig(gains_per_s=[1, 10, 5, 0.5, 1, 0.01],
                                               friction=FRICTION))
    rng = np.random.default_rng(5)
    for k in range(200):
        q = Q0 + 0.01 * np.sin(0.01 * k + np.arange(6))
        dq = 0.2 * np.cos(0.01 * k + np.arange(6))
        tau = dyn.gravity(q) + rng.normal(scale=0.5, size=6)
        est = obs.update(q, dq, tau)
        jac = dyn.jacobian(q)
        npt.assert_allclose(est.wrench_tool0, damped_inverse(jac, 1e-4, 0.02).J_inv_T @ est.r_nm,
                            rtol=1e-9, atol=1e-12)


def test_pipeline_matches_the_reference_cartesian_path(dyn: RobotDynamics) -> None:
    """The loop on the LU fast path equals the loop on the damped formula alone (1e-9)."""
    cfg = ControllerConfig(startup=StartupConfig(engage_delay_s=0.2, ramp_s=0.3))
    start = dyn.frame_pose(Q0)
    end = start.copy()
    end[0, 3] += 0.15
    runs = []
    for reference_path in (False, True):
        d = RobotDynamics.from_urdf(URDF)
        if reference_path:
            def reference(jacobian: np.ndarray, damping: float = 1e-4) -> JacobianInverse:
                return damped_inverse(jacobian, damping, 0.02)

            d.invert_jacobian = reference  # type: ignore[method-assign]
        pipe = ForceControlPipeline(d, IKSolver(d), make_controller(cfg),
                                    LinearSegment(start, end, speed_m_s=0.01), cfg)
        pipe.reset(Q0)
        rng = np.random.default_rng(6)
        q, dq = Q0.copy(), np.zeros(6)
        out_q, out_z = [], []
        for k in range(1200):
            w = np.array([0.3, 0.1, -30.0 - 5.0 * np.sin(0.01 * k), 0.0, 0.01, 0.0])
            out = pipe.step(k * 1e-3, q, dq, w + rng.normal(scale=0.05, size=6))
            q_new = q + 0.6 * (out.q_command - q) + rng.normal(scale=2e-6, size=6)
            dq, q = (q_new - q) / 1e-3, q_new
            out_q.append(out.q_command)
            out_z.append(np.r_[pipe.controller.z, pipe.controller.w])  # type: ignore[attr-defined]
        runs.append((np.array(out_q), np.array(out_z)))
    assert np.abs(runs[0][1]).max() > 1e-3            # the controller was active
    npt.assert_allclose(runs[0][0], runs[1][0], rtol=0, atol=1e-9)
    npt.assert_allclose(runs[0][1], runs[1][1], rtol=0, atol=1e-9)
