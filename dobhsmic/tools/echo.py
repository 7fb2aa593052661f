"""``dobhsmic echo TOPIC [--once] [--count N]``: print messages like ``ros2 topic echo``.

The message type is discovered from the ROS graph. Each message is printed as YAML-like
text (nested fields indented by two spaces, sequences as ``- item`` lines) followed by a
``---`` line, as ``ros2 topic echo`` does.
"""

from __future__ import annotations

import argparse
import sys
from typing import Any, TextIO

import numpy as np


def _scalar(value: Any) -> str:
    if isinstance(value, bool):
        return 'true' if value else 'false'
    if isinstance(value, (float, np.floating)):
        return repr(float(value))
    if isinstance(value, str):
        if value == '' or value.strip() != value or any(c in value for c in ':#{}[],&*?|'):
            return "'" + value.replace("'", "''") + "'"
        return value
    if isinstance(value, (bytes, bytearray)):
        return repr(bytes(value))
    return str(value)


def _is_message(value: Any) -> bool:
    return hasattr(value, 'get_fields_and_field_types')


def message_to_yaml(msg: Any, indent: int = 0) -> str:
    """Return a message as ``ros2 topic echo``-style YAML text.

    Args:
        msg: A ROS message instance.
        indent: Indentation in spaces of the top level.

    Returns:
        The text, one field per line, ending with a newline.
    """
    lines: list[str] = []
    _emit(msg, indent, lines)
    return '\n'.join(lines) + '\n'


def _emit(msg: Any, indent: int, lines: list[str]) -> None:
    pad = ' ' * indent
    for name in msg.get_fields_and_field_types():
        value = getattr(msg, name)
        if _is_message(value):
            lines.append(f'{pad}{name}:')
            _emit(value, indent + 2, lines)
        elif isinstance(value, (list, tuple, np.ndarray)) or (
                hasattr(value, 'typecode') and hasattr(value, 'tolist')):
            items = list(value.tolist() if hasattr(value, 'tolist') else value)
            if not items:
                lines.append(f'{pad}{name}: []')
                continue
            lines.append(f'{pad}{name}:')
            for item in items:
                if _is_message(item):
                    sub: list[str] = []
                    _emit(item, indent + 2, sub)
                    first = sub[0].lstrip()
                    lines.append(f'{pad}- {first}')
                    lines.extend(sub[1:])
                else:
                    lines.append(f'{pad}- {_scalar(item)}')
        else:
            lines.append(f'{pad}{name}: {_scalar(value)}')


def echo(topic: str, *, count: int | None = None, timeout_s: float | None = None,
         discovery_timeout_s: float = 10.0, out: TextIO = sys.stdout) -> int:
    """Subscribe to ``topic`` and print ``count`` messages (all until Ctrl-C when None).

    Args:
        topic: Topic name (``/`` prefixed if missing).
        count: Number of messages to print, or None for unlimited.
        timeout_s: Give up after this wall time without enough messages (None: never).
        discovery_timeout_s: Wait this long for the topic to appear in the graph.
        out: Where to print.

    Returns:
        0 when done, 1 when the topic was not found or the timeout passed.
    """
    import time

    import rclpy
    from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
    from rclpy.qos import qos_profile_sensor_data

    from dobhsmic.tools import import_message_type, wait_for_topic_types

    if not topic.startswith('/'):
        topic = '/' + topic
    rclpy.init(args=None)
    node = rclpy.create_node('dobhsmic_echo')
    ex = SingleThreadedExecutor()
    ex.add_node(node)
    printed = 0
    code = 0
    try:
        types = wait_for_topic_types(node, [topic], discovery_timeout_s,
                                     spin=lambda: ex.spin_once(timeout_sec=0.05))
        if topic not in types:
            print(f'expected topic {topic} in the ROS graph, got none within '
                  f'{discovery_timeout_s} s', file=sys.stderr)
            return 1
        msg_type = import_message_type(types[topic])

        def on_msg(msg: Any) -> None:
            nonlocal printed
            if count is not None and printed >= count:
                return
            out.write(message_to_yaml(msg))
            out.write('---\n')
            out.flush()
            printed += 1

        # Best effort subscription: it matches reliable and best-effort publishers alike.
        node.create_subscription(msg_type, topic, on_msg, qos_profile_sensor_data)
        deadline = None if timeout_s is None else time.monotonic() + timeout_s
        while rclpy.ok() and (count is None or printed < count):
            ex.spin_once(timeout_sec=0.1)
            if deadline is not None and time.monotonic() > deadline:
                code = 1
                break
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        ex.shutdown()
        node.destroy_node()
        rclpy.try_shutdown()
    return code


def main(argv: list[str] | None = None) -> int:
    """Entry point of ``dobhsmic echo``."""
    parser = argparse.ArgumentParser(prog='dobhsmic echo',
                                     description='Print messages of a topic (YAML-like).')
    parser.add_argument('topic')
    parser.add_argument('--once', action='store_true', help='print one message and exit')
    parser.add_argument('--count', type=int, default=None, help='print N messages and exit')
    parser.add_argument('--timeout', type=float, default=None,
                        help='exit with code 1 after this many seconds')
    args = parser.parse_args(sys.argv[1:] if argv is None else argv)
    count = 1 if args.once else args.count
    if count is not None and count < 1:
        parser.error(f'--count: expected >= 1, got {count}')
    return echo(args.topic, count=count, timeout_s=args.timeout)


if __name__ == '__main__':
    sys.exit(main())
