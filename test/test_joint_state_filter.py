"""How the joint-state filter reports its drops (dobhsmic.nodes.joint_state_filter), no DDS.

A fault is an error line, throttled per reason (one reason's reports never hide another's);
a re-sent sample (the same stamp as the last accepted one) is counted and logged at debug
level only: a start-up re-send is not a fault.
"""

from __future__ import annotations

from types import SimpleNamespace
from typing import Any

import numpy as np

from dobhsmic.nodes.joint_state_filter import THROTTLE_S, JointStateFilter

NAMES = [f'joint_{i}' for i in range(1, 7)]
LIMIT_NM = np.full(6, 100.0)


class _Logger:
    def __init__(self) -> None:
        self.lines: list[tuple[str, str]] = []

    def error(self, text: str, **kwargs: Any) -> None:
        self.lines.append(('error', text))

    def debug(self, text: str, **kwargs: Any) -> None:
        self.lines.append(('debug', text))


class _Clock:
    def __init__(self) -> None:
        self.now_s = 0.0

    def __call__(self) -> float:
        return self.now_s


def _msg(stamp_ns: int, effort_nm: float = 1.0) -> Any:
    sec, nsec = divmod(stamp_ns, 1_000_000_000)
    return SimpleNamespace(header=SimpleNamespace(stamp=SimpleNamespace(sec=sec, nanosec=nsec)),
                           name=list(NAMES), position=[0.1] * 6, velocity=[0.0] * 6,
                           effort=[effort_nm] * 6)


def _filter() -> tuple[JointStateFilter, _Logger, _Clock]:
    logger, clock = _Logger(), _Clock()
    return JointStateFilter(NAMES, logger, effort_limit_nm=LIMIT_NM, clock=clock), logger, clock


def _feed(f: JointStateFilter, clock: _Clock, stamp_ns: int, effort_nm: float = 1.0) -> bool:
    clock.now_s = stamp_ns * 1e-9
    return f.accept(_msg(stamp_ns, effort_nm)) is not None


def test_a_resent_sample_is_counted_and_logged_at_debug_level_only() -> None:
    f, logger, clock = _filter()
    assert _feed(f, clock, 0)
    assert not _feed(f, clock, 0)  # the start-up re-send of cycle 0
    assert f.rejected.counts['duplicate'] == 1
    assert [level for level, _ in logger.lines] == ['debug']
    assert 'duplicate' in logger.lines[0][1]


def test_each_reason_is_throttled_on_its_own() -> None:
    f, logger, clock = _filter()
    assert _feed(f, clock, 0)
    assert not _feed(f, clock, 1_000_000, effort_nm=1e4)   # effort: error
    assert not _feed(f, clock, 0)                          # re-send: debug, not hidden
    assert not _feed(f, clock, 2_000_000, effort_nm=1e4)   # effort again within THROTTLE_S
    assert [lvl for lvl, _ in logger.lines] == ['error', 'debug']
    assert 'effort_limit' in logger.lines[0][1]
    # After THROTTLE_S the next drop of that reason is reported again, with its count.
    step_ns = int(THROTTLE_S * 1e9) + 5_000_000
    assert _feed(f, clock, step_ns)
    assert not _feed(f, clock, step_ns + 1_000_000, effort_nm=1e4)
    assert logger.lines[-1][0] == 'error'
    assert '3 dropped for this reason so far' in logger.lines[-1][1]
