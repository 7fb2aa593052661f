"""Supervisor: each transition reported once with its reason, steady holds throttled."""

from __future__ import annotations

import pytest

from dobhsmic.core.errors import ConfigError
from dobhsmic.core.supervisor import PHASE_CODES, REASON_CODES, Mode, Supervisor


def test_transitions_are_reported_once_with_reason_and_figures() -> None:
    sup = Supervisor(throttle_s=1.0)
    first = sup.update(0.0, Mode.WAITING)
    assert first is not None and first.transition and first.text.startswith('start -> waiting')
    assert sup.update(0.001, Mode.WAITING) is None
    hold = sup.update(8.0, Mode.HOLD, 'wrench_stale', 'wrench 35.0 ms old > 20.0 ms')
    assert hold is not None and hold.severity == 'warning'
    assert 'waiting -> hold (wrench_stale): wrench 35.0 ms old' in hold.text
    assert sup.phase_code == PHASE_CODES['hold'] == 4
    assert sup.reason_code == REASON_CODES['wrench_stale']
    # Same mode, other reason: a transition too.
    other = sup.update(8.1, Mode.HOLD, 'disabled')
    assert other is not None and other.transition


def test_a_steady_hold_is_reminded_every_throttle_period_only() -> None:
    sup = Supervisor(throttle_s=1.0)
    sup.update(0.0, Mode.ACTIVE)
    sup.update(1.0, Mode.HOLD, 'joint_state_stale')
    reminders = [r for k in range(1, 3500)
                 if (r := sup.update(1.0 + k * 0.001, Mode.HOLD, 'joint_state_stale'))]
    assert [r.transition for r in reminders] == [False, False, False]
    assert 'still hold (joint_state_stale) for 1.0 s' in reminders[0].text
    assert sup.time_in_s['hold'] == pytest.approx(3.499, abs=1e-9)
    # Running modes are never reminded.
    sup.update(5.0, Mode.ACTIVE)
    assert all(sup.update(5.0 + k, Mode.ACTIVE) is None for k in range(1, 5))
    assert sup.entries['hold'] == 1 and sup.entries['active'] == 2


def test_backoff_and_ik_failures_are_errors() -> None:
    sup = Supervisor()
    assert sup.update(0.0, Mode.BACKOFF, 'force_limit').severity == 'error'
    assert sup.update(0.1, Mode.IK_FAILED, 'ik_failed').severity == 'error'
    assert sup.update(0.2, Mode.DISABLED, 'disabled').severity == 'info'


def test_throttle_must_be_positive() -> None:
    with pytest.raises(ConfigError):
        Supervisor(throttle_s=0.0)
