"""A bare 3-process rclpy ring with no compute: the baseline of the ROS lockstep loop.

The same topology, topics, message types, QoS and executors as ``servo_bridge`` ->
``disturbance_observer`` -> ``hsmic_controller`` -> ``servo_bridge`` in lockstep, with the
work of each node removed:

* ``bridge``: publishes ``/clock`` and ``/joint_states`` (6 positions, velocities, efforts),
  waits for the command, repeats; start-up like the bridge (wait for two subscribers and a
  command publisher, settle, resend the first state until the first command);
* ``observer``: on ``/joint_states`` publishes ``/disturbance_observer/wrench`` (same stamp);
* ``controller``: on ``/joint_states`` and the wrench of the same stamp publishes
  ``/forward_position_controller/commands``.

Run one role per process: ``python -m benchmarks.ring ROLE [--cycles N]``. The bridge prints
one line ``ring: CYCLES cycles in WALL s, sim/wall RATIO, latency median MED ms, p99 P99 ms``
(the wall time after the start-up handshake, at a nominal 1 ms per cycle).
"""

from __future__ import annotations

import argparse
import sys
import time
from typing import Any

import numpy as np

ROLES = ('bridge', 'observer', 'controller')
JS_TOPIC = '/joint_states'
WRENCH_TOPIC = '/disturbance_observer/wrench'
COMMAND_TOPIC = '/forward_position_controller/commands'
LINE_PREFIX = 'ring: '


def _qos() -> Any:
    from rclpy.qos import QoSProfile, ReliabilityPolicy

    return QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)


def _executor() -> Any:
    from dobhsmic.nodes.process import make_executor

    return make_executor('events')


def _stamp_ns(stamp: Any) -> int:
    return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)


def run_observer(node: Any) -> None:
    """Relay every joint state as a wrench of the same stamp."""
    from geometry_msgs.msg import WrenchStamped
    from sensor_msgs.msg import JointState

    pub = node.create_publisher(WrenchStamped, WRENCH_TOPIC, _qos())
    out = WrenchStamped()

    def on_js(msg: JointState) -> None:
        out.header.stamp = msg.header.stamp
        e = msg.effort
        w = out.wrench
        w.force.x, w.force.y, w.force.z = e[0], e[1], e[2]
        w.torque.x, w.torque.y, w.torque.z = e[3], e[4], e[5]
        pub.publish(out)

    node.create_subscription(JointState, JS_TOPIC, on_js, _qos())


def run_controller(node: Any) -> None:
    """Publish a command when the joint state and the wrench of one stamp are both in."""
    from geometry_msgs.msg import WrenchStamped
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Float64MultiArray

    pub = node.create_publisher(Float64MultiArray, COMMAND_TOPIC, _qos())
    cmd = Float64MultiArray()
    state: dict[str, Any] = {'js': None, 'wrench_ns': None}

    def try_send() -> None:
        js = state['js']
        if js is not None and state['wrench_ns'] == _stamp_ns(js.header.stamp):
            state['js'] = None
            cmd.data = list(js.position)
            pub.publish(cmd)

    def on_js(msg: JointState) -> None:
        state['js'] = msg
        try_send()

    def on_wrench(msg: WrenchStamped) -> None:
        state['wrench_ns'] = _stamp_ns(msg.header.stamp)
        try_send()

    node.create_subscription(JointState, JS_TOPIC, on_js, _qos())
    node.create_subscription(WrenchStamped, WRENCH_TOPIC, on_wrench, _qos())


def run_bridge(node: Any, ex: Any, cycles: int, timeout_s: float = 60.0) -> str:
    """The lockstep loop without a simulator; returns the ``ring:`` line."""
    import rclpy
    from rosgraph_msgs.msg import Clock
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Float64MultiArray

    pub_clock = node.create_publisher(Clock, '/clock', _qos())
    pub_js = node.create_publisher(JointState, JS_TOPIC, _qos())
    got = {'n': 0}

    def on_cmd(msg: Float64MultiArray) -> None:
        got['n'] += 1

    sub = node.create_subscription(Float64MultiArray, COMMAND_TOPIC, on_cmd, _qos())
    js = JointState()
    js.name = [f'joint_{i}' for i in range(1, 7)]
    clock = Clock()
    values = [0.1, 0.2, 0.3, 0.4, 0.5, 0.6]

    def publish(k: int) -> None:
        sec, nsec = divmod(k * 1_000_000, 1_000_000_000)
        clock.clock.sec, clock.clock.nanosec = sec, nsec
        pub_clock.publish(clock)
        js.header.stamp.sec, js.header.stamp.nanosec = sec, nsec
        js.position = values
        js.velocity = values
        js.effort = values
        pub_js.publish(js)

    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline and (pub_js.get_subscription_count() < 2
                                           or sub.get_publisher_count() < 1):
        ex.spin_once(timeout_sec=0.02)
    settle = time.monotonic() + 0.3
    while time.monotonic() < settle:
        ex.spin_once(timeout_sec=0.01)
    publish(0)
    resend = time.monotonic() + 0.5
    while rclpy.ok() and got['n'] == 0 and time.monotonic() < deadline:
        ex.spin_once(timeout_sec=0.01)
        if time.monotonic() > resend:
            resend = time.monotonic() + 0.5
            publish(0)
    latencies = np.empty(cycles)
    t_loop = time.perf_counter()
    for k in range(1, cycles + 1):
        seen = got['n']
        publish(k)
        t0 = time.perf_counter()
        while got['n'] == seen and rclpy.ok():
            ex.spin_once(timeout_sec=1.0)
        latencies[k - 1] = time.perf_counter() - t0
    wall = time.perf_counter() - t_loop
    lat = latencies * 1e3
    return (f'{LINE_PREFIX}{cycles} cycles in {wall:.3f} s, sim/wall {cycles * 1e-3 / wall:.3f}'
            f', latency median {float(np.median(lat)):.3f} ms, p99 '
            f'{float(np.percentile(lat, 99)):.3f} ms')


def main(argv: list[str] | None = None) -> int:
    """Run one role of the ring until the bridge is done (or SIGTERM)."""
    parser = argparse.ArgumentParser(description=(__doc__ or '').splitlines()[0])
    parser.add_argument('role', choices=ROLES)
    parser.add_argument('--cycles', type=int, default=3000)
    args = parser.parse_args(argv)
    import rclpy
    from rclpy.executors import ExternalShutdownException

    rclpy.init()
    node = rclpy.create_node(f'ring_{args.role}')
    ex = _executor()
    ex.add_node(node)
    try:
        if args.role == 'bridge':
            print(run_bridge(node, ex, args.cycles), flush=True)
            linger = time.monotonic() + 0.3
            while time.monotonic() < linger:
                ex.spin_once(timeout_sec=0.05)
        else:
            (run_observer if args.role == 'observer' else run_controller)(node)
            while rclpy.ok():
                ex.spin_once(timeout_sec=0.1)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        ex.shutdown()
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == '__main__':
    sys.exit(main())
