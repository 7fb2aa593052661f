"""A robot driver over ROS topics as the procedures' ``JointRobot``.

The protocol is :class:`dobhsmic.core.identification.robot_interface.JointRobot`.

The procedures (sensor-free calibration, identification, iterative compensation) drive a
``JointRobot``: one position command per control cycle, answered by the next joint sample.
:class:`RosJointRobot` is that robot for any ros2_control driver (or the simulated
``servo_bridge``):

* command: ``std_msgs/Float64MultiArray`` on ``command_topic`` (a
  ``forward_command_controller`` such as ``/forward_position_controller/commands``), its
  entries in ``command_joint_names`` order (the controller's ``joints`` list, which need not
  be the model's order);
* joint sample: the next ``sensor_msgs/JointState`` on ``/joint_states`` with a newer stamp,
  the model's joints picked by name (:class:`dobhsmic.core.joint_map.JointStateMap`: any
  order, extra joints such as a gripper's fingers ignored, a missing joint an error);
  ``t_s`` is the header stamp.

:meth:`RosJointRobot.command` publishes and spins the node until that sample arrives
(``timeout_s`` of wall time, then :class:`SampleTimeoutError`): the driver paces the
procedure, in lockstep simulation and in real time alike. Nothing here knows the simulator.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
import time

import numpy as np
from numpy.typing import NDArray
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

from dobhsmic.core.errors import DobhsmicError, InputError
from dobhsmic.core.identification.robot_interface import JointSample
from dobhsmic.core.joint_map import JointStateMap
from dobhsmic.tools.driver_args import DEFAULT_COMMAND_TOPIC, DEFAULT_TIMEOUT_S

Array = NDArray[np.float64]
QOS = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)


class SampleTimeoutError(DobhsmicError):
    """No new joint state arrived in time (driver down, or the command was not accepted)."""


class RosJointRobot:
    """The joint-command robot interface over ROS topics (module docstring)."""

    def __init__(self, node: Node, joint_names: Sequence[str], *, period_s: float,
                 command_topic: str = DEFAULT_COMMAND_TOPIC,
                 command_joint_names: Sequence[str] | None = None,
                 joint_state_topic: str = '/joint_states',
                 timeout_s: float = DEFAULT_TIMEOUT_S) -> None:
        """Subscribe and advertise on ``node``.

        Args:
            node: The node to use (spun by this object while waiting).
            joint_names: The model's joints (the order of every vector).
            period_s: The driver's control period, s.
            command_topic: Where position commands go.
            command_joint_names: Joint order the command controller expects (default: the
                model's).
            joint_state_topic: The driver's joint states.
            timeout_s: Wall time to wait for a joint state, s.
        """
        self.node = node
        self._map = JointStateMap(joint_names)
        order = tuple(command_joint_names) if command_joint_names else self._map.joint_names
        if sorted(order) != sorted(self._map.joint_names):
            raise InputError(f'command_joint_names: expected the model joints '
                             f'{list(self._map.joint_names)} in any order, got {list(order)}')
        self._command_index = [self._map.joint_names.index(n) for n in order]
        self._period_s = float(period_s)
        self._timeout_s = float(timeout_s)
        self._latest: JointSample | None = None
        self._fresh = False
        self._matched = False
        self._pub = node.create_publisher(Float64MultiArray, command_topic, QOS)
        node.create_subscription(JointState, joint_state_topic, self._on_joint_state, QOS)
        self._executor = SingleThreadedExecutor(context=node.context)
        self._executor.add_node(node)
        self.rejected = 0

    @property
    def joint_names(self) -> tuple[str, ...]:
        """The model's joints, the order of every vector."""
        return self._map.joint_names

    @property
    def period_s(self) -> float:
        """The driver's control period, s."""
        return self._period_s

    def _on_joint_state(self, msg: JointState) -> None:
        stamp = msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec
        if self._latest is not None and stamp <= self._latest.t_s:
            return                                   # a resend or an old sample
        try:
            q = self._map.pick(msg.name, msg.position, 'position')
            dq = self._map.pick(msg.name, msg.velocity, 'velocity')
            tau = self._map.pick(msg.name, msg.effort, 'effort')
        except InputError as exc:
            self.rejected += 1
            self.node.get_logger().error(f'dropped joint state: {exc}',
                                         throttle_duration_sec=1.0)
            return
        self._latest = JointSample(stamp, q, dq, tau)
        self._fresh = True

    def spin_until(self, done: Callable[[], bool], timeout_s: float, what: str) -> None:
        """Spin the node (its other subscriptions and clients too) until ``done()``.

        Raises:
            SampleTimeoutError: When ``done()`` is still false after ``timeout_s`` of wall time.
        """
        deadline = time.monotonic() + timeout_s
        while not done():
            left = deadline - time.monotonic()
            if left <= 0.0:
                raise SampleTimeoutError(f'{what}: expected within {timeout_s:g} s, got '
                                         'nothing')
            self._executor.spin_once(timeout_sec=min(left, 0.05))

    def _wait(self, what: str) -> JointSample:
        deadline = time.monotonic() + self._timeout_s
        while not self._fresh:
            left = deadline - time.monotonic()
            if left <= 0.0:
                raise SampleTimeoutError(f'{what}: expected a joint state within '
                                         f'{self._timeout_s:g} s, got none')
            self._executor.spin_once(timeout_sec=min(left, 0.05))
        self._fresh = False
        sample = self._latest
        if sample is None:
            raise SampleTimeoutError(f'{what}: expected a joint state, got none')
        return sample

    def _wait_for_driver(self) -> None:
        """Before the first command: wait until the driver subscribes (discovery)."""
        deadline = time.monotonic() + self._timeout_s
        while not self._pub.get_subscription_count():
            if time.monotonic() > deadline:
                raise SampleTimeoutError(f'command: expected a subscriber on '
                                         f'{self._pub.topic_name} within {self._timeout_s:g} '
                                         's, got none (is the driver running?)')
            self._executor.spin_once(timeout_sec=0.02)
        self._matched = True

    def read(self) -> JointSample:
        """The latest joint sample (waits for the first one)."""
        if self._latest is not None:
            return self._latest
        return self._wait('read')

    def command(self, q_command_rad: Array) -> JointSample:
        """Publish one command and return the next joint sample."""
        q = np.asarray(q_command_rad, dtype=np.float64)
        if q.shape != (self._map.n,) or not np.all(np.isfinite(q)):
            raise InputError(f'q_command_rad: expected {self._map.n} finite numbers, got '
                             f'{q.tolist()}')
        data = [float(q[i]) for i in self._command_index]
        if not self._matched:
            self._wait_for_driver()
        self._fresh = False
        self._pub.publish(Float64MultiArray(data=data))
        return self._wait('command')

    def close(self) -> None:
        """Detach from the node's executor."""
        self._executor.remove_node(self.node)
        self._executor.shutdown()
