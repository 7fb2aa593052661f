"""dobhsmic.tools.compensate: the iterative compensation over ROS equals the in-process one.

The simulated arm (``servo_bridge``, lockstep) is the driver and a ``disturbance_observer``
node the observer; the tool commands the arm over ``/forward_position_controller/commands``,
reads ``/joint_states``, the observer's wrench and the F/T sensor, and loads each new table
into the observer node through its ``compensation_file`` parameter (hot reload). In lockstep
the run is deterministic, so one correction over the topics (two passes, the moves back to
the start between them) gives the same recordings and table as the same core procedure on
the same simulator in process.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml

pytestmark = pytest.mark.ros

SHORT = ['motion.length_m=0.02', 'timing.engage_delay_s=0.3', 'timing.ramp_s=0.6',
         'timing.window_start_s=1.5']
MOVES = {'lift_m': 0.003, 'move_speed_m_s': 0.03, 'move_blend_s': 0.2, 'settle_s': 0.2}
TOOL_ARGS = ['--iterations', '1', '--lift', '0.003', '--move-speed', '0.03', '--move-blend',
             '0.2', '--move-settle', '0.2', '--settle', '1.0', '--window-start', '1.5',
             '--timeout', '60']


def _in_process(scenario: Any) -> Any:
    from dobhsmic.core.compensation_procedure import (
        CompensationSettings,
        run_iterative_compensation,
    )
    from dobhsmic.core.contact_pass import ContactPassSettings
    from sim_experiments.models import model_dynamics
    from sim_experiments.procedure_setup import contact_runner

    settings = ContactPassSettings(desired_force_n=scenario.controller.desired_force_n,
                                   window_start_s=1.5, **MOVES)
    proc = contact_runner(scenario, settings=settings)
    return run_iterative_compensation(proc.runner, model_dynamics(scenario),
                                      CompensationSettings(iterations=1, settle_s=1.0))


def _start_nodes(scenario: Any, tmp: Path) -> Any:
    from dobhsmic.tools.bringup import BringUp
    from sim_experiments.ros_run import scenario_node_parameters

    params = scenario_node_parameters(scenario)
    data = scenario.to_dict()
    data.pop('source_file', None)
    (tmp / 'scenario.yaml').write_text(yaml.safe_dump(data, sort_keys=False))
    # Lockstep waits for the tool between its passes (table, planning): a long timeout.
    bridge = dict(params['servo_bridge'], scenario=str(tmp / 'scenario.yaml'), duration_s=0.0,
                  min_subscribers=2, lockstep_timeout_s=120.0)
    (tmp / 'controller.yaml').write_text(yaml.safe_dump(
        {'hsmic_controller': {'ros__parameters': params['hsmic_controller']}}))
    up = BringUp(mode='lockstep', nodes=('servo_bridge', 'disturbance_observer'),
                 overrides={'servo_bridge': bridge,
                            'disturbance_observer': params['disturbance_observer']},
                 output=None)
    up.start()
    return up


def test_compensation_over_topics_equals_in_process(tmp_path: Path, context: Any) -> None:
    from rclpy.node import Node

    from dobhsmic.core.observer import TorqueCompensation
    from dobhsmic.tools.compensate import build_parser, compensate
    from sim_experiments.loading import load_scenario

    scenario = load_scenario('exp3', SHORT)
    up = _start_nodes(scenario, tmp_path)
    args = build_parser().parse_args(['--controller-params', str(tmp_path / 'controller.yaml'),
                                      '--out', str(tmp_path / 'table.npz'), *TOOL_ARGS])
    node = Node('compensate_test', context=context)
    try:
        info = compensate(args, node)
    finally:
        node.destroy_node()
        up.stop(grace_s=3.0)
    bridge_log = '\n'.join(up.lines['servo_bridge'])
    observer_log = '\n'.join(up.lines['disturbance_observer'])
    assert 'no command for cycle' not in bridge_log, bridge_log[-2000:]
    assert 'table_iter1.npz loaded' in observer_log, observer_log[-2000:]
    assert any('compensation_file' in line and '(loaded)' in line for line in info['log'])

    local = _in_process(scenario)
    over_ros = info['passes']
    assert len(over_ros) == len(local.passes) == 2
    for a, b in zip(over_ros, local.passes):
        np.testing.assert_array_equal(a.t_s, b.t_s)
        np.testing.assert_allclose(a.q_rad, b.q_rad, atol=1e-12)
        np.testing.assert_allclose(a.wrench_observer_tool0, b.wrench_observer_tool0, atol=1e-9)
        np.testing.assert_allclose(a.wrench_sensor_tool0, b.wrench_sensor_tool0, atol=1e-9)
    # The second pass starts where the first did (the moves brought the arm back).
    np.testing.assert_allclose(over_ros[1].q_rad[0], over_ros[0].q_rad[0], atol=2e-3)
    table = TorqueCompensation.load(info['table'])
    np.testing.assert_allclose(table.q_samples_rad, local.table.q_samples_rad, atol=1e-12)
    np.testing.assert_allclose(table.tau_nm, local.table.tau_nm, atol=1e-9)
