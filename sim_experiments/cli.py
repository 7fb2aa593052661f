"""The ``dobhsmic`` command (DESIGN.md section 10).

Subcommands::

    dobhsmic experiment SCENARIO.yaml [--set k=v ...] [--profile NAME] [--seed N] [--ros] --out DIR
    dobhsmic compensate SCENARIO.yaml [--set k=v ...] --iterations N --out FILE.npz
    dobhsmic calibrate SCENARIO.yaml [--set k=v ...] --out FILE.npz
    dobhsmic report [--seeds 0-4] [--quick] [--workers 2] [--scheduler ADDRESS]
    dobhsmic sweep SCENARIO.yaml --vary KEY=V1,V2 [--vary ...] [--seeds 0-4] [--set k=v ...]
        [--workers 2] [--scheduler ADDRESS] --out DIR
    dobhsmic describe [--profile NAME]
    dobhsmic identify [SCENARIO] [--seed N] [--set k=v ...] [--short] [--truth] --out FILE.yaml
    dobhsmic echo|record|analyze|bag|run ...      (dispatched to dobhsmic.tools.<name>.main)

User errors (missing files, invalid scenario values) print one line and exit with code 2.
"""

from __future__ import annotations

import argparse
from collections.abc import Sequence
import importlib
import json
from pathlib import Path
import sys

from dobhsmic.core.errors import DobhsmicError

TOOL_COMMANDS = {
    'echo': 'print messages of a topic as `ros2 topic echo` does',
    'record': 'record topics into a rosbag2 MCAP bag',
    'analyze': 'metrics.json and plots from a recorded bag',
    'bag': 'repair (like `ros2 bag reindex`) or inspect a bag: bag repair|info BAG',
    'run': 'start the three node processes (bring-up)',
}
USAGE_ERROR = 2


def _add_scenario_args(parser: argparse.ArgumentParser) -> None:
    parser.add_argument('scenario', help='scenario YAML file, or a name under '
                        'config/scenarios/ (exp1, exp2, exp3, exp4)')
    parser.add_argument('--set', dest='overrides', action='append', default=[],
                        metavar='KEY=VALUE',
                        help='override a scenario value, e.g. controller.desired_force_n=-60 '
                        '(repeatable; the value is parsed as YAML)')
    parser.add_argument('--profile', help='simulation profile name or YAML path '
                        '(same as --set profile=NAME)')
    parser.add_argument('--seed', type=int, help='random seed (same as --set seed=N)')


def _add_executor_args(parser: argparse.ArgumentParser) -> None:
    parser.add_argument('--workers', type=int, default=2,
                        help='local worker processes (default 2; 0 = serial, in this process)')
    parser.add_argument('--scheduler', default=None, metavar='ADDRESS',
                        help='run the jobs on a Dask distributed cluster (e.g. '
                        'tcp://host:8786) instead of local processes')


def build_parser() -> argparse.ArgumentParser:
    """Return the argument parser of the ``dobhsmic`` command."""
    parser = argparse.ArgumentParser(
        prog='dobhsmic',
        description='Sensorless contact-force control: experiments, reports and ROS tools.')
    sub = parser.add_subparsers(dest='command', metavar='COMMAND')

    exp = sub.add_parser(
        'experiment', help='run one scenario (in-process, or through the ROS nodes with --ros)',
        description='Run a scenario in-process (default) or through the three ROS nodes in '
        'lockstep (--ros). Writes DIR/metrics.json, DIR/run.mcap and the plots.')
    _add_scenario_args(exp)
    exp.add_argument('--ros', action='store_true',
                     help='run through servo_bridge, disturbance_observer and hsmic_controller '
                     'in lockstep, record the bag and analyse it')
    exp.add_argument('--composed', action='store_true',
                     help='with --ros: the three nodes in one process on one executor')
    exp.add_argument('--out', required=True, metavar='DIR', help='output directory')
    exp.add_argument('--no-plots', action='store_true', help='skip the PNG plots')
    exp.add_argument('--no-bag', action='store_true', help='skip writing run.mcap')

    comp = sub.add_parser(
        'compensate', help='iterative torque compensation of experiment 4 (paper steps 1-3)',
        description='Run the planned trajectory with the observer-fed controller, compute '
        'J^T (F_observer - F_sensor_filtered) offline, accumulate it into a compensation file '
        'the observer loads, and repeat.')
    _add_scenario_args(comp)
    comp.add_argument('--iterations', type=int, default=None,
                      help="number of iterations (default: the scenario's "
                      'compensation.iterations)')
    comp.add_argument('--out', required=True, metavar='FILE',
                      help='compensation file to write (.npz)')
    comp.add_argument('--work-dir', metavar='DIR',
                      help="keep every iteration's run here (default: next to FILE)")

    cal = sub.add_parser(
        'calibrate', help='sensor-free free-space calibration of the observer (no F/T sensor)',
        description="Run the scenario's planned motion observer.calibration_lift_m above the "
        'workpiece (no contact), record the observer residual (model error) and write it as a '
        'TorqueCompensation table for observer.compensation_file or the disturbance_observer '
        "node's compensation_file parameter. `dobhsmic experiment ... --set "
        "observer.free_space_calibration=true` does the same inside one run.")
    _add_scenario_args(cal)
    cal.add_argument('--out', required=True, metavar='FILE', help='table to write (.npz)')

    rep = sub.add_parser(
        'report', help='run every experiment for several seeds and write docs/RESULTS.md',
        description='Run experiments 1-4 in-process for the given seeds and write the results '
        "tables beside the paper's Tables 3-6, with figures under docs/figures/.")
    rep.add_argument('--seeds', default='0-4', help='seeds, e.g. 0-4 or 0,2,3 (default 0-4)')
    rep.add_argument('--quick', action='store_true',
                     help='short runs and fewer iterations (smoke test, not the contract)')
    rep.add_argument('--out', default=None, metavar='FILE',
                     help='results file (default docs/RESULTS.md of the source tree)')
    rep.add_argument('--work-dir', default=None, metavar='DIR',
                     help='where the individual runs go (default results/report)')
    rep.add_argument('--gain-sets', default=None,
                     help='comma-separated gain sets to report (default: paper and, when it '
                     'exists, sim_tuned)')
    rep.add_argument('--no-robots', action='store_true',
                     help='leave out the table of robots (exp3 on three arms through the ROS '
                     'nodes, one job per arm)')
    _add_executor_args(rep)

    swp = sub.add_parser(
        'sweep', help='run one scenario over a grid of values (e.g. gains x seeds)',
        description='Run a scenario in-process for every point of the product of the --vary '
        'axes (first axis slowest) on local worker processes or a Dask cluster; writes '
        'DIR/sweep.json, DIR/sweep.csv and each run under DIR/runs/.')
    _add_scenario_args(swp)
    swp.add_argument('--vary', action='append', default=[], metavar='KEY=VALUES',
                     help='an axis: a scenario key and its values, comma-separated '
                     '(controller.desired_force_n=-30,-40) or a YAML list '
                     "('observer.k_i=[[1,10,5,0.5,1,0.01],[5,5,5,5,5,5]]'); repeatable")
    swp.add_argument('--seeds', default=None, help='add a seed axis, e.g. 0-4 or 0,2,3')
    swp.add_argument('--out', required=True, metavar='DIR', help='output directory')
    _add_executor_args(swp)

    from sim_experiments import identify_cli

    identify_cli.add_parser(sub)

    desc = sub.add_parser('describe', help='print a summary of the robot model',
                          description='Masses, reach, joint limits and drive data of the '
                          'shipped robot description, and the nominal model of a profile.')
    desc.add_argument('--profile', default='paper_like', help='profile (nominal model)')

    for name, text in TOOL_COMMANDS.items():
        tool = sub.add_parser(name, help=text, add_help=False)
        tool.add_argument('args', nargs=argparse.REMAINDER)
    return parser


def _scenario_overrides(args: argparse.Namespace) -> list[str]:
    overrides = list(args.overrides)
    if args.profile:
        overrides.append(f'profile={args.profile}')
    if args.seed is not None:
        overrides.append(f'seed={args.seed}')
    return overrides


def _cmd_experiment(args: argparse.Namespace) -> int:
    from sim_experiments.loading import load_scenario
    from sim_experiments.outputs import format_metrics
    from sim_experiments.runner import run_experiment

    scenario = load_scenario(args.scenario, _scenario_overrides(args))
    out = Path(args.out)
    if args.ros:
        from sim_experiments.ros_run import run_through_ros

        metrics = run_through_ros(scenario, out, composed=args.composed)
    else:
        result = run_experiment(scenario, out, progress=True, plots=not args.no_plots,
                                bag=not args.no_bag)
        metrics = result.metrics
    print(format_metrics(metrics))
    print(f'wrote {out / "metrics.json"}')
    bag = out / 'run.mcap'
    if bag.exists():
        print(f'bag: {bag}  (read it with rosbags, `ros2 bag info`, or `dobhsmic analyze`)')
    for plot in sorted(out.glob('*.png')):
        print(f'plot: {plot}')
    return 0


def _cmd_compensate(args: argparse.Namespace) -> int:
    from sim_experiments import compensation
    from sim_experiments.loading import load_scenario

    scenario = load_scenario(args.scenario, _scenario_overrides(args))
    iterations = (scenario.compensation.iterations if args.iterations is None
                  else args.iterations)
    if iterations < 0:
        raise DobhsmicError(f'--iterations: expected >= 0, got {iterations}')
    result = compensation.run_compensation(scenario, iterations, Path(args.out),
                                           work_dir=Path(args.work_dir) if args.work_dir
                                           else None, progress=True)
    for row in result.history:
        print(json.dumps(row))
    print(f'wrote {args.out}')
    return 0


def _cmd_calibrate(args: argparse.Namespace) -> int:
    from sim_experiments.calibration_run import free_space_calibration
    from sim_experiments.loading import load_scenario
    from sim_experiments.planned_path import record_planning_path

    scenario = load_scenario(args.scenario, _scenario_overrides(args))
    planned = None
    out = Path(args.out)
    if scenario.planning.enabled:
        planned = record_planning_path(scenario, out.parent / f'{out.stem}_planning',
                                       progress=True)
    table, info = free_space_calibration(
        scenario, planned=planned, out_dir=out.parent / f'{out.stem}_run', progress=True)
    path = table.save(out)
    print(json.dumps(info))
    print(f'wrote {path}')
    return 0


def _parse_seeds(text: str) -> list[int]:
    seeds: list[int] = []
    for part in text.split(','):
        part = part.strip()
        if not part:
            continue
        if '-' in part:
            lo, hi = part.split('-', 1)
            seeds.extend(range(int(lo), int(hi) + 1))
        else:
            seeds.append(int(part))
    if not seeds or any(s < 0 for s in seeds):
        raise DobhsmicError(f'--seeds: expected e.g. 0-4 or 0,2,3, got {text!r}')
    return seeds


def _cmd_report(args: argparse.Namespace) -> int:
    from sim_experiments.report.run import run_report

    try:
        seeds = _parse_seeds(args.seeds)
    except ValueError:
        raise DobhsmicError(f'--seeds: expected e.g. 0-4 or 0,2,3, got {args.seeds!r}') \
            from None
    gain_sets = args.gain_sets.split(',') if args.gain_sets else None
    path = run_report(seeds=seeds, quick=args.quick, workers=args.workers,
                      out_file=Path(args.out) if args.out else None,
                      work_dir=Path(args.work_dir) if args.work_dir else None,
                      gain_sets=gain_sets, progress=True, robots=not args.no_robots,
                      scheduler=args.scheduler)
    print(f'wrote {path}')
    return 0


def _cmd_identify(args: argparse.Namespace) -> int:
    from sim_experiments.identify_cli import run

    return run(args)


def _cmd_sweep(args: argparse.Namespace) -> int:
    from sim_experiments.sweep import Axis, parse_axis, run_sweep

    axes = [parse_axis(text) for text in args.vary]
    if args.seeds:
        axes.append(Axis('seed', tuple(_parse_seeds(args.seeds))))
    if not axes:
        raise DobhsmicError('sweep: expected at least one --vary KEY=VALUES or --seeds')
    out = Path(args.out)
    result = run_sweep(args.scenario, axes, _scenario_overrides(args), out,
                       workers=args.workers, scheduler=args.scheduler, progress=True)
    failed = sum('error' in p for p in result['points'])
    print(f'wrote {out / "sweep.json"} and {out / "sweep.csv"}: {len(result["points"])} '
          f'points, {failed} failed')
    return 1 if failed else 0


def _cmd_describe(args: argparse.Namespace) -> int:
    from sim_experiments.describe import describe_robot

    print(describe_robot(args.profile))
    return 0


def _cmd_tool(name: str, argv: Sequence[str]) -> int:
    try:
        module = importlib.import_module(f'dobhsmic.tools.{name}')
    except ImportError as exc:
        raise DobhsmicError(f'{name}: expected the module dobhsmic.tools.{name}, got {exc}') \
            from exc
    return int(module.main(list(argv)) or 0)


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``dobhsmic`` console script.

    Args:
        argv: Arguments without the program name (default ``sys.argv[1:]``).

    Returns:
        The process exit code (0 success, 2 usage or configuration error).
    """
    args_list = list(sys.argv[1:] if argv is None else argv)
    if args_list and args_list[0] in TOOL_COMMANDS:
        try:
            return _cmd_tool(args_list[0], args_list[1:])
        except DobhsmicError as exc:
            print(f'dobhsmic {args_list[0]}: error: {exc}', file=sys.stderr)
            return USAGE_ERROR
    parser = build_parser()
    args = parser.parse_args(args_list)
    if args.command is None:
        parser.print_help()
        return USAGE_ERROR
    handlers = {'experiment': _cmd_experiment, 'compensate': _cmd_compensate,
                'calibrate': _cmd_calibrate,
                'report': _cmd_report, 'sweep': _cmd_sweep, 'describe': _cmd_describe,
                'identify': _cmd_identify}
    try:
        return handlers[args.command](args)
    except (DobhsmicError, FileNotFoundError) as exc:
        print(f'dobhsmic {args.command}: error: {exc}', file=sys.stderr)
        return USAGE_ERROR
    except KeyboardInterrupt:
        print(f'dobhsmic {args.command}: interrupted', file=sys.stderr)
        return 130


if __name__ == '__main__':  # pragma: no cover
    sys.exit(main())
