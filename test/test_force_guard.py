"""ForceMonitor: force limit, implausible jumps of the estimate, settling after restarts."""

from __future__ import annotations

import numpy as np
import pytest

from dobhsmic.core.errors import ConfigError
from dobhsmic.core.force_guard import ForceMonitor, ForceStatus


def monitor() -> ForceMonitor:
    return ForceMonitor(force_limit_n=150.0, max_step_n=25.0, nominal_dt_s=0.001,
                        jump_settle_s=0.2, source_settle_s=1.0)


def test_smooth_estimates_are_ok_and_the_limit_is_reported() -> None:
    m = monitor()
    t, fz = 0.0, 0.0
    while fz > -149.0:  # a fast but physical rise: 1 N per ms
        assert m.check(t, fz, 0.001).status is ForceStatus.OK
        t, fz = t + 0.001, fz - 1.0
    verdict = m.check(t, -151.0, 0.001)
    assert verdict.status is ForceStatus.LIMIT and '151.0 N' in verdict.detail


def test_a_jump_holds_until_the_estimate_was_quiet_for_the_settle_time() -> None:
    m = monitor()
    m.check(1.0, -40.0, 0.001)
    jump = m.check(1.001, -100.0, 0.001)
    assert jump.status is ForceStatus.JUMP and '-40.0 -> -100.0' in jump.detail
    back = m.check(1.002, -40.0, 0.001)  # the spike ends: a jump back
    assert back.status is ForceStatus.JUMP
    t = 1.003
    while t < 1.002 + 0.2 - 1e-9:
        assert m.check(t, -40.0, 0.001).status is ForceStatus.SETTLING
        t += 0.001
    assert m.check(1.2025, -40.0, 0.001).status is ForceStatus.OK
    assert m.jumps == 2


def test_the_step_bound_scales_with_the_stamp_interval() -> None:
    m = monitor()
    m.check(1.0, -40.0, 0.001)
    assert m.check(1.004, -120.0, 0.004).status is ForceStatus.OK  # 80 N in 4 ms: 20 N/ms
    assert m.check(1.005, -40.0, 0.001).status is ForceStatus.JUMP


def test_a_restarted_source_settles_without_a_jump_verdict() -> None:
    m = monitor()
    m.check(1.0, -40.0, 0.001)
    m.source_restarted(3.0)
    first = m.check(3.0, 0.0, 2.0)  # no comparison with the estimate before the restart
    assert first.status is ForceStatus.SETTLING and first.cause == 'wrench_restart'
    for k in range(1, 999):  # the restarted observer converges (first order, 10 1/s)
        fz = -40.0 * (1.0 - float(np.exp(-10.0 * k * 0.001)))
        assert m.check(3.0 + k * 0.001, fz, 0.001).status is ForceStatus.SETTLING
    assert m.check(4.0, -40.0 * (1.0 - float(np.exp(-10.0))), 0.001).status is ForceStatus.OK
    assert m.restarts == 1


def test_settings_are_validated() -> None:
    with pytest.raises(ConfigError, match='max_step_n'):
        ForceMonitor(150.0, 0.0, 0.001, 0.2, 1.0)
    with pytest.raises(ConfigError, match='source_settle_s'):
        ForceMonitor(150.0, 25.0, 0.001, 0.2, -1.0)
