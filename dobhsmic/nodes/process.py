"""The process around dobhsmic nodes: the Jazzy ``main()`` pattern for one or more nodes.

:func:`run_nodes` is the one start-up and shutdown path of every node executable (and of a
composed process running several nodes on one executor):

1. :func:`dobhsmic.stop.install` (idempotent; the entry points already called it before
   their imports): SIGINT/SIGTERM only set a flag;
2. ``rclpy.init`` without rclpy's signal handlers, so the context stays valid until step 6
   and no callback ever sees "context is invalid";
3. the nodes are built; a configuration error is one FATAL line named after the node that
   refused (exit code 2); a node with ``on_process_start()`` (the managed nodes'
   configure/activate when unmanaged) runs it; then the start-up heap is frozen and the
   collector pauses watched (:func:`dobhsmic.nodes.gc_tuning.settle_gc`, one log line; the
   pause summary is logged on the way out);
4. ``spin_once`` in a loop while no stop is requested, the context is valid and no node set
   ``exit_requested``; or, when one node has its own loop (a ``run_loop(executor, ok)``
   method: the servo bridge's timed loop), that loop on the shared executor (at most one
   node may have one: in a composed process it spins the other nodes' callbacks too);
5. on the way out, nodes with ``on_process_stop()`` run it (lifecycle shutdown), the
   executor is shut down, the publishers flushed (bounded), the nodes destroyed;
6. the context is shut down, later signals are ignored (the process is exiting).

A stop requested at any point (even during the imports or the node construction) gives exit
code 0 and no traceback.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

import rclpy
from rclpy.exceptions import ParameterException
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions

from dobhsmic import stop
from dobhsmic.core.errors import DobhsmicError
from dobhsmic.nodes.gc_tuning import GcPauses, settle_gc

START_ERRORS = (DobhsmicError, ValueError, ParameterException)
"""Exceptions that mean "this configuration cannot start" (exit code 2, one FATAL line)."""
CONFIG_ERROR_EXIT = 2
STOP_FLUSH_TIMEOUT_S = 1.0
"""Bound of the publisher flush when a signal stops the process (launch escalates at 5 s)."""

GC_WARN_THROTTLE_S = 5.0
"""At most one collector-pause warning per this many seconds, s."""

Spin = Callable[[Sequence[Node], Any, Callable[[], bool]], None]
LOOP_METHOD = 'run_loop'
"""A node with this method (``run_loop(executor, ok)``) runs the process's loop itself."""


def make_executor(kind: str = 'events') -> Any:
    """Return an executor: ``events`` (EventsExecutor, falls back) or ``single``."""
    if kind == 'events':
        try:
            from rclpy.experimental import EventsExecutor
            return EventsExecutor()
        except ImportError:  # pragma: no cover - older rclpy
            pass
    return rclpy.executors.SingleThreadedExecutor()


def startup_logger_name(default: str, args: Sequence[str] | None) -> str:
    """The node name for messages before the node exists (``-r __node:=NAME`` honoured)."""
    items = list(args or [])
    for item in items:
        if item.startswith('__node:=') or item.startswith('__name:='):
            return item.split(':=', 1)[1] or default
    return default


def run_node(factory: Callable[[], Node], args: list[str] | None = None, *,
             executor: str = 'events', spin_timeout_s: float = 0.1,
             spin: Callable[[Any, Any, Callable[[], bool]], None] | None = None,
             logger_name: str = 'dobhsmic', flush_timeout_s: float = 2.0) -> int:
    """Run one node (see :func:`run_nodes`); ``spin(node, executor, ok)`` replaces the loop."""
    loop: Spin | None = None
    if spin is not None:
        one = spin

        def loop(nodes: Sequence[Node], ex: Any, ok: Callable[[], bool]) -> None:
            one(nodes[0], ex, ok)

    return run_nodes([(logger_name, factory)], args, executor=executor,
                     spin_timeout_s=spin_timeout_s, spin=loop, flush_timeout_s=flush_timeout_s)


def run_nodes(factories: Sequence[tuple[str, Callable[[], Node]]],
              args: list[str] | None = None, *, executor: str = 'events',
              spin_timeout_s: float = 0.1, spin: Spin | None = None,
              flush_timeout_s: float = 2.0) -> int:
    """Run nodes on one executor with the Jazzy main() pattern; return the exit code.

    Args:
        factories: ``(node name, factory)`` pairs; each factory builds its node after
            ``rclpy.init`` (the name labels a start-up failure).
        args: Command-line arguments (``--ros-args ...``); ``sys.argv`` when None.
        executor: ``events`` or ``single``.
        spin_timeout_s: Timeout of each ``spin_once``, s (bounds the reaction to a signal).
        spin: Replaces the loop: ``spin(nodes, executor, ok)`` returns when done or when
            ``ok()`` turns False. None: the ``run_loop`` of the node that has one, else
            ``spin_once`` in a loop.
        flush_timeout_s: Upper bound of the publisher flush on a normal exit, s.

    Returns:
        0 on a clean exit (also after a signal), 2 on a configuration error, or the largest
        ``exit_code`` a node set.
    """
    request = stop.install()
    if request.is_set():
        return 0  # stopped during the imports: nothing to clean up
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    context = rclpy.get_default_context()
    nodes: list[Node] = []
    ex: Any = None
    pauses: GcPauses | None = None

    def ok() -> bool:
        return (context.ok() and not request.is_set()
                and not any(getattr(n, 'exit_requested', False) for n in nodes))

    try:
        for name, factory in factories:
            if request.is_set():
                return 0
            label = startup_logger_name(name, args)
            try:
                node = factory()
            except START_ERRORS as exc:
                rclpy.logging.get_logger(label).fatal(f'cannot start: {exc}')
                return CONFIG_ERROR_EXIT
            nodes.append(node)
            try:
                _call(node, 'on_process_start')
            except START_ERRORS as exc:
                node.get_logger().fatal(f'cannot start: {exc}')
                return CONFIG_ERROR_EXIT
        owners = [n for n in nodes if callable(getattr(n, LOOP_METHOD, None))]
        if spin is None and len(owners) > 1:
            nodes[0].get_logger().fatal(
                f'cannot start: expected at most one node with its own loop ({LOOP_METHOD}), '
                f'got {[n.get_name() for n in owners]}')
            return CONFIG_ERROR_EXIT
        ex = make_executor(executor)
        for node in nodes:
            ex.add_node(node)
        pauses = _settle_gc(nodes)
        if spin is not None:
            spin(nodes, ex, ok)
        elif owners:
            getattr(owners[0], LOOP_METHOD)(ex, ok)
        else:
            while ok():
                ex.spin_once(timeout_sec=spin_timeout_s)
        if request.is_set() and nodes:
            nodes[0].get_logger().info(f'{request.reason}: shutting down')
        return max([int(getattr(n, 'exit_code', 0)) for n in nodes] + [0])
    except (KeyboardInterrupt, ExternalShutdownException):
        return 0  # another handler or another owner of the context stopped it
    finally:
        if pauses is not None:
            nodes[0].get_logger().info(pauses.summary())
            pauses.release()
        _shut_down(nodes, ex, flush_timeout_s if not request.is_set() else
                   min(flush_timeout_s, STOP_FLUSH_TIMEOUT_S))


def _settle_gc(nodes: Sequence[Node]) -> GcPauses | None:
    """Start-up done: :func:`dobhsmic.nodes.gc_tuning.settle_gc`, logged by the first node."""
    if not nodes:
        return None
    logger = nodes[0].get_logger()

    def warn(text: str) -> None:
        logger.warning(text, throttle_duration_sec=GC_WARN_THROTTLE_S)

    return settle_gc(logger.info, warn)


def _call(node: Node, method: str) -> None:
    hook = getattr(node, method, None)
    if callable(hook):
        hook()


def _shut_down(nodes: Sequence[Node], ex: Any, flush_timeout_s: float) -> None:
    """Steps 5 and 6 of the module docstring, in reverse construction order."""
    for node in reversed(nodes):
        try:
            _call(node, 'on_process_stop')
        except Exception as exc:  # noqa: BLE001 - logged; the other nodes still stop
            node.get_logger().error(f'shutdown transition failed: {exc!r}')
    if ex is not None:
        ex.shutdown()
    for node in reversed(nodes):
        flush_publishers(node, timeout_s=flush_timeout_s)
        node.destroy_node()
    rclpy.try_shutdown()
    stop.ignore_further()


def flush_publishers(node: Node, timeout_s: float = 2.0) -> bool:
    """Wait until every reliable subscriber has acknowledged what ``node`` published.

    Called before a node is destroyed, so that a slow subscriber (a bag recorder catching
    up) does not lose the last messages with the writer. Does nothing when the context is
    already shut down, where the middleware cannot be asked.

    Args:
        node: The node whose publishers to flush.
        timeout_s: Upper bound of the whole wait (all publishers), s.

    Returns:
        True when every publisher reported all messages acknowledged.
    """
    import time

    from rclpy.duration import Duration

    if not node.context.ok():
        return False
    deadline = time.monotonic() + timeout_s
    acked = True
    for pub in list(node.publishers):
        remaining = max(0.0, deadline - time.monotonic())
        try:
            acked = bool(pub.wait_for_all_acked(Duration(seconds=remaining))) and acked
        except Exception:  # noqa: BLE001 - best effort at shutdown
            acked = False
    return acked
