"""``python -m dobhsmic.tools.send_path``: send a path file to a running ``hsmic_controller``.

::

    python -m dobhsmic.tools.send_path planned_path.npz --start-in 1.0
    python -m dobhsmic.tools.send_path path.npz --start-at 0.0 --gate   # simulation harness

The file (:mod:`dobhsmic.core.path_file`: timed poses, or waypoints at a speed as the
simulation's planning run writes them) is sampled every ``--step`` seconds into a
``nav_msgs/Path`` in ``--frame`` and published on ``<controller>/path`` (transient local:
a controller started later still gets it). Stamps are in the joint-state clock:
``--start-at T`` stamps the first pose ``T`` (seconds), otherwise it is ``--start-in`` after
the newest ``/joint_states`` stamp. The tool then waits for the controller's verdict on
``<controller>/path_state`` and prints it: exit code 0 when the path was accepted (or
queued), 2 when it was rejected, 1 on a timeout.

``--gate`` (lockstep simulation): once the controller reports the path queued, subscribe
``/joint_states`` and stay until interrupted, printing each verdict. The lockstep bridge
waits for a given number of ``/joint_states`` subscribers (``min_subscribers``), so counting
this tool among them starts the simulation only once the path is waiting in the
controller: it is checked and started in the first control cycle, deterministically.
"""

from __future__ import annotations

import argparse
from collections.abc import Sequence
import sys
import time
from typing import Any

import numpy as np

from dobhsmic.core.path_file import DEFAULT_BLEND_S, load_path_file, timed_samples
from dobhsmic.tools.node_main import run_on_node

VERDICT_PREFIXES = ('path queued', 'path accepted', 'path rejected')


def build_parser() -> argparse.ArgumentParser:
    """The command line."""
    p = argparse.ArgumentParser(prog='python -m dobhsmic.tools.send_path',
                                description=__doc__.split('\n\n')[0])
    p.add_argument('path', help='path file (.npz: t_s + poses, or waypoints + speed_m_s)')
    p.add_argument('--controller', default='/hsmic_controller',
                   help='controller node name (default /hsmic_controller)')
    p.add_argument('--frame', default='base_link', help='frame_id of the path (base frame)')
    start = p.add_mutually_exclusive_group()
    start.add_argument('--start-at', type=float, default=None, metavar='S',
                       help='stamp of the first pose, s (joint-state clock)')
    start.add_argument('--start-in', type=float, default=1.0, metavar='S',
                       help='first pose this long after the newest /joint_states stamp '
                       '(default 1.0 s)')
    p.add_argument('--step', type=float, default=0.01, help='sampling step of the file, s')
    p.add_argument('--blend', type=float, default=DEFAULT_BLEND_S,
                   help='start/stop blend of a waypoint file, s')
    p.add_argument('--timeout', type=float, default=30.0, help='wait for a verdict, s')
    p.add_argument('--gate', action='store_true',
                   help='subscribe /joint_states once the path is queued and stay')
    p.add_argument('--use-sim-time', action='store_true', help='run on /clock')
    return p


def path_message(args: argparse.Namespace, first_stamp_s: float) -> Any:
    """The ``nav_msgs/Path`` of the file, its first pose stamped ``first_stamp_s``."""
    from dobhsmic.nodes.path_messages import path_to_msg

    t_s, poses = timed_samples(load_path_file(args.path, args.blend), args.step)
    stamps = [int(round((first_stamp_s + float(t)) * 1e9)) for t in t_s]
    return path_to_msg(args.frame, stamps, list(np.asarray(poses)))


class Sender:
    """Publishes one path and collects the controller's verdicts."""

    def __init__(self, node: Any, controller: str) -> None:
        from nav_msgs.msg import Path
        from std_msgs.msg import String

        from dobhsmic.nodes.path_input import LATCHED_QOS

        self.node = node
        self.verdicts: list[str] = []
        self.published = False
        self.newest_js_ns: int | None = None
        self.pub = node.create_publisher(Path, f'{controller}/path', LATCHED_QOS)
        node.create_subscription(String, f'{controller}/path_state', self._on_state,
                                 LATCHED_QOS)

    def _on_state(self, msg: Any) -> None:
        if self.published and str(msg.data).startswith(VERDICT_PREFIXES):
            self.verdicts.append(str(msg.data))
            print(msg.data, flush=True)

    def _on_joint_state(self, msg: Any) -> None:
        self.newest_js_ns = msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec

    def watch_joint_states(self) -> None:
        """Subscribe ``/joint_states`` (newest only, best effort)."""
        from rclpy.qos import QoSProfile, ReliabilityPolicy
        from sensor_msgs.msg import JointState

        self.node.create_subscription(JointState, '/joint_states', self._on_joint_state,
                                      QoSProfile(depth=1,
                                                 reliability=ReliabilityPolicy.BEST_EFFORT))

    def publish(self, msg: Any) -> None:
        """Publish the path (verdicts from now on are this path's)."""
        self.published = True
        self.pub.publish(msg)


def _spin_until(node: Any, cond: Any, timeout_s: float) -> bool:
    import rclpy

    deadline = time.monotonic() + timeout_s
    while not cond() and time.monotonic() < deadline:
        rclpy.spin_once(node, timeout_sec=0.05)
    return bool(cond())


def send(args: argparse.Namespace, node: Any) -> int:
    """Send the path, wait for the verdict (module docstring); the exit code."""
    sender = Sender(node, args.controller.rstrip('/'))
    if args.start_at is None:
        sender.watch_joint_states()
        if not _spin_until(node, lambda: sender.newest_js_ns is not None, args.timeout):
            print('no /joint_states within the timeout: cannot stamp the path',
                  file=sys.stderr)
            return 1
        first = (sender.newest_js_ns or 0) * 1e-9 + args.start_in
    else:
        first = args.start_at
    sender.publish(path_message(args, first))
    if not _spin_until(node, lambda: bool(sender.verdicts), args.timeout):
        print(f'no verdict on {args.controller}/path_state within {args.timeout:g} s',
              file=sys.stderr)
        return 1
    if args.gate:
        if sender.verdicts[-1].startswith('path queued'):
            sender.watch_joint_states()
        _spin_until(node, lambda: False, float('inf'))
    return 2 if sender.verdicts[-1].startswith('path rejected') else 0


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point (module docstring)."""
    args = build_parser().parse_args(argv)
    return run_on_node('dobhsmic_send_path', lambda node: send(args, node), 'path not sent',
                       use_sim_time=bool(args.use_sim_time), to_stderr=True)


if __name__ == '__main__':
    sys.exit(main())
