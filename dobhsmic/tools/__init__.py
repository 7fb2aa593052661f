"""Command-line tools for machines without ros2cli, launch or rosbag2.

Each module has ``main(argv: list[str]) -> int``; the ``dobhsmic`` command
(:mod:`sim_experiments.cli`) dispatches to them:

- :mod:`dobhsmic.tools.echo`: ``dobhsmic echo TOPIC`` (as ``ros2 topic echo``).
- :mod:`dobhsmic.tools.record`: ``dobhsmic record -o BAG TOPIC...`` (rosbag2 MCAP).
- :mod:`dobhsmic.tools.analyze`: ``dobhsmic analyze BAG --out DIR`` (metrics.json + plots).
- :mod:`dobhsmic.tools.bringup`: ``dobhsmic run`` (the three node processes).

rclpy is imported lazily, so ``analyze`` works without ROS.
"""

from __future__ import annotations

import importlib
import signal
import threading
import time
from typing import Any

from dobhsmic import stop


def import_message_type(type_name: str) -> Any:
    """Return the Python class of a ROS interface type.

    Args:
        type_name: ``pkg/msg/Type`` (as the graph reports it) or ``pkg/Type``.

    Returns:
        The message class.

    Raises:
        ValueError: When the name is malformed or the type cannot be imported.
    """
    parts = type_name.split('/')
    if len(parts) == 2:
        parts = [parts[0], 'msg', parts[1]]
    if len(parts) != 3 or not all(parts):
        raise ValueError(f'expected a type like pkg/msg/Type, got {type_name!r}')
    try:
        module = importlib.import_module(f'{parts[0]}.{parts[1]}')
        return getattr(module, parts[2])
    except (ImportError, AttributeError) as exc:
        raise ValueError(f'expected an importable message type, got {type_name!r}') from exc


def wait_for_topic_types(node: Any, topics: list[str], timeout_s: float,
                         spin: Any = None) -> dict[str, str]:
    """Wait until the graph reports a type for each topic (or the timeout passes).

    Args:
        node: An rclpy node.
        topics: Fully qualified topic names.
        timeout_s: Wall-clock timeout.
        spin: Optional callable run between polls (e.g. ``executor.spin_once``).

    Returns:
        ``{topic: 'pkg/msg/Type'}`` for the topics found (the first type if several).
    """
    deadline = time.monotonic() + timeout_s
    found: dict[str, str] = {}
    while True:
        for name, types in node.get_topic_names_and_types():
            if name in topics and types and name not in found:
                found[name] = types[0]
        if len(found) == len(topics) or time.monotonic() >= deadline:
            return found
        if spin is not None:
            spin()
        else:
            time.sleep(0.05)


class SignalStop:
    """SIGINT and SIGTERM set an event instead of raising, until :meth:`restore`.

    A stop requested before (the entry point's :mod:`dobhsmic.stop` handlers) sets the
    event at once.

    Installs the handlers on construction; also a context manager (restores on exit).

    Attributes:
        event: Set by the first SIGINT or SIGTERM.
    """

    SIGNALS: tuple[signal.Signals, ...] = (signal.SIGINT, signal.SIGTERM)

    def __init__(self) -> None:
        self.event = threading.Event()
        self._old = {s: signal.signal(s, self._on_signal) for s in self.SIGNALS}
        stop.set_immediate(False)  # from now on something needs an orderly stop
        if stop.REQUEST.is_set():  # a signal during the start-up (dobhsmic.stop handlers)
            self.event.set()

    def _on_signal(self, signum: int, frame: Any) -> None:
        self.event.set()

    def restore(self) -> None:
        """Put the previous handlers back."""
        for s, h in self._old.items():
            signal.signal(s, h)

    def __enter__(self) -> threading.Event:
        return self.event

    def __exit__(self, *exc: object) -> None:
        self.restore()
