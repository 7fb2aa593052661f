"""In-process runner and ROS nodes build from the same settings: compared field by field.

For each scenario, the settings the in-process runner builds from
(:func:`sim_experiments.models.observer_settings`, ``controller_settings``) are compared with
those the ``disturbance_observer`` and ``hsmic_controller`` nodes end up with when started the
way ``dobhsmic experiment --ros`` starts them: the package parameter file plus the overrides
file of :func:`sim_experiments.ros_run.scenario_node_parameters`, through rclpy's own
``--params-file`` parsing and the nodes' schema declaration (in this process, no DDS traffic).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml

rclpy = pytest.importorskip('rclpy')

from dobhsmic.core.settings import flatten  # noqa: E402
from dobhsmic.tools.bringup import BringUp  # noqa: E402
from sim_experiments.loading import load_scenario  # noqa: E402
from sim_experiments.models import controller_settings, observer_settings  # noqa: E402
from sim_experiments.ros_run import scenario_node_parameters  # noqa: E402
from sim_experiments.world import build_world, scenario_profile  # noqa: E402

SCENARIOS = {
    'exp1': ('exp1', []),
    'exp1_sgn_custom_ki': ('exp1', ['observer.sign_velocity_rad_s=0.004',
                                    'observer.k_i=[5, 10, 10, 5, 5, 5]']),
    'exp2_sensor': ('exp2', ['controller.desired_force_n=-60']),
    'exp3_impedance': ('exp3', ['controller.type=impedance', 'motion.blend_s=0.3',
                                'timing.engage_delay_s=1.0']),
    'exp3_sim_tuned_ideal': ('exp3', ['controller.gain_set=sim_tuned', 'profile=ideal',
                                      'observer.gain_set=paper']),
    'exp4': ('exp4', []),
    'exp3_ur5': ('exp3', ['arm=ur5', 'controller.type=hsmic']),
}


def _node(cls: Any, name: str, up: BringUp, tmp: Path) -> Any:
    overrides = tmp / f'{name}_overrides.yaml'
    overrides.write_text(yaml.safe_dump({name: {'ros__parameters': up.node_parameters(name)}}))
    argv = up.command(name, overrides)
    ctx = rclpy.Context()
    rclpy.init(context=ctx, args=argv[argv.index('--ros-args'):])
    return cls(context=ctx), ctx


@pytest.mark.parametrize('case', sorted(SCENARIOS))
def test_runner_and_nodes_build_from_the_same_settings(case: str, tmp_path: Path) -> None:
    from dobhsmic.nodes.disturbance_observer_node import DisturbanceObserverNode
    from dobhsmic.nodes.hsmic_controller_node import HsmicControllerNode

    name, overrides = SCENARIOS[case]
    scenario = load_scenario(name, overrides)
    profile = scenario_profile(scenario)
    _, q0 = build_world(scenario, profile)
    runner_obs = observer_settings(scenario, profile)
    runner_ctrl = controller_settings(scenario)
    up = BringUp(mode='lockstep', overrides=scenario_node_parameters(scenario), output=None)
    nodes = []
    try:
        obs_node, ctx_o = _node(DisturbanceObserverNode, 'disturbance_observer', up, tmp_path)
        nodes.append((obs_node, ctx_o))
        ctrl_node, ctx_c = _node(HsmicControllerNode, 'hsmic_controller', up, tmp_path)
        nodes.append((ctrl_node, ctx_c))
        node_obs = obs_node.params.config.settings
        node_ctrl = ctrl_node.params.config.settings
        assert flatten(node_obs) == flatten(runner_obs)
        runner_flat = flatten(runner_ctrl)
        node_flat = flatten(node_ctrl)
        assert node_flat.pop('q_start') == [float(v) for v in q0]   # the runner passes q0
        assert runner_flat.pop('q_start') == []
        assert node_flat == runner_flat
        # What is built from them agrees as well (gain set, K_I, friction, timing).
        assert ctrl_node.params.config.controller == runner_ctrl.controller_config()
        assert node_obs.gains() == runner_obs.gains()
        np.testing.assert_array_equal(obs_node.observer.config.gains, runner_obs.gains())
        assert ctrl_node.params.values['input_sync'] == 'exact'
    finally:
        for node, ctx in nodes:
            node.destroy_node()
            ctx.try_shutdown()
    if case == 'exp1_sgn_custom_ki':
        assert node_obs.friction.sign_velocity_rad_s == 0.004
        assert node_obs.gains_per_s == (5.0, 10.0, 10.0, 5.0, 5.0, 5.0)
    if case == 'exp2_sensor':
        assert node_ctrl.wrench_source == 'sensor' and ctrl_node.params.config.ft is not None
