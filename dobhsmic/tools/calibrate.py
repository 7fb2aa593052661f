r"""``python -m dobhsmic.tools.calibrate``: the free-space calibration on any robot over ROS.

Put the tool at the start of the contact path (touching, or just above, the workpiece), stop
the force controller, then run::

    python -m dobhsmic.tools.calibrate --arm ur5 --direction 1 0 0 --length 0.15 --speed 0.01 \\
        --out ur5_calibration.npz --observer /disturbance_observer

The procedure (:mod:`dobhsmic.core.calibration_procedure`, the same code the simulation
harness runs in process) lifts the tool by ``--lift`` (2 cm), runs the contact path in the
air with a fast observer of its own on the driver's joint states, builds the compensation
table and writes it. With ``--observer`` it then sets that node's ``compensation_file``
parameter, so a running ``disturbance_observer`` loads the table at once (hot reload).

Safety: the plan is checked before anything moves (joint range minus a margin, speed,
acceleration, predicted torque, the ``--workspace`` box for the tool frame); while moving,
joint range, effort, tracking error and the force limit (``--force-limit``, the calibration
observer's estimate: an unexpected contact) stop the motion with a deceleration to a hold.
The robot: commands on ``--command-topic`` (a ``forward_command_controller``, joints in
``--command-joints`` order), joint states on ``/joint_states`` (by name, extras ignored).
"""

from __future__ import annotations

import argparse
from collections.abc import Sequence
import sys
from typing import Any

import numpy as np

from dobhsmic.tools.driver_args import (
    add_driver_arguments,
    add_model_arguments,
    add_workspace_argument,
    driver_robot,
    given_workspace_box,
)
from dobhsmic.tools.node_main import run_on_node


def build_parser() -> argparse.ArgumentParser:
    """The command line of the ROS calibration tool."""
    p = argparse.ArgumentParser(prog='python -m dobhsmic.tools.calibrate',
                                description=__doc__.split('\n')[0])
    add_model_arguments(p)
    p.add_argument('--direction', type=float, nargs=3, default=(1.0, 0.0, 0.0),
                   help='path direction in the base frame')
    p.add_argument('--length', type=float, default=0.15, help='path length, m')
    p.add_argument('--speed', type=float, default=0.01, help='path speed, m/s')
    p.add_argument('--blend', type=float, default=0.5, help='trapezoid blend, s')
    p.add_argument('--lift', type=float, default=0.02, help='height of the pass, m')
    p.add_argument('--gain', type=float, default=50.0, help='calibration observer K_I, 1/s')
    p.add_argument('--ripple-order', type=int, default=6, help='ripple harmonic per motor rev')
    p.add_argument('--force-limit', type=float, default=30.0, help='stop above this force '
                   'estimate, N')
    add_workspace_argument(p)
    add_driver_arguments(p)
    p.add_argument('--coulomb', type=float, nargs='*', default=None,
                   help='nominal Coulomb friction per joint, N m (default: the model)')
    p.add_argument('--viscous', type=float, nargs='*', default=None,
                   help='nominal viscous friction per joint, N m s/rad (default: the model)')
    p.add_argument('--out', required=True, help='table file (.npz or .yaml)')
    p.add_argument('--observer', default='', help='set compensation_file of this observer '
                   'node afterwards (e.g. /disturbance_observer)')
    return p


def calibrate(args: argparse.Namespace, node: Any) -> dict[str, Any]:
    """Run the procedure with the parsed arguments on ``node``; return its figures."""
    from pathlib import Path

    from dobhsmic.core.calibration_procedure import (
        CalibrationSettings,
        converged_ik,
        run_free_space_calibration,
    )
    from dobhsmic.core.friction import FrictionModel
    from dobhsmic.core.identification.limits import MotionLimits
    from dobhsmic.core.ik import IKConfig, IKSolver
    from dobhsmic.core.trajectory import LinearSegment
    from dobhsmic.nodes.robot_description import load_node_model

    model, source = load_node_model(node, parameter_text='', model_file=args.model_file,
                                    arm=args.arm, topic_timeout_s=args.description_timeout)
    node.get_logger().info(f'model {model.n} joints {list(model.joint_names)} from {source}')
    robot = driver_robot(node, model.joint_names, args)
    try:
        dyn = model.dynamics()
        q_start = robot.read().q_rad
        start = dyn.frame_pose(q_start)
        end = start.copy()
        direction = np.asarray(args.direction, dtype=np.float64)
        end[:3, 3] += args.length * direction / np.linalg.norm(direction)
        path = LinearSegment(start, end, speed_m_s=args.speed, blend_s=args.blend)
        friction = FrictionModel(
            viscous_nm_s_rad=args.viscous if args.viscous else model.viscous_nm_s_rad,
            coulomb_nm=args.coulomb if args.coulomb else model.coulomb_nm)
        box = given_workspace_box(args.workspace, model.tool_frame)
        settings = CalibrationSettings(lift_m=args.lift, gain_per_s=args.gain,
                                       ripple_order=args.ripple_order,
                                       force_limit_n=args.force_limit)
        solve = converged_ik(IKSolver(model.dynamics(), IKConfig(max_iterations=20)))
        result = run_free_space_calibration(robot, dyn, path, q_start, solve, friction,
                                            settings, MotionLimits(workspace=box))
    finally:
        robot.close()
    out = result.compensation.save(args.out)
    info = dict(result.info, table=str(out))
    node.get_logger().info(f'calibration table written to {out}: {info["samples"]} samples, '
                           f'largest force estimate {info["max_force_estimate_n"]:.2f} N')
    if args.observer:
        from dobhsmic.tools.ros_force_feed import TableLoadError, set_observer_table

        try:
            info['observer'] = set_observer_table(node, None, args.observer,
                                                  str(Path(out).resolve()))
            node.get_logger().info(info['observer'])
        except TableLoadError as exc:
            info['observer'] = str(exc)
            node.get_logger().error(info['observer'])
    return info


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point: parse, run, exit 0 (done), 2 (refused or stopped by a check)."""
    args = build_parser().parse_args(argv)

    def job(node: Any) -> int:
        calibrate(args, node)
        return 0

    return run_on_node('dobhsmic_calibrate', job, 'calibration not done')


if __name__ == '__main__':
    sys.exit(main())
