"""The driver options the ROS-side procedures share (calibrate, compensate, identify).

``--period``, ``--command-topic``, ``--command-joints`` and ``--timeout`` say how to talk to
the arm's driver (:class:`dobhsmic.tools.ros_joint_robot.RosJointRobot`); ``--workspace`` is
the box the tool must stay in (:class:`dobhsmic.core.identification.limits.WorkspaceBox`).
Nothing here imports rclpy: a tool's ``--help`` stays fast.
"""

from __future__ import annotations

import argparse
from collections.abc import Sequence
from typing import Any

DEFAULT_PERIOD_S = 0.001
"""The driver's control period by default, s."""
DEFAULT_COMMAND_TOPIC = '/forward_position_controller/commands'
DEFAULT_TIMEOUT_S = 2.0
"""How long a procedure waits for the driver's next message by default, s."""


def add_model_arguments(p: argparse.ArgumentParser | Any) -> None:
    """Add ``--arm``, ``--model-file`` and ``--description-timeout`` (the robot model)."""
    p.add_argument('--arm', default='', help='arm YAML name or file (config/arms/NAME.yaml)')
    p.add_argument('--model-file', default='', help='URDF file (default: robot_description '
                   'or the arm YAML)')
    p.add_argument('--description-timeout', type=float, default=3.0,
                   help='wait for /robot_description, s (0: do not)')


def add_driver_arguments(p: argparse.ArgumentParser | Any,
                         timeout_help: str = 'joint-state timeout, s') -> None:
    """Add ``--period``, ``--command-topic``, ``--command-joints`` and ``--timeout``."""
    p.add_argument('--period', type=float, default=DEFAULT_PERIOD_S,
                   help='driver control period, s')
    p.add_argument('--command-topic', default=DEFAULT_COMMAND_TOPIC)
    p.add_argument('--command-joints', nargs='*', default=None,
                   help="the command controller's joint order (default: the model's)")
    p.add_argument('--timeout', type=float, default=DEFAULT_TIMEOUT_S, help=timeout_help)


def add_workspace_argument(p: argparse.ArgumentParser | Any, default_help: str = '') -> None:
    """Add ``--workspace XMIN YMIN ZMIN XMAX YMAX ZMAX`` (base frame, m)."""
    p.add_argument('--workspace', type=float, nargs=6, default=None,
                   metavar=('XMIN', 'YMIN', 'ZMIN', 'XMAX', 'YMAX', 'ZMAX'),
                   help='box the tool frame must stay in (base frame), m' + default_help)


def given_workspace_box(workspace: Sequence[float] | None, tool_frame: str) -> Any:
    """The ``--workspace`` values as a WorkspaceBox checking ``tool_frame``; None if unset."""
    if not workspace:
        return None
    from dobhsmic.core.identification.limits import WorkspaceBox

    lower, upper = workspace[:3], workspace[3:]
    return WorkspaceBox((lower[0], lower[1], lower[2]), (upper[0], upper[1], upper[2]),
                        (tool_frame,))


def driver_robot(node: Any, joint_names: Sequence[str], args: argparse.Namespace) -> Any:
    """The arm behind the driver options of ``args`` (a RosJointRobot on ``node``)."""
    from dobhsmic.tools.ros_joint_robot import RosJointRobot

    return RosJointRobot(node, joint_names, period_s=args.period,
                         command_topic=args.command_topic,
                         command_joint_names=args.command_joints, timeout_s=args.timeout)
