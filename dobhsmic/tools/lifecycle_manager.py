"""Drive managed nodes through configure and activate (``dobhsmic run --managed``).

What ``ros2 lifecycle set NODE configure`` / ``activate`` do, for a list of nodes in order:
every node is configured first, then activated one after the other (the observer before the
controller, so the controller's first commands see estimates). A private rclpy context, so
the caller's process needs no ROS set-up of its own and the signal handling stays the
caller's. Stopping is the nodes' own business: on SIGINT/SIGTERM each runs its shutdown
transition (:meth:`dobhsmic.nodes.lifecycle.ManagedNode.on_process_stop`).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
import threading
import time
from typing import Any

STEPS = ('configure', 'activate')


class LifecycleError(RuntimeError):
    """A managed node did not reach the state it was asked for."""


def bring_up(nodes: Sequence[str], *, timeout_s: float = 60.0,
             stop: threading.Event | None = None,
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


def _call(ex: Any, client: Any, request: Any, deadline: float, stop: threading.Event,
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
