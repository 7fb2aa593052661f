"""WrenchInput: the controller's wrench checks, latest sample and restarts (no ROS graph)."""

from __future__ import annotations

from typing import Any

from geometry_msgs.msg import WrenchStamped
import numpy as np

from dobhsmic.core.sample_timing import SampleCheckConfig
from dobhsmic.nodes.wrench_input import WrenchInput

DT_NS = 1_000_000


class Logger:
    def __init__(self) -> None:
        self.errors: list[str] = []

    def error(self, text: str, **_: Any) -> None:
        self.errors.append(text)


def _msg(stamp_ns: int, fz: float = -30.0) -> WrenchStamped:
    msg = WrenchStamped()
    msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(stamp_ns, 10**9)
    msg.wrench.force.z = fz
    return msg


def _input() -> tuple[WrenchInput, Logger, list[float]]:
    log = Logger()
    now = [1.0]
    checks = SampleCheckConfig(nominal_dt_s=0.001, gap_s=0.05)
    return WrenchInput(checks, log, clock=lambda: now[0]), log, now


def test_keeps_the_latest_finite_wrench_and_drops_a_nonfinite_one() -> None:
    wi, log, _ = _input()
    assert wi.wrench is None and wi.stamp_ns is None
    assert wi.accept(_msg(10 * DT_NS, -30.0))
    assert wi.stamp_ns == 10 * DT_NS and wi.wrench is not None
    np.testing.assert_array_equal(wi.wrench, [0.0, 0.0, -30.0, 0.0, 0.0, 0.0])
    assert not wi.accept(_msg(11 * DT_NS, float('nan')))
    assert wi.rejected == 1 and 'expected finite values' in log.errors[-1]
    assert wi.stamp_ns == 10 * DT_NS and wi.wrench[2] == -30.0  # the NaN did not replace it


def test_duplicate_is_kept_out_of_order_is_dropped() -> None:
    wi, log, _ = _input()
    assert wi.accept(_msg(10 * DT_NS, -30.0))
    assert wi.accept(_msg(10 * DT_NS, -31.0))   # re-sent (lockstep): not an error
    assert wi.rejected == 0 and wi.wrench is not None and wi.wrench[2] == -31.0
    assert not wi.accept(_msg(9 * DT_NS, -32.0))
    assert wi.rejected == 1 and wi.stamp_ns == 10 * DT_NS and len(log.errors) == 1


def test_a_gap_is_one_restart_taken_once() -> None:
    wi, _, now = _input()
    for k in range(5):
        now[0] += 0.001
        assert wi.accept(_msg(k * DT_NS))
    assert wi.restarts == 0 and not wi.take_restart()
    now[0] += 0.2
    assert wi.accept(_msg(204 * DT_NS))          # 200 ms later: more than gap_s 50 ms
    assert wi.restarts == 1
    assert wi.take_restart() and not wi.take_restart()
