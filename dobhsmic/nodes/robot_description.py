"""The robot model a node uses, taken the ROS way (robot_state_publisher's conventions).

Sources, first that gives a URDF wins:

1. the node's ``robot_description`` parameter (URDF text, as ``ros2 launch`` passes
   ``xacro`` output to robot_state_publisher);
2. the ``/robot_description`` topic (``std_msgs/String``, transient-local durability, which
   robot_state_publisher publishes once and keeps for late joiners), waited for up to
   ``timeout_s``;
3. ``model_file`` (a path or ``package://`` URI), the offline default.

The arm YAML (``arm`` parameter, :class:`dobhsmic.core.arm_config.ArmConfig`) adds what a
URDF lacks (drive data, tool mount, joints, frames); with an arm YAML and no other source its
``model.urdf`` is used.
"""

from __future__ import annotations

import time

from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import String

from dobhsmic.core.arm_config import ArmConfig
from dobhsmic.core.errors import ConfigError
from dobhsmic.core.robot_model import RobotModel, build_robot_model

TOPIC = '/robot_description'
LATCHED_QOS = QoSProfile(depth=1, history=HistoryPolicy.KEEP_LAST,
                         reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)
"""robot_state_publisher's QoS for ``/robot_description``."""


def wait_for_topic_description(node: Node, timeout_s: float, topic: str = TOPIC) -> str | None:
    """Wait up to ``timeout_s`` for the latched URDF on ``topic``; ``None`` if none came.

    A helper node in ``node``'s context is spun, never ``node`` itself: this works before
    ``node`` has an executor and inside one of its callbacks (a lifecycle configure).

    Args:
        node: The node that needs the URDF (its context, name and namespace are used).
        timeout_s: How long to wait, s.
        topic: The latched topic (robot_state_publisher's ``/robot_description``).
    """
    received: list[str] = []

    def on_description(msg: String) -> None:
        received.append(msg.data)

    helper = Node(f'{node.get_name()}_description_wait', context=node.context,
                  namespace=node.get_namespace(), start_parameter_services=False,
                  enable_rosout=False)
    helper.create_subscription(String, topic, on_description, LATCHED_QOS)
    executor = SingleThreadedExecutor(context=node.context)
    executor.add_node(helper)
    deadline = time.monotonic() + timeout_s
    try:
        while not received and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=min(0.05, max(deadline - time.monotonic(), 0.0)))
    finally:
        executor.shutdown()
        helper.destroy_node()
    return received[-1] if received else None


def parameter_or_topic_description(node: Node, parameter_text: str,
                                   timeout_s: float) -> tuple[str, str]:
    """The URDF of sources 1 and 2 (module docstring) and where it came from.

    Args:
        node: The node (its logger warns when the topic gave nothing).
        parameter_text: Value of the ``robot_description`` parameter (``''``: none).
        timeout_s: How long to wait for ``/robot_description``, s (0: do not wait).

    Returns:
        ``(text, source)``; ``('', '')`` when neither gave a URDF (the caller falls back to
        its model file or arm YAML).
    """
    if parameter_text:
        return parameter_text, 'parameter robot_description'
    if timeout_s > 0.0:
        text = wait_for_topic_description(node, timeout_s)
        if text:
            return text, f'topic {TOPIC}'
        node.get_logger().warning(f'no {TOPIC} within {timeout_s:g} s: using the model file')
    return '', ''


def resolve_description(node: Node, *, parameter_text: str, model_file: str, arm: str,
                        topic_timeout_s: float) -> tuple[str, str]:
    """The URDF text and where it came from (``'parameter'``, ``'topic'``, a file).

    Args:
        node: The node (spun while waiting for the topic).
        parameter_text: Value of the ``robot_description`` parameter (``''``: none).
        model_file: Value of ``model_file`` (``''``: none).
        arm: Value of ``arm`` (``''``: none); its ``model.urdf`` is the last resort.
        topic_timeout_s: How long to wait for ``/robot_description`` (0: do not wait).

    Raises:
        ConfigError: When no source gives a URDF.
    """
    if parameter_text.strip():
        return parameter_text, 'parameter robot_description'
    if topic_timeout_s > 0.0:
        text = wait_for_topic_description(node, topic_timeout_s)
        if text:
            return text, f'topic {TOPIC}'
    if model_file:
        return model_file, model_file
    if arm:
        config = ArmConfig.load(arm)
        if config.urdf:
            return config.urdf, config.urdf
    raise ConfigError('robot model: expected a robot_description parameter, a latched '
                      f'{TOPIC} (waited {topic_timeout_s:.1f} s), model_file or an arm YAML '
                      'with model.urdf, got none')


def load_node_model(node: Node, *, parameter_text: str, model_file: str, arm: str,
                    topic_timeout_s: float, tool_frame: str = '',
                    joint_names: list[str] | None = None) -> tuple[RobotModel, str]:
    """Build the node's :class:`RobotModel` (module docstring) and say where it came from.

    Args:
        node: The node.
        parameter_text: ``robot_description`` parameter.
        model_file: ``model_file`` parameter.
        arm: ``arm`` parameter (arm YAML name or path, ``''`` for none).
        topic_timeout_s: Wait for ``/robot_description``.
        tool_frame: Overrides the arm's tool frame (``''``: keep).
        joint_names: Overrides the arm's joints (``None`` or empty: keep).

    Raises:
        ConfigError, ModelError: No source, or a URDF that does not fit.
    """
    text, source = resolve_description(node, parameter_text=parameter_text,
                                       model_file=model_file, arm=arm,
                                       topic_timeout_s=topic_timeout_s)
    config = ArmConfig.load(arm) if arm else None
    model = build_robot_model(text, config, joint_names=joint_names or None,
                              tool_frame=tool_frame or None)
    return model, source
