"""The entry point shape of the ROS-side tools: one node, one job, exit codes.

``calibrate``, ``compensate``, ``identify`` and ``send_path`` each run one job on a plain
node: exit 0 when it is done, 2 when it was refused or stopped by a check (the reason is
logged, or printed on stderr), 130 on Ctrl-C; the node and the context are always released.
"""
from __future__ import annotations

from collections.abc import Callable
import sys
from typing import Any

from dobhsmic.core.errors import DobhsmicError

REFUSED_EXIT = 2
"""Exit code of a job refused or stopped by one of its checks."""
INTERRUPTED_EXIT = 130
"""Exit code after Ctrl-C (128 + SIGINT)."""


def run_on_node(node_name: str, job: Callable[[Any], int], failure: str, *,
                use_sim_time: bool | None = None, to_stderr: bool = False) -> int:
    """Create ``node_name``, run ``job(node)``, release everything; the exit code.

    Args:
        node_name: Name of the tool's node.
        job: The work; returns the exit code when it finishes.
        failure: Start of the line that reports a :class:`DobhsmicError`
            (``'<failure>: <reason>'``).
        use_sim_time: Set the node's ``use_sim_time`` parameter (None: leave the default).
        to_stderr: Print the failure on stderr instead of logging it as an error.

    Returns:
        ``job``'s code, :data:`REFUSED_EXIT` or :data:`INTERRUPTED_EXIT`.
    """
    import rclpy
    from rclpy.node import Node
    from rclpy.parameter import Parameter

    rclpy.init()
    overrides = ([] if use_sim_time is None
                 else [Parameter('use_sim_time', value=bool(use_sim_time))])
    node = Node(node_name, parameter_overrides=overrides)
    try:
        return job(node)
    except DobhsmicError as exc:
        if to_stderr:
            print(f'{failure}: {exc}', file=sys.stderr)
        else:
            node.get_logger().error(f'{failure}: {exc}')
        return REFUSED_EXIT
    except KeyboardInterrupt:
        return INTERRUPTED_EXIT
    finally:
        node.destroy_node()
        if rclpy.ok():
            rclpy.shutdown()
