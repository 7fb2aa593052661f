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


def test_a_stamp_in_the_future_is_held_back_then_reported() -> None:
    tl = SampleTimeline(SampleCheckConfig(max_future_s=0.1))
    feed(tl, 8000 * MS, 50.0)
    suspect = feed(tl, 9001 * MS, 50.001)  # 1 s ahead after 1 ms of wall time
    assert (suspect.accepted, suspect.reason) == (False, 'suspect')
    nxt = feed(tl, 8002 * MS, 50.002)  # the stream goes on from before: it was the future
    assert nxt.accepted and nxt.missed == 1 and nxt.future
    assert 'expected a stamp at most 0.001 s + 0.1 s after the last one, got 1.001 s' in \
        nxt.future_detail
    assert tl.future_stamps == 1 and tl.last_stamp_ns == 8002 * MS


def test_a_stream_that_moved_on_confirms_its_suspect() -> None:
    tl = SampleTimeline(SampleCheckConfig(max_future_s=0.1))
    feed(tl, 8000 * MS, 50.0)
    assert feed(tl, 8500 * MS, 50.001).reason == 'suspect'  # a jump the next sample confirms
    nxt = feed(tl, 8501 * MS, 50.002)
    assert nxt.accepted and not nxt.future and nxt.gap and nxt.missed == 500
    assert tl.future_stamps == 0


def test_a_backlog_processed_late_is_not_taken_for_future_stamps() -> None:
    # Samples are generated at wall 10.0 + stamp. The node stalls from 10.1 to 11.6 s; then
    # it works off the 100 samples its queue kept (stamps 1.5-1.6 s, 0.1 ms apart: far more
    # stamp time than wall time between them), and the newest after a hole of 50 lost ones.
    tl = SampleTimeline(SampleCheckConfig(max_future_s=0.1))
    for k in range(100):
        assert feed(tl, k * MS, 10.0 + k * 0.001).accepted
    arrival = 11.6
    for k in list(range(1500, 1600)) + list(range(1650, 1660)):
        arrival = max(arrival + 0.0001, 10.0 + k * 0.001 + 0.0002)
        assert feed(tl, k * MS, arrival).accepted, k
    assert tl.gaps == 2 and tl.missed == 1400 + 50  # the stall and the 51 ms hole


def test_stamps_running_faster_than_the_wall_clock_are_accepted() -> None:
    tl = SampleTimeline(SampleCheckConfig(max_future_s=0.1))
    for k in range(20000):  # lockstep at 3x real time for 20 s of sim time
        assert feed(tl, k * MS, 5.0 + k * 0.001 / 3.0).accepted
    assert tl.classify(20000 * MS + 10**9, 5.0 + 20000 * 0.001 / 3.0).reason == 'suspect'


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
