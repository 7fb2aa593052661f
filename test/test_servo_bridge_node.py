"""The servo bridge's lockstep start-up handshake (sim_bridge.servo_bridge_node), no DDS.

The node runs its loops against a stand-in executor that delivers the controller's commands
and a stand-in clock that each ``spin_once`` advances by its timeout, so the tests see every
message the bridge publishes, independent of the machine's load: cycle 0 goes out exactly
once, however late its command comes, and the bridge starts only once discovery has settled.
"""

from __future__ import annotations

from collections.abc import Iterator
import gc
import time
from typing import Any

import pytest

rclpy = pytest.importorskip('rclpy')

from rclpy.parameter import Parameter  # noqa: E402
from std_msgs.msg import Float64MultiArray  # noqa: E402

FIRST_COMMAND_DELAY_S = 1.2
"""A controller slow to answer cycle 0: long enough for any re-send timer to fire (none may)."""


class _Clock:
    """Stands in for the ``time`` module of the bridge: wall time advances only when told."""

    def __init__(self) -> None:
        self.now_s = 0.0

    def monotonic(self) -> float:
        return self.now_s

    def perf_counter(self) -> float:
        return self.now_s


@pytest.fixture
def clock(monkeypatch: pytest.MonkeyPatch) -> Iterator[_Clock]:
    from sim_bridge import servo_bridge_node

    fake = _Clock()
    monkeypatch.setattr(servo_bridge_node, 'time', fake)
    yield fake


class _Executor:
    """``spin_once`` that answers each new joint state with a command (cycle 0: late)."""

    def __init__(self, node: Any, stamps: list[int], clock: _Clock) -> None:
        self.node = node
        self.stamps = stamps
        self.clock = clock
        self.answered = 0
        self.published_at: float | None = None
        self.spins = 0

    def spin_once(self, timeout_sec: float = 0.0) -> None:
        self.spins += 1
        self.clock.now_s += min(timeout_sec, 0.01)
        if len(self.stamps) <= self.answered:
            return
        if self.published_at is None:
            self.published_at = self.clock.now_s
        if self.answered == 0 and self.clock.now_s - self.published_at < FIRST_COMMAND_DELAY_S:
            return
        msg = Float64MultiArray()
        msg.data = [float(v) for v in self.node.command]
        self.answered += 1
        self.node._on_command(msg)


def _bridge(context: Any, **params: Any) -> Any:
    from sim_bridge.servo_bridge_node import ServoBridgeNode

    values = {'scenario': 'exp3', 'profile': 'ideal', 'min_subscribers': 0,
              'duration_s': 0.005, 'on_finish': 'idle', 'startup_settle_s': 0.0}
    values.update(params)
    return ServoBridgeNode(context=context, parameter_overrides=[
        Parameter(k, value=v) for k, v in values.items()])


def test_lockstep_publishes_cycle_0_once_however_late_its_command(context: Any,
                                                                  clock: _Clock) -> None:
    node = _bridge(context)
    stamps: list[int] = []
    node.pub_js.publish = lambda m: stamps.append(  # type: ignore[method-assign]
        m.header.stamp.sec * 10**9 + m.header.stamp.nanosec)
    ex = _Executor(node, stamps, clock)
    try:
        node._run_lockstep(ex, lambda: True)
        # One message per cycle, in order: no re-sent or pre-start sample.
        assert stamps == [k * 1_000_000 for k in range(6)]
        # Commands of cycles 0-4; the state of cycle 5 ends the run (duration_s).
        assert node.commands_received == 5 and node.timeouts == 0
        assert node.startup_wait_s is not None
        assert node.startup_wait_s >= FIRST_COMMAND_DELAY_S
    finally:
        node.destroy_node()


def test_start_up_waits_until_the_matched_subscriptions_stop_changing(context: Any,
                                                                        clock: _Clock) -> None:
    node = _bridge(context, startup_settle_s=0.05)
    ex = _Executor(node, [], clock)
    # The controller's wrench subscription is matched 30 ms after its joint states (3rd
    # poll of 10 ms), within the 50 ms settle time.
    node.pub_ft.get_subscription_count = lambda: 1 if ex.spins >= 3 else 0  # type: ignore
    try:
        node.wait_for_peers(ex)
        # It restarted the settle time at the late match: 5 more polls of 10 ms.
        assert ex.spins == 3 + 5
    finally:
        node.destroy_node()


class _SilentController:
    """``spin_once`` that answers cycle 0 only, then blocks for its whole timeout."""

    def __init__(self, node: Any, clock: _Clock) -> None:
        self.node, self.clock = node, clock
        self.timeouts_s: list[float] = []

    def spin_once(self, timeout_sec: float = 0.0) -> None:
        self.timeouts_s.append(timeout_sec)
        if len(self.timeouts_s) == 1:
            msg = Float64MultiArray()
            msg.data = [float(v) for v in self.node.command]
            self.node._on_command(msg)
            return
        self.clock.now_s += timeout_sec  # nothing arrives: the wait lasts the timeout


def test_lockstep_wait_for_a_command_sees_a_stop_request_promptly(context: Any,
                                                                   clock: _Clock) -> None:
    """SIGTERM while waiting for a command: the bridge stops within STOP_POLL_S of it.

    Not after the remaining ``lockstep_timeout_s`` (10 s here).
    """
    from sim_bridge.servo_bridge_node import STOP_POLL_S

    node = _bridge(context, lockstep_timeout_s=10.0, duration_s=1.0)
    ex = _SilentController(node, clock)
    stop_at_s = 0.2
    try:
        node._run_lockstep(ex, lambda: clock.now_s < stop_at_s)
        assert clock.now_s <= stop_at_s + STOP_POLL_S + 1e-9
        assert max(ex.timeouts_s[1:]) <= STOP_POLL_S
        assert node.timeouts == 0  # stopping is not a lockstep timeout
    finally:
        node.destroy_node()


def test_a_command_after_the_end_is_ignored_without_an_error(context: Any,
                                                             clock: _Clock) -> None:
    """The controller answers the final state too: counted apart, not a rejected command."""
    node = _bridge(context)
    stamps: list[int] = []
    node.pub_js.publish = lambda m: stamps.append(0)  # type: ignore[method-assign]
    errors: list[str] = []
    logger = node.get_logger()
    node.get_logger = lambda: _ErrorSpy(logger, errors)  # type: ignore[method-assign]
    ex = _Executor(node, stamps, clock)
    try:
        node._run_lockstep(ex, lambda: True)
        assert node.finished
        ex.spin_once(0.01)  # the answer to the final state
        assert node.commands_after_end == 1
        assert node.commands_rejected == 0 and errors == []
    finally:
        node.destroy_node()


class _ErrorSpy:
    """A logger that records its error lines and forwards everything."""

    def __init__(self, logger: Any, errors: list[str]) -> None:
        self.logger, self.errors = logger, errors

    def error(self, text: str, **kwargs: Any) -> None:
        self.errors.append(text)

    def __getattr__(self, name: str) -> Any:
        return getattr(self.logger, name)


def test_lockstep_links_deliver_a_sample_published_before_they_matched(context: Any) -> None:
    """The handshake never re-sends, so a link matched late must still get cycle 0 (once)."""
    from geometry_msgs.msg import WrenchStamped
    from rclpy.executors import SingleThreadedExecutor

    from dobhsmic.nodes.disturbance_observer_node import DisturbanceObserverNode
    from dobhsmic.nodes.hsmic_controller_node import HsmicControllerNode

    observer = DisturbanceObserverNode(context=context)
    msg = WrenchStamped()
    msg.wrench.force.z = -30.0
    observer.pub_wrench.publish(msg)          # cycle 0's estimate, before the controller exists
    controller = HsmicControllerNode(context=context, parameter_overrides=[
        Parameter('input_sync', value='exact')])
    ex = SingleThreadedExecutor(context=context)
    ex.add_node(observer)
    ex.add_node(controller)
    try:
        deadline = time.monotonic() + 20.0
        while controller.wrench_input.stamp_ns is None and time.monotonic() < deadline:
            ex.spin_once(timeout_sec=0.05)
        assert controller.wrench_input.stamp_ns == 0
        latest = controller.wrench_input.wrench
        assert latest is not None and latest[2] == -30.0
    finally:
        ex.shutdown()
        controller.destroy_node()
        observer.destroy_node()
class _RealtimePeer:
    """``spin_once`` that waits out its timeout and answers every new joint state."""

    def __init__(self, node: Any, clock: _Clock) -> None:
        self.node, self.clock = node, clock
        self.answered_cycle = -1

    def spin_once(self, timeout_sec: float = 0.0) -> None:
        self.clock.now_s += timeout_sec
        if self.node.cycle != self.answered_cycle:
            self.answered_cycle = self.node.cycle
            msg = Float64MultiArray()
            msg.data = [float(v) for v in self.node.command]
            self.node._on_command(msg)


def _tracked_objects() -> int:
    gc.collect()
    return len(gc.get_objects())


def test_realtime_loop_keeps_no_per_cycle_objects(context: Any, clock: _Clock) -> None:
    """Steady state allocates nothing that survives: the gc-tracked heap stays flat."""
    node = _bridge(context, mode='realtime', duration_s=2.0, profile='')
    counts: dict[int, int] = {}
    step = node.step_once

    def counted_step() -> None:
        if node.cycle in (500, 1999):  # after the warm-up, and at the end
            counts[node.cycle] = _tracked_objects()
        step()

    node.step_once = counted_step  # type: ignore[method-assign]
    try:
        node._run_realtime(_RealtimePeer(node, clock), lambda: True)
        assert node.cycle == 2000 and node.commands_received >= 1999
        # 1 500 cycles: a per-cycle list, dict or message kept would add >= 1 500 objects.
        assert counts[1999] - counts[500] < 50, counts
    finally:
        node.destroy_node()
