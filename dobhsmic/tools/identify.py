r"""``python -m dobhsmic.tools.identify`` (``dobhsmic identify --ros``): identify any arm over ROS.

Put the arm in free space (nothing within ``--clearance`` below the tool, nothing in reach of
the joint sweeps), stop the force controller, then run::

    python -m dobhsmic.tools.identify --arm ur5 --short --out ur5_identified.yaml

The procedure is :mod:`dobhsmic.core.identification.procedure`, the same code ``dobhsmic
identify`` runs in process on the simulated arm: from where the arm stands, one
constant-velocity friction sweep per joint (both directions, the low-speed range with the
Stribeck region) and a multi-joint excitation for the inertial base parameters; then the
friction law per joint, the motor ripple and the corrected inertial parameters are fitted
and written to the identified-model file that the nodes load (``identified_model_file`` of
``disturbance_observer`` and ``hsmic_controller``; read-only parameters: restart the nodes
with it).

Safety: every planned motion is checked before anything moves (joint range minus a margin,
speed, acceleration, predicted torque, the workspace box of the tool frame); a plan that would
leave them is refused with the reason and nothing moves. The box is ``--workspace`` or, by
default, the tool's start position with +-``--reach`` in x and y, from ``--clearance`` below
to 1.5 m above it. While moving, joint range, effort and tracking error are checked every
cycle and a failed check decelerates the command to a hold (exit code 2). The robot:
commands on ``--command-topic`` (a ``forward_command_controller``, joints in
``--command-joints`` order), joint states on ``/joint_states`` (by name, extras ignored);
the driver paces the procedure (lockstep simulation or real time alike).
"""

from __future__ import annotations

import argparse
from collections.abc import Sequence
from dataclasses import replace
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

DEFAULT_CLEARANCE_M = 0.13
"""How far below its start height the tool may go by default, m."""
DEFAULT_REACH_M = 1.0
"""Half width of the default workspace box around the tool's start in x and y, m."""
WORKSPACE_TOP_M = 1.5
"""Height of the default workspace box's top above the tool's start, m."""


def add_ros_arguments(p: argparse.ArgumentParser | Any) -> None:
    """The driver and safety options (shared by this tool and ``dobhsmic identify --ros``)."""
    add_model_arguments(p)
    add_workspace_argument(p, ' (default: around the start, see --clearance and --reach)')
    p.add_argument('--clearance', type=float, default=DEFAULT_CLEARANCE_M,
                   help='default box: how far below its start the tool may go, m')
    p.add_argument('--reach', type=float, default=DEFAULT_REACH_M,
                   help='default box: half width around the start in x and y, m')
    add_driver_arguments(p)
    p.add_argument('--coulomb', type=float, nargs='*', default=None,
                   help='nominal Coulomb friction per joint, N m (default: the model): the '
                   "plan's torque check and the law of joints not swept")
    p.add_argument('--viscous', type=float, nargs='*', default=None,
                   help='nominal viscous friction per joint, N m s/rad (default: the model)')


def build_parser() -> argparse.ArgumentParser:
    """The command line of the ROS identification tool."""
    p = argparse.ArgumentParser(prog='python -m dobhsmic.tools.identify',
                                description=__doc__.split('\n')[0])
    add_ros_arguments(p)
    p.add_argument('--set', dest='overrides', action='append', default=[],
                   metavar='KEY=VALUE', help='override a procedure setting, e.g. '
                   'sweep.speeds_rad_s=[0.002,0.01,0.05] (repeatable, YAML values)')
    p.add_argument('--short', action='store_true',
                   help='the short procedure (fewer speeds, one excitation period)')
    p.add_argument('--out', required=True, metavar='FILE', help='identified model (.yaml)')
    return p


def workspace_box(args: argparse.Namespace, tool_xyz_m: np.ndarray, tool_frame: str) -> Any:
    """The workspace box of the command line (module docstring)."""
    from dobhsmic.core.identification.limits import WorkspaceBox

    if args.workspace:
        return given_workspace_box(args.workspace, tool_frame)
    x, y, z = (float(v) for v in tool_xyz_m)
    return WorkspaceBox((x - args.reach, y - args.reach, z - args.clearance),
                        (x + args.reach, y + args.reach, z + WORKSPACE_TOP_M), (tool_frame,))


def identify_robot(robot: Any, dynamics: Any, friction: Any, settings: Any,
                   log: Any = None) -> Any:
    """Plan, check, run and fit on any ``JointRobot`` (the tool's and the tests' one path).

    Args:
        robot: The :class:`~dobhsmic.core.identification.robot_interface.JointRobot`.
        dynamics: Nominal :class:`~dobhsmic.core.dynamics.RobotDynamics`.
        friction: Nominal :class:`~dobhsmic.core.friction.FrictionModel` (the plan's torque
            check, and the law of joints that are not swept).
        settings: :class:`~dobhsmic.core.identification.settings.IdentificationSettings`
            with the workspace box.
        log: Receives one line per procedure step.

    Returns:
        The :class:`~dobhsmic.core.identification.model_file.IdentifiedModel`.
    """
    from dobhsmic.core.identification.friction_law import FrictionLaw
    from dobhsmic.core.identification.procedure import identify, run_identification

    run = run_identification(robot, dynamics, settings, friction=friction.torque, log=log)
    prior = FrictionLaw.eq2(friction.viscous_nm_s_rad, friction.coulomb_nm,
                            settings.sign_velocity_rad_s)
    return identify(dynamics, run, settings, prior_friction=prior)


def identify_over_ros(args: argparse.Namespace, node: Any,
                      robot: Any = None) -> dict[str, Any]:
    """Run the procedure with the parsed arguments on ``node``.

    Args:
        args: The parsed command line (:func:`build_parser`).
        node: The node the robot adapter uses.
        robot: A :class:`~dobhsmic.tools.ros_joint_robot.RosJointRobot` to reuse (kept open);
            None: one is made from the arguments and closed at the end.

    Returns:
        ``{'model': IdentifiedModel, 'path': file written, 'summary': text}``.

    Raises:
        PlanningError: Before any motion, when the plan would leave a limit.
        ProcedureAbortedError: When a run-time check stopped the arm (it holds).
    """
    from dobhsmic.core.friction import FrictionModel
    from dobhsmic.core.identification.settings import settings_from_overrides
    from dobhsmic.nodes.robot_description import load_node_model

    settings = settings_from_overrides(list(args.overrides), args.short)
    model, source = load_node_model(node, parameter_text='', model_file=args.model_file,
                                    arm=args.arm, topic_timeout_s=args.description_timeout)
    logger = node.get_logger()
    logger.info(f'model {model.n} joints {list(model.joint_names)} from {source}')
    own = robot is None
    if robot is None:
        robot = driver_robot(node, model.joint_names, args)
    try:
        dyn = model.dynamics()
        tool = dyn.frame_pose(robot.read().q_rad)[:3, 3]
        box = workspace_box(args, tool, model.tool_frame)
        settings = replace(settings, limits=replace(settings.limits, workspace=box))
        friction = FrictionModel(
            viscous_nm_s_rad=args.viscous if args.viscous else model.viscous_nm_s_rad,
            coulomb_nm=args.coulomb if args.coulomb else model.coulomb_nm)
        result = identify_robot(robot, dyn, friction, settings, log=logger.info)
    finally:
        if own:
            robot.close()
    info = dict(result.info)
    info.update(model_source=source, command_topic=args.command_topic,
                workspace_lower_m=list(box.lower_m), workspace_upper_m=list(box.upper_m))
    result = replace(result, info=info)
    out = result.save(args.out)
    logger.info(f'identified model written to {out}: {result.info["recorded_s"]:.1f} s '
                'recorded; start the nodes with identified_model_file:=' + str(out))
    return {'model': result, 'path': str(out), 'summary': summary(result)}


def summary(model: Any) -> str:
    """One line per joint: friction law, ripple order and amplitude, residuals."""
    lines = []
    info = model.info
    law = model.friction
    rms = info.get('friction_rms_residual_nm', [0.0] * model.n)
    for j, name in enumerate(model.joint_names):
        lines.append(
            f'{name}: {model.friction_laws[j]} f_c {law.coulomb_nm[j]:.3f} f_s '
            f'{law.static_nm[j]:.3f} v_s {law.stribeck_velocity_rad_s[j]:.4f} f_v '
            f'{law.viscous_nm_s_rad[j]:.3f} | ripple order {model.ripple_order[j]} amplitude '
            f'{model.ripple.amplitude_nm[j]:.3f} N m | fit rms {rms[j]:.4f} N m')
    lines.append(f'inertial: {len(model.base_names)} base parameters, residual std '
                 f'{np.round(info.get("inertial_residual_std_nm", []), 4).tolist()} N m')
    return '\n'.join(lines)


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point: parse, run, exit 0 (done), 2 (refused or stopped by a check)."""
    args = build_parser().parse_args(argv)

    def job(node: Any) -> int:
        print(identify_over_ros(args, node)['summary'], flush=True)
        return 0

    return run_on_node('dobhsmic_identify', job, 'identification not done')


if __name__ == '__main__':
    sys.exit(main())
