"""Managed (ROS 2 lifecycle) variants of the observer and controller nodes.

``disturbance_observer --managed`` and ``hsmic_controller --managed`` (``dobhsmic run
--managed``, ``ros2 launch dobhsmic sim.launch.py managed:=true``) start as lifecycle nodes:
the parameters are declared (and each value checked by the schema when set), nothing else
exists until a manager (``ros2 lifecycle set``, the bring-up, launch) drives the transitions
through ``~/change_state``:

- **configure**: the parameters are checked together, the robot model is loaded and sized
  against them, the topics, services and diagnostics are created. A refused configuration
  leaves the node unconfigured with one error line (fix the parameters, configure again).
- **activate**: the observer estimates and publishes; the controller commands.
- **deactivate**: the observer stops estimating (on re-activation the gap restarts it warm,
  residual kept); the controller holds the last command, still published every cycle (a
  lockstep bridge keeps stepping), ``~/state`` phase ``disabled`` with reason ``inactive``
  and the reference time stopped. Re-activating resumes bumpless: after a hold longer than
  ``supervision.reengage_after_s`` the controller re-engages from the measured pose
  (:mod:`dobhsmic.core.pipeline`), after a shorter one it continues in place.
- **cleanup**: the topics, services and the model are dropped (parameters kept).
- **shutdown** (also on SIGINT/SIGTERM, from :func:`dobhsmic.nodes.process.run_nodes`):
  inactive first, then finalized.

Without ``--managed`` (the default) the classes of the node modules run unmanaged, as before:
configured and active from the start, no lifecycle services. The adapter is the same code:
:class:`ManagedNode` calls the node's ``configure()`` and sets its ``active`` flag.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
import functools
import sys
from typing import Any, Protocol, TypeVar, cast

from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.lifecycle import LifecycleNodeMixin, LifecycleState, TransitionCallbackReturn
from rclpy.node import Node

from dobhsmic.nodes.process import START_ERRORS, run_node

MANAGED_FLAG = '--managed'
"""Command-line flag (before ``--ros-args``) that starts a node managed."""
_ENTITY_KINDS = ('publishers', 'subscriptions', 'services', 'timers', 'clients', 'guards')
_Callback = Callable[[Any, LifecycleState], TransitionCallbackReturn]
_F = TypeVar('_F', bound=_Callback)


class _Configurable(Protocol):
    active: bool

    def configure(self) -> None: ...


def _logged(method: _F) -> _F:
    """Log an unexpected exception of a transition callback (rclpy drops it silently)."""

    @functools.wraps(method)
    def wrapper(self: Any, state: LifecycleState) -> TransitionCallbackReturn:
        try:
            return method(self, state)
        except Exception as exc:
            self.get_logger().error(f'{method.__name__[3:]} failed: {exc!r}')
            raise

    return wrapper  # type: ignore[return-value]


class ManagedNode(LifecycleNodeMixin):
    """Lifecycle transitions over a node class with ``configure()`` and ``active``.

    Mixed in before the node class (:func:`managed`); the node class is built with
    ``managed=True``, so only its parameters exist until configure.
    """

    ACTIVE_TEXT = 'running'
    INACTIVE_TEXT = 'stopped'
    get_logger: Callable[[], Any]  # the node class's (mixed in)

    def __init__(self, **kwargs: Any) -> None:
        node_class = next(c for c in type(self).__mro__
                          if issubclass(c, Node) and not issubclass(c, ManagedNode))
        node_class.__init__(cast(Node, self), managed=True, **kwargs)  # type: ignore[call-arg]
        LifecycleNodeMixin.__init__(self)
        self._base_entities = self._entities()

    # ------------------------------------------------------------------ entities

    def _entities(self) -> dict[str, list[Any]]:
        return {kind: list(getattr(self, kind)) for kind in _ENTITY_KINDS}

    def _drop_configured(self) -> None:
        """Destroy what configure created (everything not there at construction)."""
        for kind, entities in self._entities().items():
            keep = self._base_entities[kind]
            name = 'guard_condition' if kind == 'guards' else kind[:-1]
            destroy = getattr(self, f'destroy_{name}')
            for entity in entities:
                if not any(entity is k for k in keep):
                    destroy(entity)

    @property
    def lifecycle_state(self) -> str:
        """The current state label (``unconfigured``, ``inactive``, ``active``, ...)."""
        return str(self._state_machine.current_state[1])

    # ------------------------------------------------------------------ transitions

    def _LifecycleNodeMixin__change_state(self, transition_id: int) -> TransitionCallbackReturn:
        """A transition not available from the current state fails (``success: false``).

        rclpy 7.1 raises ``RCLError`` for it inside the ``~/change_state`` service callback,
        which would end the node's spin with a traceback (a mistyped ``ros2 service call``).
        """
        try:
            return cast(TransitionCallbackReturn,
                        LifecycleNodeMixin._LifecycleNodeMixin__change_state(  # type: ignore[attr-defined]
                            self, transition_id))
        except _rclpy.RCLError as exc:
            self.get_logger().warning(f'transition {transition_id} refused in state '
                                      f'{self.lifecycle_state}: {exc}')
            return TransitionCallbackReturn.FAILURE

    @_logged
    def on_configure(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Check the parameters, load the model, create the interfaces."""
        node: _Configurable = self  # type: ignore[assignment]
        node.active = False
        try:
            node.configure()
        except START_ERRORS as exc:
            self.get_logger().error(f'configure refused: {exc}')
            self._unconfigure()
            return TransitionCallbackReturn.FAILURE
        self.get_logger().info('configured (inactive): activate to start')
        return TransitionCallbackReturn.SUCCESS

    @_logged
    def on_activate(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Start estimating / commanding."""
        self._set_active(True, 'activated')
        return super().on_activate(state)

    @_logged
    def on_deactivate(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Stop estimating / hold the last command."""
        self._set_active(False, 'deactivated')
        return super().on_deactivate(state)

    @_logged
    def on_cleanup(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Drop the interfaces and the model (the parameters stay)."""
        self._unconfigure()
        self.get_logger().info('cleaned up (unconfigured)')
        return super().on_cleanup(state)

    @_logged
    def on_shutdown(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Stop (the process is ending); the interfaces go with the node."""
        self._set_active(False, None)
        return super().on_shutdown(state)

    @_logged
    def on_error(self, state: LifecycleState) -> TransitionCallbackReturn:
        """After a failed transition: back to unconfigured, nothing left running."""
        self._unconfigure()
        self.get_logger().error('transition failed: back to unconfigured')
        return TransitionCallbackReturn.SUCCESS

    def _set_active(self, active: bool, what: str | None) -> None:
        node: _Configurable = self  # type: ignore[assignment]
        node.active = active
        if what is not None:
            text = self.ACTIVE_TEXT if active else self.INACTIVE_TEXT
            self.get_logger().info(f'{what}: {text}')

    def _unconfigure(self) -> None:
        node: _Configurable = self  # type: ignore[assignment]
        node.active = False
        self._drop_configured()
        params = getattr(self, 'params', None)
        if params is not None:
            params.defer()

    def destroy_node(self) -> None:
        """Destroy the node and its lifecycle services.

        rclpy 7.1's ``destroy_node`` leaves the state machine's services (``~/change_state``
        ...) in the graph while the process lives (a later node of the same name in the
        process is then shadowed by them).
        """
        self._state_machine.destroy_when_not_in_use()
        cast(Node, super()).destroy_node()

    def on_process_stop(self) -> None:
        """Run the shutdown transition when the process stops (signal or normal end)."""
        if self.lifecycle_state in ('unconfigured', 'inactive', 'active'):
            self.trigger_shutdown()


TEXTS: dict[str, tuple[str, str]] = {
    'disturbance_observer': ('estimating', 'not estimating (joint states ignored)'),
    'hsmic_controller': ('commanding', 'holding the last command (~/state reason inactive)'),
}
"""What the log says a node does when active and when inactive, by node name."""
_MANAGED: dict[type[Node], type[Node]] = {}


def managed(node_class: type[Node]) -> type[Node]:
    """The lifecycle variant of ``node_class`` (a node class taking ``managed=True``)."""
    if node_class in _MANAGED:
        return _MANAGED[node_class]
    name = getattr(sys.modules[node_class.__module__], 'NODE_NAME', '')
    active, inactive = TEXTS.get(name, (ManagedNode.ACTIVE_TEXT, ManagedNode.INACTIVE_TEXT))
    cls = type(f'Managed{node_class.__name__}', (ManagedNode, node_class),
               {'ACTIVE_TEXT': active, 'INACTIVE_TEXT': inactive,
                '__doc__': f'{node_class.__name__} as a lifecycle node.'})
    _MANAGED[node_class] = cls
    return cls


def is_managed(args: Sequence[str] | None) -> bool:
    """Whether :data:`MANAGED_FLAG` is among the non-ROS arguments (``sys.argv`` if None)."""
    items = list(sys.argv if args is None else args)
    end = items.index('--ros-args') if '--ros-args' in items else len(items)
    return MANAGED_FLAG in items[:end]


def main(node_class: type[Node], node_name: str, args: list[str] | None = None) -> int:
    """Run ``node_class`` unmanaged, or managed with :data:`MANAGED_FLAG`; the exit code."""
    chosen = managed(node_class) if is_managed(args) else node_class
    return run_node(chosen, args, logger_name=node_name)
