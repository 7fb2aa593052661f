"""``diagnostic_msgs/DiagnosticArray`` on ``/diagnostics``, the ROS convention, for each node.

:class:`NodeDiagnostics` publishes one ``DiagnosticStatus`` per node every ``period_s``
(``name`` = ``'<node>: <what>'``, ``hardware_id`` = the node name), whose level, message
and key/values come from a callback of the node (rates, late and dropped counts, input ages,
latch state). :class:`RateMeter` measures a message rate over the last period.
``rqt_robot_monitor``, ``ros2 topic echo /diagnostics`` or a diagnostic aggregator read it.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
import math
import time
from typing import Any

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue

OK, WARN, ERROR, STALE = (DiagnosticStatus.OK, DiagnosticStatus.WARN, DiagnosticStatus.ERROR,
                          DiagnosticStatus.STALE)
LEVEL_NAMES = {OK: 'ok', WARN: 'warn', ERROR: 'error', STALE: 'stale'}
DIAGNOSTICS_TOPIC = '/diagnostics'
Collect = Callable[[], tuple[bytes, str, Mapping[str, Any]]]


class RateMeter:
    """Events per second over the interval between two :meth:`rate` calls.

    Args:
        clock: Monotonic time source, s.
    """

    def __init__(self, clock: Callable[[], float] = time.monotonic) -> None:
        self._clock = clock
        self.count = 0
        self._last_count = 0
        self._last_t = clock()

    def tick(self, n: int = 1) -> None:
        """Count ``n`` events."""
        self.count += n

    def rate(self) -> float:
        """Events per second since the previous call (NaN when no time passed)."""
        now = self._clock()
        dt = now - self._last_t
        value = (self.count - self._last_count) / dt if dt > 0.0 else math.nan
        self._last_t, self._last_count = now, self.count
        return value


def _text(value: Any) -> str:
    if isinstance(value, float):
        return f'{value:.6g}'
    if isinstance(value, bool):
        return 'true' if value else 'false'
    return str(value)


class NodeDiagnostics:
    """Publishes the node's status on ``/diagnostics`` every ``period_s`` (module docstring).

    Args:
        node: The rclpy node.
        what: What the status describes (``'control loop'``, ...).
        collect: Returns ``(level, message, {key: value})``.
        period_s: Publication period, s.
    """

    def __init__(self, node: Any, what: str, collect: Collect, period_s: float = 1.0) -> None:
        self.node = node
        self.collect = collect
        self.name = f'{node.get_name()}: {what}'
        from rclpy.clock import Clock, ClockType

        self.pub = node.create_publisher(DiagnosticArray, DIAGNOSTICS_TOPIC, 10)
        # Wall-clock (steady) timer: the status keeps coming when /clock stops.
        self.timer = node.create_timer(period_s, self.publish,
                                       clock=Clock(clock_type=ClockType.STEADY_TIME))
        self.published = 0

    def status(self) -> DiagnosticStatus:
        """The current status message."""
        level, message, values = self.collect()
        return DiagnosticStatus(level=level, name=self.name, message=message,
                                hardware_id=self.node.get_name(),
                                values=[KeyValue(key=str(k), value=_text(v))
                                        for k, v in values.items()])

    def publish(self) -> None:
        """Publish one ``DiagnosticArray`` (stamped with the node clock)."""
        msg = DiagnosticArray()
        msg.header.stamp = self.node.get_clock().now().to_msg()
        msg.status = [self.status()]
        self.pub.publish(msg)
        self.published += 1
