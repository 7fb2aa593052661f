"""Launch the simulated cell: servo_bridge + disturbance_observer + hsmic_controller.

Usage on a Jazzy install (``colcon build`` then ``source install/setup.bash``)::

    ros2 launch dobhsmic sim.launch.py
    ros2 launch dobhsmic sim.launch.py mode:=realtime scenario:=exp3 wrench_source:=sensor
    ros2 launch dobhsmic sim.launch.py managed:=true
    ros2 launch dobhsmic sim.launch.py composed:=true   # the three nodes in one process

Each node loads ``config/<node>.yaml`` from the package share directory, as ``dobhsmic run``
does. The controller runs on the bridge's ``/clock`` (``use_sim_time``: its input-age checks
are in sim time); the bridge stamps sim time itself and the observer stamps its output with the
joint state's stamp, so neither needs ``/clock`` (as ``dobhsmic run``). In lockstep the
controller matches the observer wrench to the joint state of the same stamp. With
``wrench_source:=sensor`` the controller subscribes ``/ft_sensor/wrench`` and transforms it to
``tool0`` by eq. 12 (experiment 2); its ``wrench_topic`` parameter overrides the topic.

With ``managed:=true`` the observer and the controller start as lifecycle nodes
(``--managed``, :mod:`dobhsmic.nodes.lifecycle`); a ``lifecycle_manager`` process (``python -m
dobhsmic.tools.lifecycle_manager``, as ``dobhsmic run --managed`` does in a thread) configures
both, then activates them, and exits (``ros2 lifecycle get /hsmic_controller`` shows the
state; ``ros2 lifecycle set /hsmic_controller deactivate`` holds the arm, ``activate``
resumes). On Ctrl-C each node runs its shutdown transition. A process, not launch_ros'
``ChangeState`` events: a Ctrl-C while such a request was pending made ``ros2 launch`` exit 1
(``cannot use Destroyable because destruction was requested``, launch_ros 0.26.6).
``composed:=true`` runs the nodes in one ``dobhsmic_container`` process on one executor
(:mod:`dobhsmic.nodes.container`, as ``dobhsmic run --composed``) with the same parameter
files and settings, each targeted at its node (``-p NODE:PARAM:=VALUE``).

Every process starts through :func:`dobhsmic.stop.exec_prefix` (SIGINT/SIGTERM blocked across
the exec until the entry point's stop handlers are installed, as ``dobhsmic run`` starts its
nodes): a Ctrl-C during a node's start-up is handled (exit 0), not a ``KeyboardInterrupt``
traceback or a death by the signal. ``exec_name`` keeps the ``[servo_bridge-1]`` labels.
Each gets ``DOBHSMIC_PARENT_PID`` (this launch process): it stops with SIGTERM from the kernel
when ``ros2 launch`` dies (``ros2 launch`` answers SIGTERM by exiting at once and leaving its
processes behind, as it logs; Ctrl-C/SIGINT stops them in order).

``launch`` is imported only inside :func:`generate_launch_description`, so this file can be
imported (and checked) on machines without ``launch`` installed.
"""

from __future__ import annotations

import os
import shlex
import sys
from typing import Any

PACKAGE = 'dobhsmic'
EXECUTABLES = {
    'servo_bridge': 'servo_bridge',
    'disturbance_observer': 'disturbance_observer',
    'hsmic_controller': 'hsmic_controller',
}
"""Each node's executable (separate processes, the default)."""
CONTAINER_EXECUTABLE = 'dobhsmic_container'
"""The composed process's executable (``composed:=true``)."""
MANAGED_NODES = ('disturbance_observer', 'hsmic_controller')
"""Nodes started as lifecycle nodes with ``managed:=true`` (in activation order)."""
LIFECYCLE_MANAGER_MODULE = 'dobhsmic.tools.lifecycle_manager'
"""Run as ``python -m`` with ``managed:=true``: configures, then activates the nodes."""
PARAM_FILES = {
    'servo_bridge': 'servo_bridge.yaml',
    'disturbance_observer': 'observer.yaml',
    'hsmic_controller': 'controller.yaml',
}


def node_settings(mode: str, scenario: str, wrench_source: str) -> dict[str, dict[str, Any]]:
    """The launch arguments as parameters of each node (on top of its parameter file).

    The bridge stamps sim time and publishes ``/clock`` in both modes; only the controller
    reads the clock (``dobhsmic.tools.bringup.SIM_TIME_NODES``).
    """
    input_sync = 'exact' if mode == 'lockstep' else 'latest'
    return {
        'servo_bridge': {'mode': mode, 'scenario': scenario},
        'disturbance_observer': {'input_sync': input_sync},
        'hsmic_controller': {'use_sim_time': True, 'input_sync': input_sync,
                             'wrench_source': wrench_source},
    }


def generate_launch_description() -> Any:
    """Return the LaunchDescription of the three nodes (separate or composed)."""
    from launch.actions import DeclareLaunchArgument, OpaqueFunction

    from launch import LaunchDescription  # type: ignore[attr-defined]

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
        DeclareLaunchArgument('composed', default_value='false',
                              description='run the nodes in one process on one executor'),
        OpaqueFunction(function=_node_actions),
    ])


def _node_actions(context: Any) -> list[Any]:
    """The node processes for the launch arguments' values."""
    from ament_index_python.packages import get_package_share_directory
    from launch_ros.actions import Node

    from dobhsmic.stop import PARENT_PID_ENV, exec_prefix
    from dobhsmic.tools.bringup import COMPONENTS

    def arg(name: str) -> str:
        return str(context.launch_configurations[name])

    share = get_package_share_directory(PACKAGE)
    config = {name: os.path.join(share, 'config', f) for name, f in PARAM_FILES.items()}
    settings = node_settings(arg('mode'), arg('scenario'), arg('wrench_source'))
    names = [n for n in PARAM_FILES
             if n != 'disturbance_observer' or arg('start_observer').lower() == 'true']
    process = {'output': 'screen', 'emulate_tty': True,
               'additional_env': {PARENT_PID_ENV: str(os.getpid())},  # stop.exit_with_parent
               'prefix': shlex.join(exec_prefix())}
    managed = arg('managed').lower() in ('true', '1')
    if arg('composed').lower() in ('true', '1'):
        if managed:
            raise RuntimeError('managed:=true: expected separate processes, got composed:=true '
                               '(a composed process runs its nodes unmanaged)')
        ros_arguments: list[str] = []
        for name in names:
            ros_arguments += ['--params-file', config[name]]
        for name in names:
            for key, value in settings[name].items():
                ros_arguments += ['-p', f'{name}:{key}:={_param_text(value)}']
        return [Node(package=PACKAGE, executable=CONTAINER_EXECUTABLE,
                     exec_name=CONTAINER_EXECUTABLE, **process,
                     arguments=[f'{n}={COMPONENTS[n]}' for n in names],
                     ros_arguments=ros_arguments)]
    actions: list[Any] = []
    for name in names:
        lifecycle = managed and name in MANAGED_NODES
        actions.append(Node(package=PACKAGE, executable=EXECUTABLES[name], name=name,
                            exec_name=name, arguments=['--managed'] if lifecycle else [],
                            parameters=[config[name], settings[name]], **process))
    if managed:
        actions.append(_lifecycle_manager([n for n in MANAGED_NODES if n in names], process))
    return actions


def _lifecycle_manager(nodes: list[str], process: dict[str, Any]) -> Any:
    """The ``lifecycle_manager`` process: configures, then activates ``nodes``, then exits."""
    from launch.actions import ExecuteProcess

    return ExecuteProcess(cmd=[sys.executable, '-m', LIFECYCLE_MANAGER_MODULE, ','.join(nodes)],
                          name='lifecycle_manager', **process)


def _param_text(value: Any) -> str:
    """A parameter value as ``-p`` text (YAML)."""
    if isinstance(value, bool):
        return 'true' if value else 'false'
    return str(value)
