"""dobhsmic.tools.calibrate: the free-space calibration over ROS equals the in-process one.

The simulated arm (``servo_bridge``, lockstep) is the driver; the procedure commands it over
``/forward_position_controller/commands`` and reads ``/joint_states``. In lockstep the run is
deterministic, so the table from the topics equals the table of the same procedure on the
same simulator in process (the "same code" the simulation harness runs).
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


def _args(out: Path) -> argparse.Namespace:
    from dobhsmic.tools.calibrate import build_parser
    return build_parser().parse_args([
        '--model-file', 'description/rb03a1_like_nominal_paper_like.urdf',
        '--description-timeout', '0', '--length', '0.02', '--speed', '0.01', '--blend', '0.3',
        '--workspace', '0.0', '-0.5', '0.1', '0.8', '0.5', '0.6', '--timeout', '20',
        '--out', str(out)])


def _in_process_table(args: argparse.Namespace) -> Any:
    """The same procedure on the bridge's simulator, without ROS."""
    from dobhsmic.core.calibration_procedure import (
        CalibrationSettings,
        converged_ik,
        run_free_space_calibration,
    )
    from dobhsmic.core.friction import FrictionModel
    from dobhsmic.core.identification.limits import MotionLimits, WorkspaceBox
    from dobhsmic.core.ik import IKConfig, IKSolver
    from dobhsmic.core.robot_model import build_robot_model
    from dobhsmic.core.trajectory import LinearSegment
    from sim_bridge.simulator import SimulatedRobot
    from sim_experiments.identification_robot import SimJointRobot
    from sim_experiments.loading import load_scenario
    from sim_experiments.world import build_world, scenario_profile

    scenario = load_scenario('exp3')
    profile = scenario_profile(scenario)
    world, q0 = build_world(scenario, profile)
    sim = SimulatedRobot(world, profile, seed=scenario.seed, q_initial=q0)
    robot = SimJointRobot(sim)
    model = build_robot_model(args.model_file)
    dyn = model.dynamics()
    start = dyn.frame_pose(robot.read().q_rad)
    end = start.copy()
    end[0, 3] += args.length
    path = LinearSegment(start, end, speed_m_s=args.speed, blend_s=args.blend)
    friction = FrictionModel(viscous_nm_s_rad=model.viscous_nm_s_rad,
                             coulomb_nm=model.coulomb_nm)
    box = WorkspaceBox(tuple(args.workspace[:3]), tuple(args.workspace[3:]), ('tool0',))
    solve = converged_ik(IKSolver(model.dynamics(), IKConfig(max_iterations=20)))
    return run_free_space_calibration(robot, dyn, path, robot.read().q_rad, solve, friction,
                                      CalibrationSettings(), MotionLimits(workspace=box))


def test_calibration_over_topics_equals_in_process(tmp_path: Path, context: Any) -> None:
    from rclpy.node import Node

    from dobhsmic.core.observer import TorqueCompensation
    from dobhsmic.tools.calibrate import calibrate

    args = _args(tmp_path / 'table.npz')
    env = dict(os.environ)
    bridge = subprocess.Popen(
        [sys.executable, '-m', 'sim_bridge.servo_bridge_node', '--ros-args', '-p',
         'scenario:=exp3', '-p', 'min_subscribers:=1', '-p', 'lockstep_timeout_s:=5.0',
         '-p', 'startup_timeout_s:=60.0'], cwd=ROOT, env=env, stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT, text=True)
    node = Node('calibrate_test', context=context)
    try:
        info = calibrate(args, node)
    finally:
        node.destroy_node()
        bridge.terminate()
        output = bridge.communicate(timeout=90)[0]
    assert info['max_force_estimate_n'] < args.force_limit, output[-2000:]
    over_ros = TorqueCompensation.load(info['table'])
    local = _in_process_table(args).compensation
    np.testing.assert_allclose(over_ros.q_samples_rad, local.q_samples_rad, atol=1e-12)
    np.testing.assert_allclose(over_ros.tau_nm, local.tau_nm, atol=1e-9)
