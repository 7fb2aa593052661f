"""dobhsmic.tools.identify: the identification over ROS equals the in-process one, and refuses.

The simulated arm (``servo_bridge``, lockstep, started at the identification's base
configuration 0.15 m above the workpiece) is the driver; the procedure commands it over
``/forward_position_controller/commands`` and reads ``/joint_states``. First a plan whose
tool would leave a tight workspace box is refused before anything moves; then a short
procedure (joint 2's friction sweep at three speeds, a 5 s excitation: about 17 s of
simulated time) runs. In lockstep the run is deterministic, so the identified model from
the topics equals the one of the same procedure on the same simulator in process (the
refused plan moved nothing, or the two would differ). One robot adapter serves both
attempts: the lockstep bridge sends its initial state once, to the subscribers it has.
"""

import argparse
import os
from pathlib import Path
import subprocess
import sys
from typing import Any

import numpy as np
import pytest

pytestmark = pytest.mark.ros

ROOT = Path(__file__).resolve().parents[1]
NOMINAL = 'description/rb03a1_like_nominal_paper_like.urdf'
PROCEDURE = ['joints=[1]', 'sweep.speeds_rad_s=[0.005, 0.02, 0.06]', 'sweep.min_steady_s=1.0',
             'sweep.max_steady_s=1.0', 'excitation.periods=1', 'excitation.period_s=3.0',
             'excitation.ramp_s=1.0', 'excitation.candidates=3', 'excitation.harmonics=3']
COULOMB = (1.1, 1.4, 0.7, 0.2, 0.2, 0.1)
VISCOUS = (2.0, 2.0, 1.2, 0.3, 0.25, 0.15)
JOINTS = tuple(f'joint_{i}' for i in range(1, 7))


def _args(out: Path, extra: list[str] | None = None) -> argparse.Namespace:
    from dobhsmic.tools.identify import build_parser

    sets = [x for item in PROCEDURE for x in ('--set', item)]
    return build_parser().parse_args(
        ['--model-file', NOMINAL, '--description-timeout', '0', '--timeout', '60',
         '--coulomb', *map(str, COULOMB), '--viscous', *map(str, VISCOUS),
         '--out', str(out), *sets, *(extra or [])])


def _base_configuration(scenario: Any, profile: Any) -> np.ndarray:
    from sim_bridge.world import WorldConfig, build_world
    from sim_experiments.identification_run import base_configuration

    world = build_world(WorldConfig(workpiece=None, arm=scenario.arm), profile)
    return np.asarray(base_configuration(world)[0])


def _in_process(args: argparse.Namespace, q_base: np.ndarray) -> Any:
    """The same procedure on the bridge's simulator, without ROS."""
    from dataclasses import replace

    from dobhsmic.core.friction import FrictionModel
    from dobhsmic.core.identification.settings import settings_from_overrides
    from dobhsmic.core.robot_model import build_robot_model
    from dobhsmic.tools.identify import identify_robot, workspace_box
    from sim_bridge.simulator import SimulatedRobot
    from sim_experiments.identification_robot import SimJointRobot
    from sim_experiments.loading import load_scenario
    from sim_experiments.world import build_world, scenario_profile

    scenario = load_scenario('exp3')
    profile = scenario_profile(scenario)
    world, _ = build_world(scenario, profile)
    robot = SimJointRobot(SimulatedRobot(world, profile, seed=scenario.seed, q_initial=q_base))
    model = build_robot_model(args.model_file)
    dyn = model.dynamics()
    box = workspace_box(args, dyn.frame_pose(robot.read().q_rad)[:3, 3], model.tool_frame)
    settings = settings_from_overrides(args.overrides)
    settings = replace(settings, limits=replace(settings.limits, workspace=box))
    friction = FrictionModel(viscous_nm_s_rad=args.viscous, coulomb_nm=args.coulomb)
    return identify_robot(robot, dyn, friction, settings)


def test_identification_over_topics_refuses_then_equals_in_process(tmp_path: Path,
                                                                   context: Any) -> None:
    from rclpy.node import Node

    from dobhsmic.core.identification.errors import PlanningError
    from dobhsmic.core.identification.model_file import IdentifiedModel
    from dobhsmic.tools.identify import identify_over_ros
    from dobhsmic.tools.ros_joint_robot import RosJointRobot
    from sim_experiments.loading import load_scenario
    from sim_experiments.world import scenario_profile

    scenario = load_scenario('exp3')
    q_base = _base_configuration(scenario, scenario_profile(scenario))
    q_param = '[' + ', '.join(f'{v:.17g}' for v in q_base) + ']'
    args = _args(tmp_path / 'identified.yaml')
    bridge = subprocess.Popen(
        [sys.executable, '-m', 'sim_bridge.servo_bridge_node', '--ros-args', '-p',
         'scenario:=exp3', '-p', f'q_initial:={q_param}', '-p', 'min_subscribers:=1', '-p',
         'lockstep_timeout_s:=5.0', '-p', 'startup_timeout_s:=60.0'], cwd=ROOT,
        env=dict(os.environ), stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    node = Node('identify_test', context=context)
    robot = RosJointRobot(node, JOINTS, period_s=args.period, timeout_s=args.timeout)
    try:
        tight = _args(tmp_path / 'refused.yaml', ['--clearance', '0.005'])
        with pytest.raises(PlanningError, match='workspace'):
            identify_over_ros(tight, node, robot)
        result = identify_over_ros(args, node, robot)
    finally:
        robot.close()
        node.destroy_node()
        bridge.terminate()
        output = bridge.communicate(timeout=90)[0]
    assert not (tmp_path / 'refused.yaml').exists()
    over_ros = IdentifiedModel.load(result['path'])
    local = _in_process(args, q_base)
    assert over_ros.friction_laws == local.friction_laws, output[-2000:]
    for name in ('coulomb_nm', 'static_nm', 'stribeck_velocity_rad_s', 'viscous_nm_s_rad'):
        np.testing.assert_allclose(getattr(over_ros.friction, name),
                                   getattr(local.friction, name), rtol=1e-6, err_msg=name)
    np.testing.assert_allclose(over_ros.ripple.amplitude_nm, local.ripple.amplitude_nm,
                               rtol=1e-6, atol=1e-9)
    np.testing.assert_allclose(over_ros.base_values, local.base_values, rtol=1e-6, atol=1e-9)
    np.testing.assert_allclose(over_ros.parameters, local.parameters, rtol=1e-6, atol=1e-9)
    assert over_ros.info['recorded_s'] == pytest.approx(local.info['recorded_s'])
    # joint 2 swept (eq. 2 or Stribeck chosen by the data), the others keep the given law
    assert over_ros.friction_laws[1] in ('eq2', 'stribeck')
    assert over_ros.friction_laws[:1] + over_ros.friction_laws[2:] == ('prior',) * 5
    others = [0, 2, 3, 4, 5]
    np.testing.assert_allclose(over_ros.friction.coulomb_nm[others],
                               np.array(COULOMB)[others])
    np.testing.assert_allclose(over_ros.friction.viscous_nm_s_rad[others],
                               np.array(VISCOUS)[others])
    assert over_ros.ripple_order[1] == 6          # the simulated drives' ripple order
    from dobhsmic.core.robot_model import build_robot_model
    model = build_robot_model(NOMINAL)
    # the default box: the tool may go --clearance below its start height, no lower
    z_start = model.dynamics().frame_pose(q_base)[2, 3]
    assert over_ros.info['workspace_lower_m'][2] == pytest.approx(z_start - args.clearance)
