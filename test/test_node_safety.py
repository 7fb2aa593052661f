"""Safety of the nodes: bad inputs dropped and counted, stale inputs hold, force back-off.

The controller and observer run in this process; a test node publishes over DDS (one
executor for all), or callbacks are fed directly where timing must be controlled.
"""

from __future__ import annotations

from collections.abc import Iterator
import time
from typing import Any

import numpy as np
import pytest

rclpy = pytest.importorskip('rclpy')
from geometry_msgs.msg import WrenchStamped  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402
from rclpy.qos import QoSProfile, ReliabilityPolicy  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402
from std_msgs.msg import Float64MultiArray  # noqa: E402
from std_srvs.srv import Trigger  # noqa: E402

Q_TEST = np.array([0.0, 0.3, 0.5, 0.0, 0.8, 0.0])
NAMES = [f'joint_{i}' for i in range(1, 7)]
QOS = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)


@pytest.fixture
def controller(context: Any) -> Iterator[Any]:
    from dobhsmic.nodes.hsmic_controller_node import HsmicControllerNode

    node = HsmicControllerNode(context=context, parameter_overrides=[
        Parameter('startup.engage_delay_s', value=0.0),
        Parameter('startup.ramp_s', value=0.0),
        Parameter('trajectory.length_m', value=0.0)])
    yield node
    node.destroy_node()


def joint_state(stamp_ns: int, q: np.ndarray = Q_TEST, names: list[str] | None = None,
                ) -> JointState:
    msg = JointState()
    msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(int(stamp_ns), 10**9)
    msg.name = list(NAMES if names is None else names)
    msg.position = [float(v) for v in q]
    msg.velocity = [0.0] * len(q)
    msg.effort = [0.0] * len(q)
    return msg


def wrench(stamp_ns: int, fz: float = -30.0) -> WrenchStamped:
    msg = WrenchStamped()
    msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(int(stamp_ns), 10**9)
    msg.header.frame_id = 'tool0'
    msg.wrench.force.z = fz
    return msg


def spin_until(ex: Any, cond: Any, timeout_s: float = 5.0) -> bool:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        ex.spin_once(timeout_sec=0.01)
        if cond():
            return True
    return cond()


def test_bad_joint_states_from_a_publisher_are_dropped(context: Any, controller: Any) -> None:
    from rclpy.executors import SingleThreadedExecutor

    test = rclpy.create_node('safety_test_pub', context=context)
    ex = SingleThreadedExecutor(context=context)
    ex.add_node(controller)
    ex.add_node(test)
    commands: list[list[float]] = []
    test.create_subscription(Float64MultiArray, '/forward_position_controller/commands',
                             lambda m: commands.append(list(m.data)), QOS)
    pub_js = test.create_publisher(JointState, '/joint_states', QOS)
    pub_w = test.create_publisher(WrenchStamped, '/disturbance_observer/wrench', QOS)
    try:
        assert spin_until(ex, lambda: pub_js.get_subscription_count() >= 1
                          and pub_w.get_subscription_count() >= 1
                          and controller.pub_cmd.get_subscription_count() >= 1)
        now = controller.get_clock().now().nanoseconds
        for k in range(3):  # valid inputs first: three commands
            pub_w.publish(wrench(now + k * 10**6))
            stamp = now + k * 10**6
            spin_until(ex, lambda s=stamp: controller.wrench_input.stamp_ns == s, 2.0)
            pub_js.publish(joint_state(now + k * 10**6))
        assert spin_until(ex, lambda: len(commands) >= 3)
        good = list(commands)
        t_bad = now + 2 * 10**6
        bad = [
            joint_state(t_bad + 10**6, Q_TEST[:5], NAMES),                    # wrong count
            joint_state(t_bad + 10**6, Q_TEST, NAMES[:5] + ['elbow']),         # joint_6 missing
            joint_state(t_bad + 10**6, Q_TEST[:5], NAMES[:5]),                # joint_6 missing
            joint_state(t_bad + 10**6, np.where(np.arange(6) == 1, np.nan, Q_TEST)),  # NaN
            joint_state(t_bad + 10**6, np.where(np.arange(6) == 2, np.inf, Q_TEST)),  # Inf
            joint_state(now),                                                 # out of order
        ]
        dup_names = joint_state(t_bad + 10**6)
        dup_names.name = NAMES[:5] + ['joint_1']                             # duplicate name
        bad.append(dup_names)
        counts = controller.filter.rejected.counts
        for i, msg in enumerate(bad):  # one at a time: real-time input queues are depth 1
            pub_js.publish(msg)
            assert spin_until(ex, lambda n=i + 1: controller.filter.rejected.total >= n)
        spin_until(ex, lambda: False, 0.2)
        assert counts['wrong_count'] == 1
        assert counts['missing_joint'] == 2
        assert counts['wrong_names'] == 1                                   # duplicate name
        assert counts['non_finite'] == 2
        assert counts['out_of_order'] == 1
        assert commands == good  # nothing was published for the bad messages
        assert all(len(c) == 6 and np.all(np.isfinite(c)) for c in commands)
        # Joint order comes from the names, not the message order.
        rev = joint_state(t_bad + 2 * 10**6, Q_TEST[::-1], NAMES[::-1])
        sample = controller.filter.accept(rev)
        assert sample is not None
        np.testing.assert_array_equal(sample.q_rad, Q_TEST)
        # Extra joints (a gripper's fingers) are ignored, any order.
        extra = joint_state(t_bad + 3 * 10**6, np.concatenate([[0.04], Q_TEST[::-1], [0.04]]),
                            ['finger_1'] + NAMES[::-1] + ['finger_2'])
        extra.velocity[0] = float('nan')                  # an extra joint's value is not read
        sample = controller.filter.accept(extra)
        assert sample is not None
        np.testing.assert_array_equal(sample.q_rad, Q_TEST)
    finally:
        ex.shutdown()
        test.destroy_node()


def test_nonfinite_wrench_is_dropped(controller: Any) -> None:
    sent: list[list[float]] = []
    controller.pub_cmd.publish = lambda m: sent.append(list(m.data))
    now = controller.get_clock().now().nanoseconds
    controller._on_wrench(wrench(now))
    controller._on_joint_state(joint_state(now))
    bad = wrench(now + 10**6, float('nan'))
    controller._on_wrench(bad)
    assert controller.wrench_input.rejected == 1
    assert controller.wrench_input.stamp_ns == now  # the NaN sample did not replace the last one
    assert all(np.all(np.isfinite(c)) for c in sent)


class VirtualClock:
    """Replaces the node clock (and the filter's arrival clock): time advances by hand."""

    def __init__(self, node: Any, start_ns: int = 10**9) -> None:
        self.ns = start_ns
        node.get_clock = lambda: self
        node.filter._clock = lambda: self.ns * 1e-9
        node.wrench_input._clock = lambda: self.ns * 1e-9

    def now(self) -> Any:
        return self

    @property
    def nanoseconds(self) -> int:
        return self.ns

    def tick(self, ms: float = 1.0) -> int:
        self.ns += int(ms * 1e6)
        return self.ns


def record(controller: Any) -> tuple[list[list[float]], list[np.ndarray]]:
    states: list[list[float]] = []
    sent: list[np.ndarray] = []
    controller.pub_state.publish = lambda m: states.append(list(m.data))
    # ~/state is built only for a matched subscriber: pretend one.
    controller.pub_state.get_subscription_count = lambda: 1
    controller.pub_cmd.publish = lambda m: sent.append(np.array(m.data))
    return states, sent


def test_stale_wrench_holds_after_max_input_age(controller: Any) -> None:
    """The wrench stream stops while joint states keep coming: hold after max_input_age_s.

    Once the last wrench is older than 20 ms the last command is re-sent unchanged.
    """
    states, sent = record(controller)
    clock = VirtualClock(controller)
    for k in range(250):
        stamp = clock.tick()
        if k < 100:
            controller._on_wrench(wrench(stamp, -30.0 - 0.01 * k))
        controller._on_joint_state(joint_state(stamp))
    hold_code = 4.0
    phases = [s[13] for s in states]
    first_hold = phases.index(hold_code)
    assert first_hold == 100 + 20  # the wrench of cycle 99 is 21 ms old at cycle 120
    assert set(phases[first_hold:]) == {hold_code}
    from dobhsmic.core.supervisor import REASON_CODES
    assert {s[14] for s in states[first_hold:]} == {REASON_CODES['wrench_stale']}
    for cmd in sent[first_hold:]:  # the last command, unchanged (never extrapolated)
        np.testing.assert_array_equal(cmd, sent[first_hold])
    assert {s[15] for s in states[first_hold:]} == {states[first_hold][15]}  # tau stops


def test_force_above_limit_backs_off_until_reset(controller: Any) -> None:
    states, sent = record(controller)
    clock = VirtualClock(controller)

    def cycle(fz: float) -> None:
        stamp = clock.tick()
        controller._on_wrench(wrench(stamp, fz))
        controller._on_joint_state(joint_state(stamp))

    cycle(-30.0)
    assert states[-1][13] == 2.0  # active
    cycle(-400.0)  # above safety.force_limit_n = 150 N
    assert states[-1][13] == 3.0  # backoff
    for _ in range(2, 6):
        cycle(-30.0)  # back to normal: still latched
        assert states[-1][13] == 3.0
    # Backing off moves the tool away along -Z of tool0 (up, away from the workpiece).
    dyn = controller.dynamics
    z_before = dyn.frame_pose(sent[0])[2, 3]
    z_after = dyn.frame_pose(sent[-1])[2, 3]
    assert z_after > z_before
    response = controller._on_reset(Trigger.Request(), Trigger.Response())
    assert response.success and 'back-off latch cleared' in response.message
    # The estimate jumped back from -400 N 4 ms ago: the loop holds until it has been quiet
    # for jump_settle_s = 0.2 s (code 4), then it re-engages from the measured pose and runs
    # (2; no ramp phase: the re-engage replays the configured start-up ramp, 0 s here).
    for _ in range(300):
        cycle(-30.0)
    phases = [s[13] for s in states[6:]]
    assert list(dict.fromkeys(phases)) == [4.0, 2.0]
    assert phases.index(2.0) == 200 - 4  # 0.2 s after the jump back (cycle 2 = states[6] - 4)
    from dobhsmic.core.supervisor import REASON_CODES
    assert {s[14] for s in states[6:] if s[13] == 4.0} == {REASON_CODES['estimate_jump']}


def test_observer_drops_bad_and_duplicate_states(context: Any) -> None:
    from dobhsmic.nodes.disturbance_observer_node import DisturbanceObserverNode

    node = DisturbanceObserverNode(context=context)
    published: list[float] = []

    def record(msg: Any) -> None:
        published.append(msg.header.stamp.nanosec)

    node.pub_wrench.publish = record  # type: ignore[method-assign]
    try:
        node._on_joint_state(joint_state(5 * 10**6))
        node._on_joint_state(joint_state(6 * 10**6))
        node._on_joint_state(joint_state(6 * 10**6))  # the same stamp again: dropped
        node._on_joint_state(joint_state(4 * 10**6))  # out of order: dropped
        node._on_joint_state(joint_state(7 * 10**6, np.full(6, np.nan)))
        assert published == [5 * 10**6, 6 * 10**6]  # one estimate per accepted state
        assert node.observer.samples == 2
        assert node.filter.rejected.counts['duplicate'] == 1
        assert node.filter.rejected.counts['out_of_order'] == 1
        assert node.filter.rejected.counts['non_finite'] == 1
    finally:
        node.destroy_node()
