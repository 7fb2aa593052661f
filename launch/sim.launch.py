"""Launch the simulated cell: servo_bridge + disturbance_observer + hsmic_controller.

Usage on a Jazzy install (``colcon build`` then ``source install/setup.bash``)::

    ros2 launch dobhsmic sim.launch.py
    ros2 launch dobhsmic sim.launch.py mode:=realtime scenario:=exp3 wrench_source:=sensor
    ros2 launch dobhsmic sim.launch.py managed:=true

Each node loads ``config/<node>.yaml`` from the package share directory, as ``dobhsmic run``
does. The controller runs on the bridge's ``/clock`` (``use_sim_time``: its input-age checks
are in sim time); the bridge stamps sim time itself and the observer stamps its output with the
joint state's stamp, so neither needs ``/clock`` (as ``dobhsmic run``). In lockstep the
controller matches the observer wrench to the joint state of the same stamp. With
``wrench_source:=sensor`` the controller subscribes ``/ft_sensor/wrench`` and transforms it to
``tool0`` by eq. 12 (experiment 2); its ``wrench_topic`` parameter overrides the topic.

With ``managed:=true`` the observer and the controller start as lifecycle nodes
(``--managed``, :mod:`dobhsmic.nodes.lifecycle`); launch configures each and activates it once
it is inactive (``ros2 lifecycle get /hsmic_controller`` shows the state; ``ros2 lifecycle set
/hsmic_controller deactivate`` holds the arm, ``activate`` resumes). On Ctrl-C each runs its
shutdown transition.

Each node gets ``DOBHSMIC_PARENT_PID`` (this launch process): it stops with SIGTERM from the
kernel when ``ros2 launch`` dies. (``ros2 launch`` answers SIGTERM by exiting at once and
leaving its processes behind, as it logs; Ctrl-C/SIGINT stops them in order.)

``launch`` is imported only inside :func:`generate_launch_description`, so this file can be
imported (and checked) on machines without ``launch`` installed.
"""

from __future__ import annotations

import os
from typing import Any

PACKAGE = 'dobhsmic'
PARAM_FILES = {
    'servo_bridge': 'servo_bridge.yaml',
    'disturbance_observer': 'observer.yaml',
    'hsmic_controller': 'controller.yaml',
}


def generate_launch_description() -> Any:
    """Return the LaunchDescription of the three nodes."""
    from ament_index_python.packages import get_package_share_directory
    from launch.actions import DeclareLaunchArgument
    from launch.substitutions import LaunchConfiguration, PythonExpression
    from launch_ros.actions import Node

    from dobhsmic.stop import PARENT_PID_ENV
    from launch import LaunchDescription  # type: ignore[attr-defined]

    share = get_package_share_directory(PACKAGE)
    config = {name: os.path.join(share, 'config', f) for name, f in PARAM_FILES.items()}
    mode = LaunchConfiguration('mode')
    input_sync = PythonExpression(["'exact' if '", mode, "' == 'lockstep' else 'latest'"])
    wrench_source = LaunchConfiguration('wrench_source')
    # The bridge stamps sim time and publishes /clock in both modes; only the controller
    # reads the clock (dobhsmic.tools.bringup.SIM_TIME_NODES).
    sim_time = {'use_sim_time': True}
    env = {PARENT_PID_ENV: str(os.getpid())}  # dobhsmic.stop.exit_with_parent
    return LaunchDescription([
        DeclareLaunchArgument('mode', default_value='lockstep',
                              description='servo bridge mode: lockstep or realtime'),
        DeclareLaunchArgument('scenario', default_value='exp3',
                              description='scenario name or file for the servo bridge'),
        DeclareLaunchArgument('wrench_source', default_value='observer',
                              description='controller force input: observer or sensor'),
        DeclareLaunchArgument('start_observer', default_value='true',
                              description='start the disturbance_observer node'),
        DeclareLaunchArgument('managed', default_value='false',
                              description='observer and controller as lifecycle nodes, '
                              'configured and activated by launch'),
        Node(package=PACKAGE, executable='servo_bridge', name='servo_bridge',
             output='screen', emulate_tty=True, additional_env=env,
             parameters=[config['servo_bridge'],
                         {'mode': mode, 'scenario': LaunchConfiguration('scenario')}]),
        *_managed_or_not(executable='disturbance_observer', env=env,
                         condition=LaunchConfiguration('start_observer'),
                         parameters=[config['disturbance_observer']]),
        *_managed_or_not(executable='hsmic_controller', env=env, condition=None,
                         parameters=[config['hsmic_controller'], sim_time,
                                     {'input_sync': input_sync,
                                      'wrench_source': wrench_source}]),
    ])


def _managed_or_not(*, executable: str, env: dict[str, str], condition: Any,
                    parameters: list[Any]) -> list[Any]:
    """The node twice: plain unless ``managed``, lifecycle (driven to active) if it is."""
    from launch.actions import EmitEvent, RegisterEventHandler
    from launch.conditions import IfCondition
    from launch.events import matches_action
    from launch.substitutions import LaunchConfiguration, PythonExpression
    from launch_ros.actions import LifecycleNode, Node
    from launch_ros.event_handlers import OnStateTransition
    from launch_ros.events.lifecycle import ChangeState
    from lifecycle_msgs.msg import Transition

    managed = LaunchConfiguration('managed')
    start = 'true' if condition is None else condition
    yes = ".lower() in ('true', '1')"
    plain_if = PythonExpression(["'", start, "'", yes, " and not '", managed, "'", yes])
    managed_if = PythonExpression(["'", start, "'", yes, " and '", managed, "'", yes])
    common = {'package': PACKAGE, 'executable': executable, 'name': executable,
              'output': 'screen', 'emulate_tty': True, 'additional_env': env,
              'parameters': parameters}
    plain = Node(condition=IfCondition(plain_if), **common)
    node = LifecycleNode(namespace='', arguments=['--managed'],
                         condition=IfCondition(managed_if), **common)

    def change(transition: int) -> Any:
        return EmitEvent(event=ChangeState(lifecycle_node_matcher=matches_action(node),
                                           transition_id=transition),
                         condition=IfCondition(managed_if))

    activate = RegisterEventHandler(OnStateTransition(
        target_lifecycle_node=node, start_state='configuring', goal_state='inactive',
        entities=[change(Transition.TRANSITION_ACTIVATE)]), condition=IfCondition(managed_if))
    return [plain, node, activate, change(Transition.TRANSITION_CONFIGURE)]
