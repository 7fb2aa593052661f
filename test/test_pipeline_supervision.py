"""ForceControlPipeline supervision: holds, bumpless resumes, back-off, jumps, bounds, reports.

A synthetic plant closes the loop: the arm reaches each command within the cycle and the
tool presses a 20 kN/m surface (contact fz = -k penetration), so the force the pipeline
causes is known exactly, independently of the estimate it is fed.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
import numpy.testing as npt
import pytest

from dobhsmic.core.config import ControllerConfig, SafetyConfig, StartupConfig
from dobhsmic.core.dynamics import RobotDynamics
from dobhsmic.core.gain_sets import load_gain_set
from dobhsmic.core.ik import IKSolver
from dobhsmic.core.pipeline import ForceControlPipeline, PipelineOutput, make_controller
from dobhsmic.core.supervision import SupervisionConfig
from dobhsmic.core.trajectory import LinearSegment

URDF = 'description/rb03a1_like_nominal_paper_like.urdf'
Q0 = np.deg2rad([0.0, 30.0, -30.0, 0.0, 90.0, 0.0])
K_N_M = 20000.0
FD = -40.0
DT = 0.001


@pytest.fixture(scope='module')
def dyn() -> RobotDynamics:
    return RobotDynamics.from_urdf(URDF)


@dataclass
class Plant:
    """The arm follows the command; the tool presses a horizontal surface (tool Z down)."""

    dyn: RobotDynamics
    supervision: SupervisionConfig | None = None
    safety: SafetyConfig = field(default_factory=SafetyConfig)

    def __post_init__(self) -> None:
        p0 = self.dyn.frame_pose(Q0)
        end = p0.copy()
        end[0, 3] += 0.05
        self.surface_z = p0[2, 3] + 0.0015  # 1.5 mm penetration at the start: -30 N
        cfg = ControllerConfig(gain_set=load_gain_set('sim_tuned'), safety=self.safety,
                               desired_wrench_tool0=(0, 0, FD, 0, 0, 0),
                               startup=StartupConfig(engage_delay_s=0.2, ramp_s=0.5))
        self.pipe = ForceControlPipeline(self.dyn, IKSolver(self.dyn), make_controller(cfg),
                                         LinearSegment(p0, end, speed_m_s=0.01), cfg,
                                         self.supervision)
        self.pipe.reset(Q0)
        self.q, self.dq, self.k = Q0.copy(), np.zeros(6), 0
        self.outputs: list[PipelineOutput] = []
        self.fz: list[float] = []

    @property
    def t(self) -> float:
        return self.k * DT

    def contact_fz(self, q: np.ndarray) -> float:
        return -K_N_M * max(0.0, self.surface_z - self.dyn.frame_pose(q)[2, 3])

    def run(self, seconds: float, *, hold: str = '',
            wrench_fz: float | Callable[[int], float] | None = None,
            frozen: bool = False, dt_s: float | None = None,
            lateral_n: float = 0.0) -> list[PipelineOutput]:
        """Run cycles; ``frozen``: the arm does not move (a stuck or stale measurement).

        ``wrench_fz``: the estimate fed instead of the contact force (a number, or a function
        of the cycle index within this run); ``lateral_n``: an estimated tool0 fx (friction).
        """
        outs = []
        for i in range(int(round(seconds / DT))):
            if wrench_fz is None:
                fz = self.contact_fz(self.q)
            else:
                fz = wrench_fz(i) if callable(wrench_fz) else wrench_fz
            out = self.pipe.step(self.t, self.q, self.dq, np.array([lateral_n, 0, fz, 0, 0, 0]),
                                 hold_reason=hold, hold_detail='test', dt_s=dt_s)
            if not frozen:
                self.dq = (out.q_command - self.q) / DT
                self.q = out.q_command
            self.k += 1
            self.fz.append(self.contact_fz(self.q))
            outs.append(out)
        self.outputs += outs
        return outs


def only(values: set[float]) -> float:
    assert len(values) == 1, values
    return values.pop()


def steps(outs: list[PipelineOutput]) -> np.ndarray:
    """Per-cycle motion of the commanded tool position, m."""
    p = np.array([o.pose_command[:3, 3] for o in outs])
    return np.linalg.norm(np.diff(p, axis=0), axis=1)


def test_normal_run_is_identical_with_bounds_that_never_act(dyn: RobotDynamics) -> None:
    loose = SupervisionConfig(max_press_lead_m=10.0, max_lateral_lead_m=10.0,
                              max_lead_rot_rad=3.0, max_command_speed_m_s=1e3)
    a, b = Plant(dyn), Plant(dyn, supervision=loose)
    outs_a, outs_b = a.run(2.0), b.run(2.0)
    for oa, ob in zip(outs_a, outs_b):
        npt.assert_array_equal(oa.q_command, ob.q_command)
        assert oa.tau_s == ob.tau_s
    assert all(o.tau_s == k * DT for k, o in enumerate(outs_a))  # tau = t, bit for bit
    assert a.fz[-1] == pytest.approx(FD, abs=1.0)
    assert [o.report.text.split(' [')[0] for o in outs_a if o.report] == [
        'start -> waiting', 'waiting -> ramp', 'ramp -> active']


@pytest.mark.parametrize('hold_s', [0.05, 0.2, 1.0, 5.0, 60.0])
def test_any_hold_resumes_bumpless_from_the_measured_pose(dyn: RobotDynamics,
                                                          hold_s: float) -> None:
    plant = Plant(dyn)
    plant.run(2.0)
    before = plant.run(0.2)
    t_hold = plant.t
    held = plant.run(hold_s, hold='disabled')
    assert {o.mode for o in held} == {'disabled'}
    assert len({o.q_command.tobytes() for o in held}) == 1      # the last command, held
    assert only({o.tau_s for o in held}) == pytest.approx(t_hold, abs=1e-9)  # it stops
    after = plant.run(2.0)
    if hold_s >= 0.25:  # supervision.reengage_after_s: re-anchored at the measured pose
        assert after[0].mode == 'ramp' and after[0].reason == 'reengage'
        assert 'resumed after' in after[0].report.text
        assert 're-anchored' in after[0].report.text
        # The first command is the measured pose (the plant holds the last command).
        npt.assert_allclose(after[0].pose_command,
                            dyn.frame_pose(plant.outputs[-2001].q_command), atol=1e-9)
    else:  # a short hold continues in place, controller state kept
        assert after[0].mode == 'active' and after[0].reason == ''
        assert f'continued after {hold_s * 1e3:.0f} ms' in after[0].report.text
    # No catch-up: the commanded tool moves no faster after the resume than before the hold
    # (the 10 mm/s path).
    assert steps(after).max() <= 1.02 * steps(before).max()
    assert steps(before).max() < 0.0101 * DT
    # The reference continues where it stopped (no time skipped).
    assert after[0].tau_s == pytest.approx(t_hold, abs=1e-9)
    assert after[-1].mode == 'active'
    fz = np.array(plant.fz)
    assert np.abs(fz[-500:] - FD).max() < 1.0                     # back on the set point
    assert np.abs(fz[-2000:] - FD).max() < 3.0                    # within +-3 N throughout


def test_repeated_reengages_do_not_drift_from_the_plan(dyn: RobotDynamics) -> None:
    # A lateral force deflects the impedance axis X; re-engaging re-anchors the command, not
    # the plan, so ten re-engages leave the same deflection as one.
    plant = Plant(dyn)
    plant.run(3.0, lateral_n=10.0)
    deflection = pose_error(plant.outputs[-1])
    for _ in range(10):
        plant.run(0.3, hold='disabled', lateral_n=10.0)
        plant.run(1.5, lateral_n=10.0)
    assert abs(deflection[0]) > 1e-4  # 10 N on the 50 N/mm X impedance: 0.2 mm
    npt.assert_allclose(pose_error(plant.outputs[-1])[[0, 1, 3, 4, 5]],
                        deflection[[0, 1, 3, 4, 5]], atol=2e-5)


def pose_error(out: PipelineOutput) -> np.ndarray:
    from dobhsmic.core.force_controller import pose_error_tool0

    return pose_error_tool0(out.reference.pose, out.pose_command)


def test_a_short_hiccup_continues_in_place(dyn: RobotDynamics) -> None:
    plant = Plant(dyn)
    plant.run(2.0)
    plant.run(0.01, hold='wrench_stale')
    after = plant.run(0.1)
    assert after[0].mode == 'active' and after[0].reason == ''
    assert 'continued after 10 ms' in after[0].report.text
    assert after[0].tau_s == pytest.approx(plant.t - 0.1 - 0.01, abs=1e-9)


def test_stamp_gap_reengages(dyn: RobotDynamics) -> None:
    plant = Plant(dyn)
    plant.run(2.0)
    plant.k += 300  # 300 ms without a sample (the drive held the last command)
    out = plant.run(0.001, dt_s=0.301)[0]
    assert out.mode == 'ramp' and 'resumed after 0.301 s' in out.report.text


def test_backoff_retracts_a_bounded_distance_then_reset_resumes(dyn: RobotDynamics) -> None:
    sup = SupervisionConfig(backoff_distance_m=0.003)
    plant = Plant(dyn, supervision=sup)
    plant.run(2.0)
    tau_latch = plant.t
    latch = plant.run(0.002, wrench_fz=-500.0)
    assert latch[0].mode == 'backoff' and latch[0].report.severity == 'error'
    assert '500.0 N > force_limit_n 150 N' in latch[0].report.text
    out = plant.run(2.0)  # the estimate is fine again, the latch holds
    assert {o.mode for o in out} == {'backoff'}
    npt.assert_allclose(out[-1].offset_tool0[2] - latch[0].offset_tool0[2], -0.003 + 5e-6,
                        atol=1e-9)
    assert plant.fz[-1] == 0.0  # off the surface
    assert only({o.tau_s for o in out}) == pytest.approx(tau_latch, abs=1e-9)
    plant.pipe.request_reset()
    after = plant.run(3.0)
    assert after[0].mode == 'ramp' and after[0].reason == 'reset'
    assert after[0].tau_s == pytest.approx(tau_latch, abs=1e-9)  # the path goes on from there
    assert steps(after).max() < 0.0142 * DT  # path + approach at <= 10 mm/s each: no jump
    fz = np.array(plant.fz)
    assert np.abs(fz[-500:] - FD).max() < 1.0
    assert np.abs(fz).max() < 150.0


def test_estimate_jump_holds_then_settles(dyn: RobotDynamics) -> None:
    plant = Plant(dyn)
    plant.run(2.0)
    spike = plant.run(0.001, wrench_fz=-120.0)[0]  # below the limit, implausible step
    assert spike.mode == 'hold' and spike.reason == 'estimate_jump'
    outs = plant.run(1.2)
    first = next(i for i, o in enumerate(outs) if o.mode != 'hold')
    assert {o.reason for o in outs[:first]} == {'estimate_jump'}
    # The spike's end is a jump back: quiet for jump_settle_s = 0.2 s after it.
    assert first * DT == pytest.approx(0.2, abs=2e-3)
    after = outs[first:]
    assert after[0].mode == 'active'  # 0.2 s < reengage_after_s: continued in place
    assert 'continued after 201 ms' in after[0].report.text  # the spike + 0.2 s
    assert np.abs(np.array(plant.fz) - FD)[-500:].max() < 1.0


def test_restarted_wrench_source_settles_before_the_loop_resumes(dyn: RobotDynamics) -> None:
    plant = Plant(dyn)
    plant.run(2.0)
    plant.pipe.source_restarted(plant.t)
    settling = plant.run(1.0)
    assert {o.reason for o in settling} == {'wrench_restart'}
    after = plant.run(1.0)
    assert after[0].mode == 'ramp' and after[0].reason == 'wrench_restart'


def test_stale_measurement_never_leads_more_than_the_press_bound(dyn: RobotDynamics) -> None:
    # The measurement freezes (a stale loop) while the estimate asks to press harder: the
    # command may lead the measured pose by at most 1 mm along the pressing direction.
    plant = Plant(dyn)
    plant.run(2.0)
    measured = dyn.frame_pose(plant.q)
    fz0 = plant.fz[-1]
    outs = plant.run(1.0, wrench_fz=lambda i: min(fz0 + 0.5 * i, -5.0), frozen=True)
    assert all(o.mode == 'active' for o in outs)
    lead_z = np.array([(o.reference.pose[:3, :3].T @ (o.pose_command[:3, 3]
                                                       - measured[:3, 3]))[2] for o in outs])
    assert lead_z.max() <= 0.001 + 1e-12  # along the desired tool Z (the pressing axis)
    assert any('lead_limited' in o.flags for o in outs)
    # The force that a drive reaching the last command would cause: at most k * 1 mm more.
    assert plant.contact_fz(outs[-1].q_command) >= plant.fz[1999] - K_N_M * 0.001 - 1e-6


def test_flapping_holds_are_aggregated_in_the_log(dyn: RobotDynamics) -> None:
    plant = Plant(dyn)
    plant.run(2.0)
    reports = []
    for _ in range(300):  # 1 ms hold every 3 ms for 0.9 s: a late loop
        reports += [o.report for o in plant.run(0.001, hold='wrench_stale') if o.report]
        reports += [o.report for o in plant.run(0.002) if o.report]
    transitions = [r for r in reports if r.transition]
    assert len(transitions) == 2  # active -> hold, hold -> active: once each
    assert not any('repeated' in r.text for r in reports[:2])
    plant.run(0.2)
    summary = [o.report for o in plant.outputs[-200:] if o.report]
    assert len(summary) == 1 and 'repeated in the last' in summary[0].text
    assert 'hold (wrench_stale) x29' in summary[0].text
