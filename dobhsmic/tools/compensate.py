r"""``python -m dobhsmic.tools.compensate``: the paper's iterative compensation over ROS.

The paper's steps 1-3 (section 6.2.4) against any robot with a ros2_control driver, a
running ``disturbance_observer`` node and an F/T sensor mounted for the procedure. Put the
tool at the start of the contact path, stop the force controller (this tool commands the
robot), then run::

    python -m dobhsmic.tools.compensate --controller-params config/controller.yaml \\
        --path planned_path.npz --iterations 8 --out exp4_compensation.npz \\
        --workspace 0.2 -0.3 0.1 0.6 0.3 0.5 --force-limit 50

The procedure is :func:`dobhsmic.core.compensation_procedure.run_iterative_compensation`
with :class:`dobhsmic.core.contact_pass.RobotContactRunner`, the same code the simulation
harness runs in process: each pass runs the path with the controller pipeline the
``hsmic_controller`` node builds from the same parameters (``--controller-params``, the
node's parameter file, and ``--set KEY=VALUE``), fed by the observer node's wrench; the
F/T sensor is recorded and used offline; after each pass the correction
``J^T (F_observer - F_sensor_filtered)`` is binned along the path and accumulated, the
table written (``--out`` and ``<out>_iter<k>.npz``) and set as the observer's
``compensation_file`` (hot reload); between passes the tool is lifted, brought back above
the start and lowered to the start configuration.

Safety: the pass (the path solved by the IK) and every move are checked before they run
(joint range minus a margin, speed, acceleration, predicted torque, the ``--workspace`` box);
every sample is checked while moving (joint range, ``--speed-fraction`` of the joint speed
limits, effort, the workspace box, ``--force-limit`` on the sensor and on the observer);
a failed check decelerates to a hold, lifts the tool and ends the procedure (exit code 2).

The path: ``--path FILE`` (:mod:`dobhsmic.core.path_file`: timed poses, or waypoints at a
speed as the simulation's planning run writes them), else the controller parameters'
straight line (``trajectory.*``) from the start pose. The start configuration is the
parameters' ``q_start``, else where the robot stands.
"""

from __future__ import annotations

import argparse
from collections.abc import Sequence
import json
from pathlib import Path
import sys
from typing import Any

import numpy as np
import yaml

from dobhsmic.core.errors import ConfigError, require
from dobhsmic.tools.driver_args import (
    add_driver_arguments,
    add_workspace_argument,
    driver_robot,
    given_workspace_box,
)
from dobhsmic.tools.node_main import run_on_node

START_TOLERANCE_M = 0.005
"""Largest distance of the tool from the path's first pose at the start, m."""


def build_parser() -> argparse.ArgumentParser:
    """The command line of the ROS compensation tool."""
    p = argparse.ArgumentParser(prog='python -m dobhsmic.tools.compensate',
                                description=__doc__.split('\n')[0])
    p.add_argument('--controller-params', default='', help="the hsmic_controller node's "
                   'parameter file (ros2 --params-file form or a flat mapping)')
    p.add_argument('--set', action='append', default=[], metavar='KEY=VALUE',
                   help='override one controller parameter (YAML value)')
    p.add_argument('--description-timeout', type=float, default=0.0,
                   help="wait for /robot_description, s (0: the parameters' model)")
    p.add_argument('--path', default='', help='path file (.npz; default: the straight line)')
    p.add_argument('--iterations', type=int, default=8, help='corrections N (N + 1 passes)')
    p.add_argument('--bins', type=int, default=150, help='bins along the path')
    p.add_argument('--gain', type=float, default=1.0, help='fraction of each correction')
    p.add_argument('--settle', type=float, default=2.0, help='unused start of each pass, s')
    p.add_argument('--initial-table', default='', help='table of the first pass (e.g. the '
                   'free-space calibration)')
    p.add_argument('--hold-after', type=float, default=0.0, help='recorded after the path, s')
    p.add_argument('--window-start', type=float, default=6.0, help='figures window start, s')
    p.add_argument('--lift', type=float, default=0.02, help='height of the moves, m')
    p.add_argument('--move-speed', type=float, default=0.01, help='speed of the moves, m/s')
    p.add_argument('--move-blend', type=float, default=0.5, help='start/stop blend of each '
                   'move, s')
    p.add_argument('--move-settle', type=float, default=0.5, help='hold above the start, s')
    p.add_argument('--force-limit', type=float, default=50.0, help='stop above this |F| of '
                   'the sensor or the observer, N')
    p.add_argument('--speed-fraction', type=float, default=0.5,
                   help='stop above this fraction of the joint speed limits')
    add_workspace_argument(p)
    add_driver_arguments(p, timeout_help='message timeout, s')
    p.add_argument('--observer', default='/disturbance_observer', help='observer node')
    p.add_argument('--observer-topic', default='/disturbance_observer/wrench')
    p.add_argument('--ft-topic', default='/ft_sensor/wrench')
    p.add_argument('--ft-frame', default='ft_sensor', help='F/T sensor frame of the model')
    p.add_argument('--sync', choices=('exact', 'latest'), default='exact',
                   help='wrench per joint state: same stamp (lockstep) or the latest')
    p.add_argument('--out', required=True, help='final table (.npz)')
    return p


def controller_values(params_file: str, overrides: Sequence[str]) -> dict[str, Any]:
    """The controller settings' values of a node parameter file plus ``KEY=VALUE`` overrides.

    The file is the node's ``--params-file`` form (``hsmic_controller: ros__parameters:``)
    or a plain mapping; keys that are no :class:`ControllerSettings` field (node-only
    parameters such as ``input_sync``) are left out.
    """
    from dobhsmic.core.builder import ControllerSettings
    from dobhsmic.core.paths import read_yaml
    from dobhsmic.core.settings import defaults

    values: dict[str, Any] = {}
    if params_file:
        raw = read_yaml(params_file, '--controller-params') or {}
        require(isinstance(raw, dict), ConfigError,
                f'--controller-params: expected a mapping, got {type(raw).__name__}')
        nested = [v['ros__parameters'] for v in raw.values()
                  if isinstance(v, dict) and 'ros__parameters' in v]
        values.update(nested[0] if len(nested) == 1 else raw)
    for item in overrides:
        key, sep, text = item.partition('=')
        require(bool(sep and key.strip()), ConfigError,
                f'--set: expected KEY=VALUE, got {item!r}')
        values[key.strip()] = yaml.safe_load(text)
    names = {k.split('.')[0] for k in defaults(ControllerSettings)}
    return {k: v for k, v in values.items() if str(k).split('.')[0] in names}


def controller_model(args: argparse.Namespace, node: Any) -> tuple[Any, Any, str]:
    """``(ControllerSettings, RobotDynamics, URDF text)`` as the controller node builds them."""
    from dobhsmic.core.builder import ControllerSettings, build_dynamics
    from dobhsmic.core.settings import parse

    settings = parse(ControllerSettings, controller_values(args.controller_params, args.set))
    text = ''
    if args.description_timeout > 0.0:
        from dobhsmic.nodes.robot_description import wait_for_topic_description
        text = wait_for_topic_description(node, args.description_timeout) or ''
    return settings, build_dynamics(settings, text), text


def _reference(args: argparse.Namespace, settings: Any, dynamics: Any, q_start: Any) -> Any:
    """The path file's trajectory, else the parameters' line from the start pose."""
    from dobhsmic.core.builder import build_trajectory
    from dobhsmic.core.path_file import load_path_file

    start = dynamics.frame_pose(q_start)
    if not args.path:
        return build_trajectory(settings.trajectory, start)
    path = load_path_file(args.path, settings.trajectory.blend_s)
    offset = float(np.linalg.norm(path.sample(0.0).pose[:3, 3] - start[:3, 3]))
    require(offset <= START_TOLERANCE_M, ConfigError,
            f'--path: expected the tool within {START_TOLERANCE_M * 1e3:g} mm of the first '
            f'pose, got {offset * 1e3:.2f} mm (move the robot to the start)')
    return path


def _runner(args: argparse.Namespace, model: tuple[Any, Any, str], robot: Any,
            feed: Any) -> Any:
    """The contact runner of the parsed arguments."""
    from dobhsmic.core.builder import build_dynamics, build_pipeline
    from dobhsmic.core.calibration_procedure import converged_ik
    from dobhsmic.core.contact_pass import ContactPassSettings, RobotContactRunner
    from dobhsmic.core.contact_safety import ContactSafety
    from dobhsmic.core.ik import IKConfig, IKSolver

    settings, dyn, text = model
    q_start = np.array(settings.q_start, dtype=np.float64) if settings.q_start else \
        robot.read().q_rad.copy()
    path = _reference(args, settings, dyn, q_start)
    config = settings.controller_config()

    def factory(q0: Any) -> Any:
        return build_pipeline(settings, dyn, q0, trajectory=path, config=config)

    box = given_workspace_box(args.workspace, dyn.tool_frame)
    safety = ContactSafety(force_limit_n=args.force_limit, workspace=box,
                           speed_fraction=args.speed_fraction)
    timing = ContactPassSettings(desired_force_n=settings.desired_force_n,
                                 hold_after_s=args.hold_after, window_start_s=args.window_start,
                                 lift_m=args.lift, move_speed_m_s=args.move_speed,
                                 move_blend_s=args.move_blend, settle_s=args.move_settle)
    solve = converged_ik(IKSolver(build_dynamics(settings, text), IKConfig(max_iterations=20)))
    runner = RobotContactRunner(robot, feed, dyn, path, factory, solve, timing, safety,
                                friction=dyn.nominal_friction, ft=settings.ft_sensor,
                                ft_frame=args.ft_frame, q_start=q_start)
    return runner


def compensate(args: argparse.Namespace, node: Any) -> dict[str, Any]:
    """Run the procedure with the parsed arguments on ``node``; return its figures."""
    from dobhsmic.core.compensation_procedure import run_iterative_compensation
    from dobhsmic.core.observer import TorqueCompensation
    from dobhsmic.tools.ros_force_feed import RosForceFeed

    out = Path(args.out if args.out.endswith('.npz') else args.out + '.npz')
    out.parent.mkdir(parents=True, exist_ok=True)
    log = node.get_logger()
    settings = parse_settings(args)
    model = controller_model(args, node)
    dyn = model[1]
    feed = RosForceFeed(node, table_stem=out.with_suffix(''), observer=args.observer,
                        observer_topic=args.observer_topic, ft_topic=args.ft_topic,
                        sync=args.sync, timeout_s=args.timeout)
    feed.wait_for_publishers(args.timeout)
    robot = driver_robot(node, dyn.joint_names, args)
    feed.attach(robot)
    try:
        runner = _runner(args, model, robot, feed)
        initial = TorqueCompensation.load(args.initial_table) if args.initial_table else None

        def on_table(table: TorqueCompensation, iteration: int) -> None:
            table.save(out)
            log.info(f'correction {iteration}/{settings.iterations}: table written to {out}')

        outcome = run_iterative_compensation(runner, dyn, settings, initial=initial,
                                             on_table=on_table)
        runner.retreat()
    finally:
        robot.close()
    for line in runner.log:
        log.info(line)
    history = [{'iteration': row['iteration'], **row['metrics'].get('pairs', {})}
               for row in outcome.history]
    for row in history:
        log.info(json.dumps(row))
    return {'table': str(out) if outcome.table is not None else None, 'history': history,
            'passes': outcome.passes, 'log': list(runner.log)}


def parse_settings(args: argparse.Namespace) -> Any:
    """The core compensation settings of the command line."""
    from dobhsmic.core.compensation_procedure import CompensationSettings

    return CompensationSettings(iterations=args.iterations, bins=args.bins, gain=args.gain,
                                settle_s=args.settle)


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point: parse, run, exit 0 (done), 2 (refused or stopped by a check)."""
    args = build_parser().parse_args(argv)

    def job(node: Any) -> int:
        info = compensate(args, node)
        node.get_logger().info(f'compensation done: table {info["table"]}')
        return 0

    return run_on_node('dobhsmic_compensate', job, 'compensation not done')


if __name__ == '__main__':
    sys.exit(main())
