"""CommandWatchdog: a dead or late controller is reported once, reminded, and its end too."""

from __future__ import annotations

import pytest

from sim_bridge.command_watchdog import CommandWatchdog


def test_gap_is_reported_once_reminded_and_its_end_logged() -> None:
    dog = CommandWatchdog(max_missing_cycles=20, dt_s=0.001, throttle_s=1.0)
    assert all(dog.step(True) is None for _ in range(100))
    events = [(k, e) for k in range(2500) if (e := dog.step(False)) is not None]
    assert events[0][0] == 19 and events[0][1].severity == 'warning'
    assert 'no command for 20 cycles (20 ms)' in events[0][1].text
    assert [k for k, _ in events[1:]] == [1019, 2019]  # one reminder per second
    end = dog.step(True)
    assert end is not None and 'after 2500 cycles (2500 ms)' in end.text
    assert (dog.gaps, dog.cycles_without_command, dog.longest_gap_cycles) == (1, 2500, 2500)
    assert 'longest 2500 ms' in dog.summary()


def test_short_misses_are_counted_but_not_reported() -> None:
    dog = CommandWatchdog(max_missing_cycles=20, dt_s=0.001)
    for _ in range(50):
        assert dog.step(False) is None  # 1 of 2 cycles late: counted only
        assert dog.step(True) is None
    assert dog.gaps == 0 and dog.cycles_without_command == 50


def test_threshold_must_be_positive() -> None:
    with pytest.raises(ValueError):
        CommandWatchdog(0, 0.001)
