"""ReferenceClock: no holds is the identity, holds pause, resumes continue or re-engage."""

from __future__ import annotations

import numpy as np
import numpy.testing as npt
import pinocchio as pin
import pytest

from dobhsmic.core.config import StartupConfig
from dobhsmic.core.errors import ConfigError
from dobhsmic.core.reference_clock import ReferenceClock, ResumeKind, scale_reference
from dobhsmic.core.trajectory import LinearSegment

E, S, R, AFTER = 2.0, 4.0, 0.5, 0.05


def clock() -> ReferenceClock:
    return ReferenceClock(AFTER, R, E, S)


def test_no_holds_is_bit_identical_to_the_sample_time() -> None:
    c = clock()
    for k in range(0, 20001, 7):
        t = k * 0.001
        s = c.sample(t)
        assert s.tau_s == t and s.theta_s == t
        assert (s.rate, s.rate_dot) == (1.0, 0.0)


def test_hold_freezes_and_short_hold_continues_with_a_short_rate_ramp() -> None:
    c = clock()
    c.hold(3.0)
    c.hold(3.01)  # idempotent
    for t in (3.0, 3.01, 3.03):
        s = c.sample(t)
        assert (s.tau_s, s.theta_s, s.rate) == (3.0, 3.0, 0.0)
    kind, length = c.resume(3.03)
    assert kind is ResumeKind.CONTINUE and length == pytest.approx(0.03)
    assert c.sample(3.03).tau_s == pytest.approx(3.0, abs=1e-12)
    assert c.sample(3.03).rate == 0.0  # no velocity step: the rate ramps over the hold length
    assert c.sample(3.045).rate == pytest.approx(0.5)
    assert c.sample(5.0).tau_s == pytest.approx(5.0 - 0.03 - 0.015, abs=1e-12)
    assert c.sample(5.0).theta_s == c.sample(5.0).tau_s
    assert c.sample(5.0).rate == 1.0
    assert c.resume(5.0) == (ResumeKind.NONE, 0.0)


def test_long_hold_reengages_with_a_rate_ramp_and_no_catch_up() -> None:
    c = clock()
    c.hold(8.0)
    kind, length = c.resume(9.0)
    assert kind is ResumeKind.REENGAGE and length == pytest.approx(1.0)
    ts = np.arange(9.0, 10.0, 1e-4)
    samples = [c.sample(t) for t in ts]
    tau = np.array([s.tau_s for s in samples])
    rate = np.array([s.rate for s in samples])
    assert tau[0] == pytest.approx(8.0, abs=1e-12)  # continuous: no jump of the reference
    assert rate[0] == pytest.approx(0.0, abs=1e-12)
    # d tau / dt equals the reported rate, d rate / dt the reported rate_dot (finite diffs).
    npt.assert_allclose(np.gradient(tau, ts)[1:-1], rate[1:-1], atol=2e-4)
    rate_dot = np.array([s.rate_dot for s in samples])
    inside = (ts > 9.0 + 1e-3) & (ts < 9.0 + R - 1e-3)
    npt.assert_allclose(np.gradient(rate, ts)[inside], rate_dot[inside], atol=1e-6)
    assert c.sample(12.0).tau_s == pytest.approx(8.0 + 3.0 - R / 2, abs=1e-12)
    assert c.sample(12.0).rate == 1.0


def test_reengage_replays_the_startup_ramp_in_resume_ramp_s() -> None:
    c = clock()
    startup = StartupConfig(engage_delay_s=E, ramp_s=S)
    assert startup.phase(c.sample(7.0).theta_s)[0] == 'active'
    c.hold(7.0)
    c.resume(8.0)
    for x, expected in ((0.0, 0.0), (R / 4, 0.25), (R / 2, 0.5)):
        phase, factor = startup.phase(c.sample(8.0 + x).theta_s)
        assert phase == 'ramp' and factor == pytest.approx(expected, abs=1e-9)
    assert startup.phase(c.sample(8.0 + R).theta_s) == ('active', 1.0)
    # A short hold during the replayed ramp pauses it.
    c.hold(8.1)
    c.resume(8.12)
    assert startup.phase(c.sample(8.12).theta_s)[1] == pytest.approx(0.1 / R, abs=1e-9)


def test_hold_while_waiting_keeps_theta_on_the_reference_time() -> None:
    c = clock()
    c.hold(1.0)
    kind, _ = c.resume(2.0)
    assert kind is ResumeKind.REENGAGE
    s = c.sample(2.0 + R + 0.5)
    assert s.theta_s == s.tau_s  # the start-up delay counts reference time
    assert s.tau_s < E


def test_forced_reengage_after_a_short_hold() -> None:
    c = clock()
    c.hold(7.0)
    assert c.resume(7.001, reengage=True)[0] is ResumeKind.REENGAGE
    assert c.sample(7.001).rate == 0.0
    assert c.reengages == 1


@pytest.mark.parametrize('bad', [0.0, -1.0, float('nan')])
def test_settings_are_validated(bad: float) -> None:
    with pytest.raises(ConfigError):
        ReferenceClock(bad, R, E, S)
    with pytest.raises(ConfigError):
        ReferenceClock(AFTER, bad, E, S)


def test_scaled_reference_is_the_derivative_along_the_clock() -> None:
    start = np.eye(4)
    start[:3, :3] = pin.exp3(np.array([np.pi, 0.0, 0.0]))
    start[:3, 3] = [0.3, -0.05, 0.25]
    end = start.copy()
    end[:3, 3] += [0.05, 0.0, 0.0]
    seg = LinearSegment(start, end, speed_m_s=0.01)
    c = clock()
    c.hold(2.0)
    c.resume(3.0)
    h = 1e-5
    for t in (3.05, 3.2, 3.45, 4.0):
        s = c.sample(t)
        ref = scale_reference(seg.sample(s.tau_s), s.rate, s.rate_dot)
        pa = seg.sample(c.sample(t - h).tau_s).pose[:3, 3]
        pb = seg.sample(c.sample(t + h).tau_s).pose[:3, 3]
        v_base = (pb - pa) / (2 * h)
        npt.assert_allclose(ref.pose[:3, :3] @ ref.twist_tool0[:3], v_base, atol=1e-8)

        def velocity(t_s: float) -> np.ndarray:
            cs = c.sample(t_s)
            return scale_reference(seg.sample(cs.tau_s), cs.rate, cs.rate_dot).twist_tool0

        accel = (velocity(t + h) - velocity(t - h)) / (2 * h)
        npt.assert_allclose(ref.accel_tool0, accel, atol=1e-6)
    unscaled = seg.sample(5.0)
    assert scale_reference(unscaled, 1.0, 0.0) is unscaled
