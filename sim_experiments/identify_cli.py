"""``dobhsmic identify``: the sensor-free identification of the arm, in process or over ROS.

    dobhsmic identify [SCENARIO] [--profile NAME] [--seed N] [--set key=value ...]
                      [--short] [--truth] --out FILE.yaml
    dobhsmic identify --ros [--arm NAME | --model-file URDF] [--workspace ...] [--set ...]
                      [--short] --out FILE.yaml

Runs the procedure of :mod:`dobhsmic.core.identification.procedure` and writes the
identified-model file the observer and controller load (``observer.identified_model`` of a
scenario, ``identified_model_file`` of the nodes). In process (default) against the
scenario's simulated robot (arm, profile, seed; :mod:`sim_experiments.identification_run`);
with ``--ros`` against any driver over its topics (:mod:`dobhsmic.tools.identify`, the same
procedure through the ROS adapter of the robot interface, with its plan and run-time safety
checks). ``--set`` overrides procedure settings by dotted key
(``sweep.speeds_rad_s=[0.002, 0.01]``), ``--short`` runs the short procedure, ``--truth``
prints the identified parameters against the simulator's for the scenario (evaluation only;
with ``--ros`` the driver must be the simulated bridge running that scenario).
"""

from __future__ import annotations

import argparse
from typing import Any

from dobhsmic.core.identification.model_file import IdentifiedModel
from dobhsmic.core.identification.settings import (
    SHORT_PROCEDURE as SHORT,
    IdentificationSettings,
    settings_from_overrides,
)
from dobhsmic.tools.identify import add_ros_arguments, summary

__all__ = ['SHORT', 'add_parser', 'procedure_settings', 'run', 'summary', 'truth_table']


def add_parser(sub: Any) -> None:
    """Register the ``identify`` subcommand on an ``add_subparsers`` object."""
    ident = sub.add_parser(
        'identify', help='sensor-free identification of the arm (friction, inertia, ripple)',
        description='Run the friction sweeps and the inertial excitation in free space (no '
        "F/T sensor) on the scenario's simulated robot, or with --ros on any driver, and "
        'write the identified-model file.')
    ident.add_argument('scenario', nargs='?', default='exp1',
                       help='scenario naming the arm, profile and seed (default exp1)')
    ident.add_argument('--profile', help='simulation profile name or YAML path')
    ident.add_argument('--seed', type=int, help="robot seed (its motors' ripple phases)")
    ident.add_argument('--set', dest='overrides', action='append', default=[],
                       metavar='KEY=VALUE', help='override a procedure setting, e.g. '
                       'sweep.speeds_rad_s=[0.002,0.01,0.05] (repeatable, YAML values)')
    ident.add_argument('--short', action='store_true',
                       help='the short procedure (fewer speeds, one excitation period)')
    ident.add_argument('--truth', action='store_true',
                       help="print the identified parameters against the simulator's")
    ident.add_argument('--ros', action='store_true',
                       help='run against a driver over ROS (commands out, /joint_states in)')
    ident.add_argument('--out', required=True, metavar='FILE', help='identified model (.yaml)')
    add_ros_arguments(ident.add_argument_group('with --ros (dobhsmic.tools.identify)'))


def procedure_settings(overrides: list[str], short: bool) -> IdentificationSettings:
    """The procedure settings of the command line."""
    return settings_from_overrides(overrides, short)


def _scenario(args: argparse.Namespace) -> Any:
    from sim_experiments.loading import load_scenario

    overrides = []
    if args.profile:
        overrides.append(f'profile={args.profile}')
    if args.seed is not None:
        overrides.append(f'seed={args.seed}')
    return load_scenario(args.scenario, overrides)


def _run_ros(args: argparse.Namespace) -> tuple[IdentifiedModel, str]:
    import rclpy
    from rclpy.node import Node

    from dobhsmic.tools.identify import identify_over_ros

    rclpy.init()
    node = Node('dobhsmic_identify')
    try:
        result = identify_over_ros(args, node)
    finally:
        node.destroy_node()
        if rclpy.ok():
            rclpy.shutdown()
    return result['model'], result['path']


def run(args: argparse.Namespace) -> int:
    """The ``identify`` command."""
    from sim_experiments.identification_run import identify_scenario_robot

    if args.ros:
        model, path = _run_ros(args)
    else:
        settings = procedure_settings(args.overrides, args.short)
        model, out = identify_scenario_robot(_scenario(args), settings, out=args.out,
                                             log=lambda line: print(line, flush=True),
                                             use_cache=False)
        path = str(out)
    print(summary(model))
    if args.truth:
        print(truth_table(model, _scenario(args)))
    print(f'wrote {path}')
    return 0


def truth_table(model: IdentifiedModel, scenario: Any) -> str:
    """Markdown tables of the identified parameters against the simulator's truth."""
    from sim_experiments.identification_truth import friction_rows, gravity_rows, ripple_rows

    return '\n'.join(friction_rows(model, scenario) + [''] + ripple_rows(model, scenario)
                     + [''] + gravity_rows(model, scenario))

