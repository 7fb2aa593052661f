"""SampleTimeline: dt, missed samples and gaps from stamps; future and stale stamps rejected."""

from __future__ import annotations

import numpy as np
import pytest

from dobhsmic.core.errors import ConfigError
from dobhsmic.core.sample_timing import SampleCheckConfig, SampleTimeline, check_effort

MS = 1_000_000


def feed(tl: SampleTimeline, stamp_ns: int, arrival_s: float):
    verdict = tl.classify(stamp_ns, arrival_s)
    tl.commit(verdict)
    return verdict


def test_dt_missed_samples_and_gaps_come_from_the_stamps() -> None:
    tl = SampleTimeline(SampleCheckConfig(gap_s=0.05))
    first = feed(tl, 0, 10.0)
    assert first.accepted and first.dt_s == 0.001 and first.missed == 0
    v = feed(tl, 1 * MS, 10.001)
    assert (v.dt_s, v.missed, v.gap) == (pytest.approx(0.001), 0, False)
    v = feed(tl, 3 * MS, 10.003)  # one sample missing
    assert (v.dt_s, v.missed, v.gap) == (pytest.approx(0.002), 1, False)
    assert '2.0 ms' in v.detail
    v = feed(tl, 103 * MS, 10.103)  # the driver stalled for 0.1 s: a gap, still accepted
    assert v.accepted and v.gap and v.missed == 99
    assert (tl.accepted, tl.missed, tl.gaps) == (4, 100, 1)


def test_duplicates_and_older_stamps_are_rejected_without_state_change() -> None:
    tl = SampleTimeline()
    feed(tl, 5 * MS, 1.0)
    dup = tl.classify(5 * MS, 1.001)
    old = tl.classify(4 * MS, 1.001)
    assert (dup.accepted, dup.reason) == (False, 'duplicate')
    assert (old.accepted, old.reason) == (False, 'out_of_order')
    assert tl.last_stamp_ns == 5 * MS and tl.accepted == 1


def test_a_stamp_ahead_of_the_elapsed_wall_time_is_rejected() -> None:
    tl = SampleTimeline(SampleCheckConfig(max_future_s=0.1))
    feed(tl, 8000 * MS, 50.0)
    future = tl.classify(9001 * MS, 50.001)  # 1 s ahead after 1 ms of wall time
    assert (future.accepted, future.reason) == (False, 'future_stamp')
    assert 'expected a stamp at most' in future.detail
    tl.commit(future)  # not committed: the next real sample follows normally
    nxt = feed(tl, 8002 * MS, 50.002)
    assert nxt.accepted and nxt.missed == 1


def test_stream_that_restarted_its_clock_is_resynchronised() -> None:
    cfg = SampleCheckConfig(resync_samples=5)
    tl = SampleTimeline(cfg)
    feed(tl, 9000 * MS, 1.0)  # e.g. a first sample stamped far ahead: accepted
    for k in range(4):
        v = feed(tl, (100 + k) * MS, 1.001 + 0.001 * k)
        assert v.reason == 'out_of_order'
    v = feed(tl, 104 * MS, 1.005)
    assert v.accepted and v.resync and tl.resyncs == 1
    assert feed(tl, 105 * MS, 1.006).accepted


def test_out_of_order_samples_that_do_not_advance_do_not_resync() -> None:
    tl = SampleTimeline(SampleCheckConfig(resync_samples=3))
    feed(tl, 9000 * MS, 1.0)
    for _ in range(10):  # the same stale sample over and over: never a resync
        assert not feed(tl, 100 * MS, 1.001).accepted


def test_effort_limits() -> None:
    limits = np.array([180.0, 180.0, 90.0, 25.0, 25.0, 15.0])
    ok = np.array([170.0, -180.0, 90.0, 1.0, 0.0, 15.7])
    assert check_effort(ok, limits, 1.05) == ''
    bad = ok.copy()
    bad[1] = 1e4
    reason = check_effort(bad, limits, 1.05)
    assert 'effort[1]' in reason and '10000 N m' in reason
    assert check_effort(np.array([1e6]), np.array([0.0]), 1.05) == ''  # no limit in the model


@pytest.mark.parametrize('kwargs', [{'nominal_dt_s': 0.0}, {'gap_s': 0.0005},
                                    {'max_future_s': 0.0}, {'resync_samples': 1},
                                    {'effort_limit_factor': 0.9}])
def test_settings_are_validated(kwargs: dict) -> None:
    with pytest.raises(ConfigError):
        SampleCheckConfig(**kwargs)
