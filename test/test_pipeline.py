"""ForceControlPipeline: reference + controller + IK + safety clamps, set_desired_wrench."""

from __future__ import annotations

import dataclasses
from types import SimpleNamespace

import numpy as np
import numpy.testing as npt
import pytest

from dobhsmic.core.config import ControllerConfig, SafetyConfig, StartupConfig
from dobhsmic.core.dynamics import RobotDynamics
from dobhsmic.core.errors import ConfigError, InputError
from dobhsmic.core.force_controller import CartesianState, apply_offset_tool0, pose_error_tool0
from dobhsmic.core.ik import IKSolver
from dobhsmic.core.pipeline import ForceControlPipeline, make_controller
from dobhsmic.core.supervision import SupervisionConfig
from dobhsmic.core.trajectory import LinearSegment, hold

URDF = 'description/rb03a1_like_nominal_paper_like.urdf'
Q0 = np.deg2rad([0.0, 30.0, -30.0, 0.0, 90.0, 0.0])
WRENCH = np.array([0.5, 0.2, -30.0, 0.0, 0.0, 0.0])
# Command bounds that never act (for tests of the joint clamps and the IK on their own; the
# bounds relative to the measured pose have their own tests in test_pipeline_supervision.py).
LOOSE = SupervisionConfig(max_press_lead_m=10.0, max_lateral_lead_m=10.0,
                          max_lead_rot_rad=3.0, max_command_speed_m_s=1e3)


@pytest.fixture(scope='module')
def dyn() -> RobotDynamics:
    return RobotDynamics.from_urdf(URDF)


def make(dyn: RobotDynamics, traj=None, safety: SafetyConfig | None = None,
         startup: StartupConfig | None = None, ctrl: str = 'hsmic',
         supervision: SupervisionConfig | None = None) -> ForceControlPipeline:
    cfg = ControllerConfig(type=ctrl, startup=startup or StartupConfig(),
                           safety=safety or SafetyConfig())
    if traj is None:
        start = dyn.frame_pose(Q0)
        end = start.copy()
        end[0, 3] += 0.15
        traj = LinearSegment(start, end, speed_m_s=0.01)
    pipe = ForceControlPipeline(dyn, IKSolver(dyn), make_controller(cfg), traj, cfg,
                                supervision)
    pipe.reset(Q0)
    return pipe


def test_waiting_phase_tracks_the_reference(dyn: RobotDynamics) -> None:
    pipe = make(dyn)
    q, dq = Q0.copy(), np.zeros(6)
    for k in range(200):
        out = pipe.step(k * 1e-3, q, dq, WRENCH)
        assert out.controller_step is not None and out.controller_step.phase == 'waiting'
        assert out.ik_status == 'converged' and not out.flags
        npt.assert_allclose(out.pose_command, out.reference.pose, atol=1e-12)
        npt.assert_allclose(dyn.frame_pose(out.q_command), out.reference.pose, atol=1e-6)
        dq = (out.q_command - q) / 1e-3
        q = out.q_command


def test_active_controller_offsets_the_command_along_tool_z(dyn: RobotDynamics) -> None:
    st = StartupConfig(engage_delay_s=0.0, ramp_s=0.0)
    pipe = make(dyn, traj=hold(dyn.frame_pose(Q0), 10.0), startup=st)
    q = Q0.copy()
    for k in range(300):
        out = pipe.step(k * 1e-3, q, np.zeros(6), np.array([0, 0, -20.0, 0, 0, 0]))
        q = out.q_command
    off = out.offset_tool0
    assert off[2] > 0.0                           # |F| too small: press further (+Z tool0)
    npt.assert_allclose(pose_error_tool0(out.reference.pose, out.pose_command), off,
                        atol=1e-12)
    npt.assert_allclose(dyn.frame_pose(q), apply_offset_tool0(out.reference.pose, off),
                        atol=1e-6)


def test_nonfinite_input_holds_the_last_command(dyn: RobotDynamics) -> None:
    pipe = make(dyn, startup=StartupConfig(engage_delay_s=0.0, ramp_s=0.0))
    out = pipe.step(1.0, Q0, np.zeros(6), WRENCH)
    z_before = pipe.controller.z.copy()  # type: ignore[attr-defined]
    for bad in ((np.nan, Q0, WRENCH), (1.001, Q0 + np.nan, WRENCH),
                (1.001, Q0, np.r_[WRENCH[:5], np.inf])):
        t, q, w = bad
        held = pipe.step(t, q, np.zeros(6), w)
        assert held.flags == {'nonfinite_input'}
        assert held.controller_step is None and held.ik_status == 'skipped'
        npt.assert_array_equal(held.q_command, out.q_command)
        npt.assert_array_equal(held.pose_command, out.pose_command)
    npt.assert_array_equal(pipe.controller.z, z_before)  # type: ignore[attr-defined]
    fresh = make(dyn)
    fresh.reset()
    with pytest.raises(InputError, match='expected a finite first measurement'):
        fresh.step(0.0, Q0 + np.nan, np.zeros(6), WRENCH)
    with pytest.raises(InputError, match=r'expected shapes \(6,\)'):
        fresh.step(0.0, Q0[:5], np.zeros(6), WRENCH)


def test_joint_speed_clamp(dyn: RobotDynamics) -> None:
    target = dyn.frame_pose(Q0)
    target[0, 3] += 0.003                                   # 3 mm jump of the reference
    safety = SafetyConfig(joint_speed_scale=0.1)
    pipe = make(dyn, traj=hold(target, 5.0), safety=safety, supervision=LOOSE)
    out = pipe.step(0.0, Q0, np.zeros(6), WRENCH)
    step_max = 0.1 * dyn.velocity_limit_rad_s * 1e-3
    assert 'speed_clamped' in out.flags
    assert np.all(np.abs(out.q_command - Q0) <= step_max + 1e-15)
    npt.assert_allclose(np.max(np.abs(out.q_command - Q0) / step_max), 1.0)
    q = out.q_command
    for k in range(200):                                     # it gets there, step by step
        out = pipe.step((k + 1) * 1e-3, q, np.zeros(6), WRENCH)
        q = out.q_command
    assert 'speed_clamped' not in out.flags
    npt.assert_allclose(dyn.frame_pose(q), target, atol=1e-6)


def test_joint_limit_clamp(dyn: RobotDynamics) -> None:
    # joint_5 at 90 deg; the margin puts its upper bound 0.02 rad below that.
    margin = dyn.upper_rad[4] - Q0[4] + 0.02
    safety = SafetyConfig(joint_limit_margin_rad=margin)
    pipe = make(dyn, traj=hold(dyn.frame_pose(Q0), 1.0), safety=safety, supervision=LOOSE)
    q = Q0.copy()
    upper = dyn.upper_rad - margin
    for k in range(50):
        out = pipe.step(k * 1e-3, q, np.zeros(6), WRENCH)
        assert 'limit_clamped' in out.flags
        assert np.all(out.q_command <= np.maximum(upper, Q0) + 1e-12)
        q = out.q_command
    npt.assert_allclose(q[4], upper[4], atol=1e-12)


def test_ik_failure_holds_the_command(dyn: RobotDynamics) -> None:
    far = dyn.frame_pose(Q0)
    far[:3, 3] = [2.0, 0.0, 0.3]                             # out of reach
    pipe = make(dyn, traj=hold(far, 1.0), supervision=LOOSE)
    out = pipe.step(0.0, Q0, np.zeros(6), WRENCH)
    assert 'ik_failed' in out.flags and out.ik_status != 'converged'
    assert out.mode == 'ik_failed' and out.report is not None and 'IK ' in out.report.text
    npt.assert_array_equal(out.q_command, Q0)
    npt.assert_array_equal(out.offset_tool0, np.zeros(6))


def test_force_limit_latches_backoff_until_reset(dyn: RobotDynamics) -> None:
    safety = SafetyConfig(force_limit_n=100.0, backoff_speed_m_s=0.005)
    pipe = make(dyn, traj=hold(dyn.frame_pose(Q0), 10.0), safety=safety,
                startup=StartupConfig(engage_delay_s=0.0, ramp_s=0.0))
    q = Q0.copy()
    out = pipe.step(0.0, q, np.zeros(6), np.array([0, 0, -150.0, 0, 0, 0]))
    assert 'backoff' in out.flags and out.controller_step is None
    for k in range(1, 400):                                  # the force is fine again ...
        out = pipe.step(k * 1e-3, out.q_command, np.zeros(6), WRENCH)
        assert 'backoff' in out.flags                        # ... but the latch holds
    npt.assert_allclose(out.offset_tool0[2], -0.005 * 1e-3 * 400, rtol=1e-9)
    npt.assert_allclose(out.offset_tool0[[0, 1, 3, 4, 5]], 0.0, atol=1e-15)
    # Retracting along -Z of tool0 (tool Z points down here, so the tool moves up in base).
    npt.assert_allclose(dyn.frame_pose(out.q_command)[2, 3] - dyn.frame_pose(Q0)[2, 3],
                        0.002, atol=1e-6)
    pipe.reset(out.q_command)
    out = pipe.step(0.5, out.q_command, np.zeros(6), WRENCH)
    assert 'backoff' not in out.flags and out.controller_step is not None


def test_pipeline_runs_every_controller_type(dyn: RobotDynamics) -> None:
    for ctrl in ('hsmic', 'impedance', 'proportional'):
        pipe = make(dyn, ctrl=ctrl, startup=StartupConfig(engage_delay_s=0.0, ramp_s=0.0))
        q = Q0.copy()
        for k in range(50):
            out = pipe.step(k * 1e-3, q, np.zeros(6), np.array([0, 0, -20.0, 0, 0, 0]))
            q = out.q_command
        assert out.offset_tool0[2] > 0.0, ctrl


STATES = {'hsmic': ('z', 'w'), 'impedance': ('offset', 'w'), 'proportional': ()}


def _controller_inputs(k: int) -> tuple[CartesianState, SimpleNamespace, np.ndarray]:
    pose = np.eye(4)
    pose[2, 3] = 2e-4 * np.sin(0.02 * k)
    twist = np.array([0.0, 0.0, 4e-3 * np.cos(0.02 * k), 0.0, 0.0, 0.0])
    ref = SimpleNamespace(pose=np.eye(4), twist_tool0=np.zeros(6), accel_tool0=np.zeros(6))
    wrench = np.array([0.1, -0.2, -35.0 - 8.0 * np.sin(0.013 * k), 0.0, 0.01, 0.0])
    return CartesianState(pose, twist), ref, wrench


@pytest.mark.parametrize('kind', sorted(STATES))
def test_set_desired_wrench_keeps_the_controller_state(kind: str) -> None:
    """Changing F_d mid-run equals a controller built for the new F_d with the old states."""
    dyn = SimpleNamespace(M_x=np.diag([8.0, 8.0, 8.0, 0.2, 0.2, 0.05]), C_x=np.zeros((6, 6)))
    before = ControllerConfig(type=kind, desired_wrench_tool0=(0, 0, -40.0, 0, 0, 0),
                              startup=StartupConfig(engage_delay_s=0.0, ramp_s=0.1))
    after = dataclasses.replace(before, desired_wrench_tool0=(0, 0, -60.0, 0, 0, 0))
    running = make_controller(before)
    for k in range(300):
        meas, ref, wrench = _controller_inputs(k)
        running.update(k * 1e-3, meas, ref, wrench, dyn)
    reference, restarted = make_controller(after), make_controller(after)
    for name in STATES[kind]:
        setattr(reference, name, getattr(running, name).copy())
        assert np.abs(getattr(running, name)).max() > 0.0, name   # a state worth keeping
    running.set_desired_wrench(after.desired_wrench_tool0)
    assert running.config == after
    for k in range(300, 400):
        meas, ref, wrench = _controller_inputs(k)
        got = running.update(k * 1e-3, meas, ref, wrench, dyn)
        want = reference.update(k * 1e-3, meas, ref, wrench, dyn)
        fresh = restarted.update(k * 1e-3, meas, ref, wrench, dyn)
        for a, b in zip(got[:4], want[:4]):
            npt.assert_array_equal(a, b)
        assert got.force_error_n[2] == pytest.approx(-60.0 - wrench[2], abs=1e-12)
        if k == 300 and STATES[kind]:
            assert np.abs(got.delta_tool0 - fresh.delta_tool0).max() > 1e-9  # not restarted


def test_pipeline_set_desired_wrench_reaches_the_controller(dyn: RobotDynamics) -> None:
    pipe = make(dyn, startup=StartupConfig(engage_delay_s=0.0, ramp_s=0.0))
    for k in range(20):
        pipe.step(k * 1e-3, Q0, np.zeros(6), WRENCH)
    z = pipe.controller.z.copy()  # type: ignore[attr-defined]
    pipe.set_desired_wrench([0, 0, -10.0, 0, 0, 0])
    assert pipe.config.desired_force_n == -10.0 == pipe.controller.config.desired_force_n
    npt.assert_array_equal(pipe.controller.z, z)  # type: ignore[attr-defined]
    out = pipe.step(0.02, Q0, np.zeros(6), WRENCH)
    assert out.controller_step is not None
    assert out.controller_step.force_error_n[2] == pytest.approx(-10.0 + 30.0)
    with pytest.raises(ConfigError):
        pipe.set_desired_wrench([0, 0, float('nan'), 0, 0, 0])
