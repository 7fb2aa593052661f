r"""A composed process: several nodes in one process on one executor (``dobhsmic_container``).

The rclpy counterpart of an rclcpp component container. In lockstep the three nodes of the
simulated cell form a serial ring (bridge -> observer -> controller -> bridge); as separate
processes every hop is a DDS delivery to another process and a wake-up of its interpreter.
Composed, the hops are callbacks of one executor, and no core is shared between three
interpreters. The separate processes stay the default (``ros2 run``); ``dobhsmic run
--composed``, ``ros2 launch dobhsmic sim.launch.py composed:=true`` and ``make run
COMPOSED=true`` compose.

Usage::

    dobhsmic_container servo_bridge=sim_bridge.component:ServoBridgeNode \\
        disturbance_observer=dobhsmic.nodes.disturbance_observer_node:DisturbanceObserverNode \\
        hsmic_controller=dobhsmic.nodes.hsmic_controller_node:HsmicControllerNode \\
        --ros-args --params-file config/servo_bridge.yaml --params-file config/observer.yaml \\
        --params-file config/controller.yaml -p hsmic_controller:use_sim_time:=true

Each component is ``NAME=MODULE:FACTORY``: ``FACTORY`` (a Node subclass, or a function
returning a node, accepting ``rclpy.node.Node`` keyword arguments) is called after
``rclpy.init`` with the node renamed to ``NAME``. Nothing is special about any node: a
lifecycle node's ``on_process_start``/``on_process_stop`` run as in its own process, and the
one node with its own loop (``run_loop``, the servo bridge) runs the process's loop on the
shared executor (:func:`dobhsmic.nodes.process.run_nodes`). The ROS arguments are the
process's: parameter files apply to each node through its section, and ``-p NODE:PARAM:=VALUE``
/ ``-r NODE:FROM:=TO`` target one node (rcl's node-name prefix).

Start-up, stop and exit codes are those of one node process (:mod:`dobhsmic.nodes.process`):
SIGINT/SIGTERM stop every node (exit code 0, no traceback), a configuration error is one FATAL
line of the node that refused (exit code 2).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
import importlib
import re
from typing import Any

from dobhsmic.core.errors import ConfigError

COMPONENT_RE = re.compile(r'^([A-Za-z][A-Za-z0-9_]*)=([A-Za-z_][\w.]*):([A-Za-z_]\w*)$')
EXECUTORS = ('events', 'single')
DEFAULT_EXECUTOR = 'events'
FLUSH_TIMEOUT_S = 5.0
"""Upper bound of the publisher flush on a normal exit, s (the bridge's, which exits last)."""


@dataclass(frozen=True)
class Component:
    """One node of a composed process.

    Attributes:
        name: The node's name in the process (``-r __node:=name``).
        module: The module that defines the factory.
        factory: The factory's name in the module.
    """

    name: str
    module: str
    factory: str

    @property
    def spec(self) -> str:
        """``NAME=MODULE:FACTORY``."""
        return f'{self.name}={self.module}:{self.factory}'


def parse_component(text: str) -> Component:
    """Parse ``NAME=MODULE:FACTORY``.

    Raises:
        ConfigError: When the text has another form.
    """
    match = COMPONENT_RE.match(text.strip())
    if match is None:
        raise ConfigError(f'component: expected NAME=MODULE:FACTORY, got {text!r}')
    return Component(*match.groups())


def split_argv(argv: Sequence[str]) -> tuple[list[Component], list[str], str]:
    """Split a command line into the components, the ROS arguments and the executor kind.

    ``--executor=events|single`` may precede the components; the ROS arguments start at
    ``--ros-args``.

    Raises:
        ConfigError: When there is no component, a name repeats or an item is malformed.
    """
    items = list(argv)
    cut = items.index('--ros-args') if '--ros-args' in items else len(items)
    executor = DEFAULT_EXECUTOR
    head = items[:cut]
    while head and head[0].startswith('--executor='):
        executor = head.pop(0).split('=', 1)[1]
    if executor not in EXECUTORS:
        raise ConfigError(f'--executor: expected one of {list(EXECUTORS)}, got {executor!r}')
    components = [parse_component(item) for item in head]
    if not components:
        raise ConfigError('dobhsmic_container: expected at least one NAME=MODULE:FACTORY, '
                          'got none')
    names = [c.name for c in components]
    repeated = sorted({n for n in names if names.count(n) > 1})
    if repeated:
        raise ConfigError(f'dobhsmic_container: expected distinct node names, got {repeated} '
                          'more than once')
    return components, items[cut:], executor


def load_factory(component: Component) -> Callable[..., Any]:
    """Import the component's module and return its factory.

    Raises:
        ConfigError: When the module or the factory does not exist.
    """
    try:
        module = importlib.import_module(component.module)
    except ImportError as exc:
        raise ConfigError(f'{component.name}: expected an importable module, got '
                          f'{component.module!r} ({exc})') from exc
    factory = getattr(module, component.factory, None)
    if not callable(factory):
        raise ConfigError(f'{component.name}: expected a node factory '
                          f'{component.module}:{component.factory}, got {factory!r}')
    return factory


def node_factories(components: Sequence[Component]
                   ) -> list[tuple[str, Callable[[], Any]]]:
    """``(name, factory)`` pairs for :func:`~dobhsmic.nodes.process.run_nodes`.

    Every module is imported now (its compiled kernels too): call it while a signal still
    ends the process at once (:func:`dobhsmic.stop.install` with ``immediate=True``).
    """
    pairs: list[tuple[str, Callable[[], Any]]] = []
    for component in components:
        factory = load_factory(component)

        def build(factory: Callable[..., Any] = factory, name: str = component.name) -> Any:
            return factory(cli_args=['--ros-args', '-r', f'__node:={name}'])

        pairs.append((component.name, build))
    return pairs


def main(argv: Sequence[str]) -> int:
    """Run the components of ``argv`` in one process; return the exit code.

    Args:
        argv: ``[--executor=KIND] NAME=MODULE:FACTORY ... [--ros-args ...]`` (without the
            program name); KIND as :func:`dobhsmic.nodes.process.make_executor`.
    """
    import sys

    try:
        components, ros_args, executor = split_argv(argv)
        factories = node_factories(components)
    except ConfigError as exc:
        print(f'dobhsmic_container: error: {exc}', file=sys.stderr, flush=True)
        return 2
    from dobhsmic.nodes.process import run_nodes

    return run_nodes(factories, ros_args, executor=executor, flush_timeout_s=FLUSH_TIMEOUT_S)
