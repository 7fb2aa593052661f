"""Drive managed nodes through configure and activate (``dobhsmic run --managed``).

What ``ros2 lifecycle set NODE configure`` / ``activate`` do, for a list of nodes in order:
every node is configured first, then activated one after the other (the observer before the
controller, so the controller's first commands see estimates). A private rclpy context, so
the caller's process needs no ROS set-up of its own and the signal handling stays the
caller's. Stopping is the nodes' own business: on SIGINT/SIGTERM each runs its shutdown
transition (:meth:`dobhsmic.nodes.lifecycle.ManagedNode.on_process_stop`).

``python -m dobhsmic.tools.lifecycle_manager NODE[,NODE...]`` does the same as a process and
exits once the nodes are active (the launch file's ``managed:=true``; :func:`main`).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
import threading
import time
from typing import Any, Protocol

STEPS = ('configure', 'activate')


class LifecycleError(RuntimeError):
    """A managed node did not reach the state it was asked for."""


class StopFlag(Protocol):
    """What abandons a bring-up: a :class:`threading.Event` or :data:`dobhsmic.stop.REQUEST`."""

    def is_set(self) -> bool:
        """True once the run is stopping."""


def bring_up(nodes: Sequence[str], *, timeout_s: float = 60.0,
             stop: StopFlag | None = None,
             log: Callable[[str], None] = print) -> list[str]:
    """Configure, then activate ``nodes`` (names, in order) through ``~/change_state``.

    Args:
        nodes: Node names (``/NAME/change_state``).
        timeout_s: Bound of the whole bring-up (service discovery included), s.
        stop: Set to abandon the bring-up (the run is being stopped).
        log: Where progress lines go.

    Returns:
        The nodes now active (all of ``nodes`` unless it was stopped).

    Raises:
        LifecycleError: A node refused a transition, or did not answer in time.
    """
    from lifecycle_msgs.msg import Transition
    from lifecycle_msgs.srv import ChangeState
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.signals import SignalHandlerOptions

    ids = {'configure': Transition.TRANSITION_CONFIGURE,
           'activate': Transition.TRANSITION_ACTIVATE}
    stop = stop or threading.Event()
    deadline = time.monotonic() + timeout_s
    context = rclpy.Context()
    rclpy.init(context=context, signal_handler_options=SignalHandlerOptions.NO)
    node = rclpy.create_node('dobhsmic_lifecycle_manager', context=context,
                             start_parameter_services=False)
    ex = SingleThreadedExecutor(context=context)
    ex.add_node(node)
    done: list[str] = []
    try:
        clients = {n: node.create_client(ChangeState, f'/{n}/change_state') for n in nodes}
        for step in STEPS:
            for name in nodes:
                if not _call(ex, clients[name], ChangeState.Request(
                        transition=Transition(id=ids[step])), deadline, stop, name, step):
                    return done
                log(f'{name}: {step}d' if step == 'configure' else f'{name}: active')
                if step == 'activate':
                    done.append(name)
        return done
    finally:
        ex.shutdown()
        node.destroy_node()
        context.try_shutdown()


def _call(ex: Any, client: Any, request: Any, deadline: float, stop: StopFlag,
          name: str, step: str) -> bool:
    """One transition; False when stopped, raises on a refusal or a timeout."""
    while not client.service_is_ready():
        if stop.is_set():
            return False
        if time.monotonic() > deadline:
            raise LifecycleError(f'{name}: expected its lifecycle services, got none in time '
                                 '(started with --managed?)')
        ex.spin_once(timeout_sec=0.1)
    future = client.call_async(request)
    while not future.done():
        if stop.is_set():
            return False
        if time.monotonic() > deadline:
            raise LifecycleError(f'{name}: {step} did not answer in time')
        ex.spin_once(timeout_sec=0.1)
    if not future.result().success:
        raise LifecycleError(f'{name}: {step} refused (see its log)')
    return True


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m dobhsmic.tools.lifecycle_manager NODE[,NODE...]``: configure, activate, exit.

    Args:
        argv: Node names, comma-separated or not (``sys.argv[1:]`` when None).

    Returns:
        0 when every node is active, or when SIGINT/SIGTERM stopped it (at any moment, a
        transition pending or not: the nodes run their own shutdown), 1 when a node refused
        a transition or did not answer in time, 2 on a usage error.
    """
    import sys

    from dobhsmic import stop as stopping

    request = stopping.install(immediate=True)  # a signal before rclpy is up: exit 0
    names = [n for arg in (sys.argv[1:] if argv is None else argv) for n in arg.split(',') if n]
    if not names:
        print('usage: python -m dobhsmic.tools.lifecycle_manager NODE[,NODE...]',
              file=sys.stderr)
        return 2
    stopping.set_immediate(False)
    try:
        bring_up(names, stop=request, log=lambda line: print(line, flush=True))
    except LifecycleError as exc:
        print(f'lifecycle: error: {exc}', file=sys.stderr, flush=True)
        return 1
    finally:
        stopping.ignore_further()
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
