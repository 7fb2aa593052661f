"""Managed nodes (``dobhsmic.nodes.lifecycle``): transitions through the lifecycle services.

The observer and the controller run managed in this process; a client node drives them
through ``~/change_state`` and reads ``~/get_state`` (lifecycle_msgs), as ``ros2 lifecycle``
and launch do. The hold and resume tests feed the controller's callbacks on a virtual clock
(deterministic on a loaded machine).
"""

from __future__ import annotations

from collections.abc import Iterator
import time
from typing import Any

import numpy as np
import pytest

rclpy = pytest.importorskip('rclpy')
from lifecycle_msgs.msg import Transition  # noqa: E402
from lifecycle_msgs.srv import ChangeState, GetState  # noqa: E402
from rclpy.executors import SingleThreadedExecutor  # noqa: E402
from rclpy.lifecycle import TransitionCallbackReturn  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402
from test_node_safety import Q_TEST, VirtualClock, joint_state, record, wrench  # noqa: E402

from dobhsmic.core.supervisor import PHASE_CODES, REASON_CODES  # noqa: E402
from dobhsmic.nodes.disturbance_observer_node import DisturbanceObserverNode  # noqa: E402
from dobhsmic.nodes.hsmic_controller_node import HsmicControllerNode  # noqa: E402
from dobhsmic.nodes.lifecycle import is_managed, managed  # noqa: E402

FAST_START = [Parameter('startup.engage_delay_s', value=0.0),
              Parameter('startup.ramp_s', value=0.0),
              Parameter('trajectory.length_m', value=0.0)]
CMD_TOPIC = '/forward_position_controller/commands'


class Manager:
    """A client node calling the lifecycle services of managed nodes (one executor)."""

    def __init__(self, context: Any, nodes: list[Any]) -> None:
        self.node = rclpy.create_node('lifecycle_test_manager', context=context)
        self.ex = SingleThreadedExecutor(context=context)
        for n in [*nodes, self.node]:
            self.ex.add_node(n)
        self._clients: dict[tuple[str, str], Any] = {}

    def _call(self, target: str, kind: str, srv: Any, request: Any) -> Any:
        key = (target, kind)
        if key not in self._clients:
            self._clients[key] = self.node.create_client(srv, f'/{target}/{kind}')
        client = self._clients[key]
        deadline = time.monotonic() + 10.0
        while not client.service_is_ready() and time.monotonic() < deadline:
            self.ex.spin_once(timeout_sec=0.05)
        future = client.call_async(request)
        self.ex.spin_until_future_complete(future, timeout_sec=10.0)
        assert future.done(), f'{target}/{kind} did not answer'
        return future.result()

    def change(self, target: str, transition_id: int) -> bool:
        return bool(self._call(target, 'change_state', ChangeState,
                               ChangeState.Request(transition=Transition(id=transition_id)))
                    .success)

    def state(self, target: str) -> str:
        return str(self._call(target, 'get_state', GetState, GetState.Request())
                   .current_state.label)

    def close(self) -> None:
        self.ex.shutdown()
        self.node.destroy_node()


def topic_publishers(node: Any, topic: str) -> int:
    return len([p for p in node.publishers if p.topic_name == topic])


@pytest.fixture
def nodes(context: Any) -> Iterator[tuple[Any, Any, Manager]]:
    observer = managed(DisturbanceObserverNode)(context=context)
    controller = managed(HsmicControllerNode)(context=context, parameter_overrides=FAST_START)
    manager = Manager(context, [observer, controller])
    yield observer, controller, manager
    manager.close()
    observer.destroy_node()
    controller.destroy_node()


def test_transitions_through_the_lifecycle_services(nodes: tuple[Any, Any, Manager]) -> None:
    observer, controller, m = nodes
    for name, node in (('disturbance_observer', observer), ('hsmic_controller', controller)):
        assert m.state(name) == 'unconfigured'
        assert not hasattr(node, 'dynamics')  # no model before configure
        assert m.change(name, Transition.TRANSITION_CONFIGURE)
        assert m.state(name) == 'inactive'
        assert node.dynamics.n == 6 and not node.active
        assert m.change(name, Transition.TRANSITION_ACTIVATE)
        assert m.state(name) == 'active' and node.active
        assert m.change(name, Transition.TRANSITION_DEACTIVATE)
        assert m.state(name) == 'inactive' and not node.active
        assert not m.change(name, Transition.TRANSITION_DEACTIVATE)  # not from inactive
        assert m.state(name) == 'inactive'
        assert m.change(name, Transition.TRANSITION_CLEANUP)
        assert m.state(name) == 'unconfigured'
    # Cleanup dropped the topics; a second configure creates them again (once).
    assert topic_publishers(controller, CMD_TOPIC) == 0
    assert m.change('hsmic_controller', Transition.TRANSITION_CONFIGURE)
    assert topic_publishers(controller, CMD_TOPIC) == 1
    assert m.change('hsmic_controller', Transition.TRANSITION_INACTIVE_SHUTDOWN)
    assert m.state('hsmic_controller') == 'finalized'
    assert m.change('disturbance_observer', Transition.TRANSITION_UNCONFIGURED_SHUTDOWN)
    assert m.state('disturbance_observer') == 'finalized'


def test_configure_refuses_bad_parameters_and_succeeds_once_fixed(
        nodes: tuple[Any, Any, Manager], context: Any) -> None:
    observer, _, m = nodes
    # Accepted while unconfigured (positive gains), refused by configure (7 for 6 joints).
    result = observer.set_parameters([Parameter('gains_per_s', value=[1.0] * 7)])
    assert result[0].successful
    assert not m.change('disturbance_observer', Transition.TRANSITION_CONFIGURE)
    assert m.state('disturbance_observer') == 'unconfigured'
    assert topic_publishers(observer, '/disturbance_observer/wrench') == 0
    assert not observer.set_parameters([Parameter('gains_per_s', value=[0.0] * 6)])[0].successful
    observer.set_parameters([Parameter('gains_per_s', value=[2.0] * 6)])
    assert m.change('disturbance_observer', Transition.TRANSITION_CONFIGURE)
    assert m.state('disturbance_observer') == 'inactive'
    assert topic_publishers(observer, '/disturbance_observer/wrench') == 1
    np.testing.assert_array_equal(observer.observer._gains, [2.0] * 6)


def test_a_missing_model_is_a_refused_configure_not_a_dead_process(context: Any) -> None:
    node = managed(HsmicControllerNode)(context=context, parameter_overrides=[
        Parameter('model_file', value='/nonexistent/arm.urdf')])
    try:
        assert node.trigger_configure() == TransitionCallbackReturn.FAILURE
        assert node.lifecycle_state == 'unconfigured'
        assert topic_publishers(node, CMD_TOPIC) == 0
    finally:
        node.destroy_node()


def test_observer_estimates_only_when_active(nodes: tuple[Any, Any, Manager]) -> None:
    observer, _, m = nodes
    assert m.change('disturbance_observer', Transition.TRANSITION_CONFIGURE)
    sent: list[Any] = []
    observer.pub_wrench.publish = sent.append
    stamp = observer.get_clock().now().nanoseconds
    for k in range(5):
        observer._on_joint_state(joint_state(stamp + k * 10**6))
    assert sent == [] and observer.filter.accepted == 0  # inactive: nothing estimated
    assert m.change('disturbance_observer', Transition.TRANSITION_ACTIVATE)
    for k in range(5, 10):
        observer._on_joint_state(joint_state(stamp + k * 10**6))
    assert len(sent) == 5 and observer.filter.accepted == 5


class Clock(VirtualClock):
    """The virtual clock, also for the diagnostics timer (the manager spins the node)."""

    def to_msg(self) -> Any:
        from builtin_interfaces.msg import Time

        return Time(sec=self.ns // 10**9, nanosec=self.ns % 10**9)


def _cycle(controller: Any, clock: VirtualClock, sent: list[np.ndarray],
           fz: float = -25.0) -> None:
    """One cycle of a position-controlled arm that tracks the last command exactly."""
    stamp = clock.tick()
    controller._on_wrench(wrench(stamp, fz))
    controller._on_joint_state(joint_state(stamp, sent[-1] if sent else Q_TEST))


def test_controller_commands_when_active_holds_inactive_and_resumes_bumpless(
        nodes: tuple[Any, Any, Manager]) -> None:
    """Inactive before the first activation: no command; after one: the last one, held.

    The tool presses with 25 N against a desired 30 N, so the active loop moves the command
    every cycle; inactive, the command is the held one, ``~/state`` says disabled/inactive
    and the reference time stops; re-activated after 0.5 s (longer than
    ``supervision.reengage_after_s``) the controller re-engages from the measured pose (the
    arm tracks its command, so: the held one): the first command steps no more than an
    active cycle moved it.
    """
    _, controller, m = nodes
    assert m.change('hsmic_controller', Transition.TRANSITION_CONFIGURE)
    states, sent = record(controller)
    clock = Clock(controller)
    for _ in range(20):
        _cycle(controller, clock, sent)
    assert sent == [] and states == []  # never active: nothing to hold, nothing commanded
    assert m.change('hsmic_controller', Transition.TRANSITION_ACTIVATE)
    for _ in range(200):
        _cycle(controller, clock, sent)
    assert {s[13] for s in states[-100:]} == {PHASE_CODES['active']}
    active_step = np.abs(sent[-1] - sent[-2]).max()
    assert active_step > 1e-9  # the force loop moves the command
    n_active = len(sent)
    assert m.change('hsmic_controller', Transition.TRANSITION_DEACTIVATE)
    for _ in range(500):
        _cycle(controller, clock, sent)
    held = sent[n_active:]
    assert len(held) == 500  # still published every cycle (a lockstep bridge keeps going)
    for cmd in held:
        np.testing.assert_array_equal(cmd, sent[n_active - 1])
    assert {(s[13], s[14]) for s in states[n_active:]} == {
        (PHASE_CODES['disabled'], REASON_CODES['inactive'])}
    held_tau = {s[15] for s in states[n_active:]}
    assert len(held_tau) == 1  # the reference time stopped (at the hold's first cycle)
    assert abs(held_tau.pop() - states[n_active - 1][15]) <= 1.5e-3
    assert m.change('hsmic_controller', Transition.TRANSITION_ACTIVATE)
    for _ in range(50):
        _cycle(controller, clock, sent)
    resumed = sent[n_active + 500:]
    first_step = np.abs(resumed[0] - held[-1]).max()
    assert first_step <= active_step + 1e-12, (first_step, active_step)
    steps = np.abs(np.diff(np.array([held[-1], *resumed]), axis=0)).max()
    assert steps <= 10 * active_step  # no catch-up jump while the loop re-engages
    assert states[-1][13] in (PHASE_CODES['ramp'], PHASE_CODES['active'])
    assert states[-1][15] > states[n_active - 1][15]  # the reference time goes on


def test_shutdown_on_process_stop_from_any_state(context: Any) -> None:
    node = managed(HsmicControllerNode)(context=context)
    try:
        node.trigger_configure()
        node.trigger_activate()
        node.on_process_stop()  # what run_nodes calls on SIGINT/SIGTERM
        assert node.lifecycle_state == 'finalized' and not node.active
        node.on_process_stop()  # a second stop does nothing
        assert node.lifecycle_state == 'finalized'
    finally:
        node.destroy_node()


def test_managed_flag_before_the_ros_arguments_only() -> None:
    assert is_managed(['hsmic_controller', '--managed', '--ros-args', '-p', 'a:=1'])
    assert not is_managed(['hsmic_controller', '--ros-args', '-p', 'a:=1'])
    assert not is_managed(['hsmic_controller', '--ros-args', '--managed'])
    assert is_managed(['x', '--managed'])


@pytest.mark.ros
def test_dobhsmic_run_managed_drives_the_nodes_to_active_and_they_command() -> None:
    """``dobhsmic run --managed``: lifecycle nodes configured and activated by the bring-up.

    The lockstep bridge runs 1.5 s of sim time; it finishes only if the controller answers
    every cycle, and its summary counts the commands.
    """
    import re

    from dobhsmic.tools.bringup import BringUp

    up = BringUp(mode='lockstep', managed=True, output=None,
                 overrides={'servo_bridge': {'duration_s': 1.5}})
    up.start()
    try:
        finished = up.wait(timeout_s=120.0)
    finally:
        codes = up.stop(grace_s=10.0)
    assert up.lifecycle_error is None, {n: lines[-15:] for n, lines in up.lines.items()}
    text = {n: '\n'.join(lines) for n, lines in up.lines.items()}
    assert finished and codes == {n: 0 for n in codes}, text
    for node in ('disturbance_observer', 'hsmic_controller'):
        assert 'configured (inactive)' in text[node] and 'activated:' in text[node], text[node]
    match = re.search(r'after (\d+) cycles: (\d+) commands', text['servo_bridge'])
    assert match is not None, text['servo_bridge'][-2000:]
    assert int(match.group(2)) >= 0.9 * int(match.group(1)) > 0
