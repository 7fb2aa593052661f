"""``make bench``: every speed figure of issue 12 with its same-run baseline and spread.

Usage::

    python -m benchmarks [--repeat 3] [--hogs N] [--only SECTIONS] [--skip SECTIONS]
        [--cycles 3000] [--sim-s 3] [--realtime-s 5] [--rt-priority N]

Sections (``--only``/``--skip``, comma-separated): ``hot_path``, ``sim``, ``inprocess``,
``report``, ``ros``. Each runs ``--repeat`` times and prints ``median [min-max] (runs)``.
With ``--hogs N`` every section also runs with N CPU-bound processes beside it (started
before the section's repeats, killed after them) and prints the loaded figure next to the
one without hogs and their ratio ("the same loop without load" is the baseline of a loaded
figure). The report section runs once per load (it takes minutes).

Not a test: the numbers depend on the machine and its load (printed with each section).
"""

from __future__ import annotations

import argparse
from collections.abc import Callable
import sys

from benchmarks.common import Figure, load, load_average, spread

SECTIONS = ('hot_path', 'sim', 'inprocess', 'report', 'ros')


def _le(limit: float) -> Callable[[float], bool]:
    return lambda v: v <= limit


def _ge(limit: float) -> Callable[[float], bool]:
    return lambda v: v >= limit


def _hot_path(args: argparse.Namespace, hogs: int) -> list[tuple[Figure, str, str]]:
    from benchmarks import hot_path

    runs = [hot_path.measure(args.cycles) for _ in range(args.repeat)]
    cyc = Figure('observer + controller + IK, one cycle', 'us', '<= 3x raw', meets=_le(3.0),
                 baseline_name='raw Pinocchio calls of the same cycle')
    p99 = Figure('  its p99 / its median', 'x', '<= 5', meets=_le(5.0), judged_on='value')
    strict = Figure('  vs one shared Pinocchio pass + IK (strict)', 'us', 'reported',
                    baseline_name='eq. 6 terms once + IK')
    for r in runs:
        cyc.values.append(r['cycle_us'])
        cyc.baselines.append(r['cycle_us'] / r['ratio'])
        p99.values.append(r['p99_over_median'])
        strict.values.append(r['cycle_us'])
        strict.baselines.append(r['cycle_us'] / r['strict_ratio'])
    note = (f"observer {spread([r['observer_us'] for r in runs])} us, pipeline "
            f"{spread([r['pipeline_us'] for r in runs])} us, p99 "
            f"{spread([r['cycle_p99_us'] for r in runs])} us")
    return [(cyc, 'cycle', note), (p99, 'p99', ''), (strict, 'strict', '')]


def _sim(args: argparse.Namespace, hogs: int) -> list[tuple[Figure, str, str]]:
    from benchmarks import sim_step

    runs = [sim_step.measure(args.cycles) for _ in range(args.repeat)]
    step = Figure('simulator step (1 ms cycle)', 'us', '<= 1.5x bare', meets=_le(1.5),
                  baseline_name='bare mj_step x 2 on the same states')
    static = Figure('  vs bare mj_step x 2 on a held state', 'us', 'reported',
                    baseline_name='bare mj_step x 2, held state')
    for r in runs:
        step.values.append(r['step_us'])
        step.baselines.append(r['step_us'] / r['ratio'])
        static.values.append(r['step_us'])
        static.baselines.append(r['static_us'])
    return [(step, 'step', f"p99 {spread([r['step_p99_us'] for r in runs])} us"),
            (static, 'static', '')]


def _inprocess(args: argparse.Namespace, hogs: int) -> list[tuple[Figure, str, str]]:
    from benchmarks import batch

    plain = Figure('in-process exp3, sim/wall (no calibration)', 'x', '>= 8 idle',
                   meets=_ge(8.0) if hogs == 0 else None, judged_on='value')
    cpu = Figure('  sim time / CPU time of the command (start-up included)', 'x', 'reported',
                 judged_on='value')
    calib = Figure('  with its calibration pass', 'x', 'reported', judged_on='value')
    for _ in range(args.repeat):
        run = batch.experiment(False)
        plain.values.append(run['sim_over_wall'])
        cpu.values.append(run['sim_over_cpu'])
        calib.values.append(batch.experiment(True)['sim_over_wall'])
    return [(plain, 'plain', ''), (cpu, 'cpu', ''), (calib, 'calibrated', '')]


def _report(args: argparse.Namespace, hogs: int) -> list[tuple[Figure, str, str]]:
    from benchmarks import batch

    rep = Figure('dobhsmic report, seeds 0-4, 2 workers', 's', '<= 300',
                 meets=_le(300.0) if hogs == 0 else None, judged_on='value')
    rep.values.append(batch.report('0-4', 2)['wall_s'])
    return [(rep, 'report', 'one run per load')]


def _ros(args: argparse.Namespace, hogs: int) -> list[tuple[Figure, str, str]]:
    from benchmarks import ros_loop

    lock = Figure('ROS lockstep, sim/wall', 'x', '>= 2 idle, >= 1 with 1 hog',
                  meets=_ge(2.0 if hogs == 0 else 1.0) if hogs <= 1 else None,
                  judged_on='value')
    ring_fig = Figure('ROS lockstep / bare 3-process ring', 'x', '>= 0.8', meets=_ge(0.8),
                      baseline_name='bare ring, no compute (sim/wall)')
    late = Figure('real time 1 kHz, late cycles', '%', '<= 0.1 idle, <= 1 with 1 hog',
                  meets=_le(0.1 if hogs == 0 else 1.0) if hogs <= 1 else None,
                  judged_on='value')
    lat = Figure('joint state -> command latency p99, real time', 'ms', '<= 1 idle',
                 meets=_le(1.0) if hogs == 0 else None, judged_on='value')
    lock_lat = Figure('  lockstep latency p99', 'ms', 'reported', judged_on='value')
    comp = Figure('ROS lockstep composed, sim/wall', 'x', '>= 2 idle, >= 1 with 1 hog',
                  meets=_ge(2.0 if hogs == 0 else 1.0) if hogs <= 1 else None,
                  judged_on='value')
    comp_ring = Figure('ROS lockstep composed / bare 3-process ring', 'x', '> 1',
                       meets=_ge(1.0), baseline_name='bare ring, no compute (sim/wall)')
    comp_sep = Figure('  composed / separate processes, lockstep', 'x', 'reported',
                      baseline_name='separate processes (sim/wall)')
    comp_late = Figure('real time composed, late cycles', '%', '<= 0.1 idle, <= 1 with 1 hog',
                       meets=_le(0.1 if hogs == 0 else 1.0) if hogs <= 1 else None,
                       judged_on='value')
    fifo_late = Figure(f'real time composed + SCHED_FIFO {args.rt_priority}, late cycles', '%',
                       '<= 0.1 idle, <= 1 with 1 hog',
                       meets=_le(0.1 if hogs == 0 else 1.0) if hogs <= 1 else None,
                       judged_on='value')
    for _ in range(args.repeat):
        base = ros_loop.ring(int(args.sim_s * 1000))
        ros_loop.settle_between_runs()
        run = ros_loop.loop('lockstep', args.sim_s)
        ros_loop.settle_between_runs()
        rt = ros_loop.loop('realtime', args.realtime_s)
        ros_loop.settle_between_runs()
        crun = ros_loop.loop('lockstep', args.sim_s, composed=True)
        ros_loop.settle_between_runs()
        crt = ros_loop.loop('realtime', args.realtime_s, composed=True)
        ros_loop.settle_between_runs()
        comp.values.append(crun.get('sim_over_wall', float('nan')))
        comp_ring.values.append(crun.get('sim_over_wall', float('nan')))
        comp_ring.baselines.append(base['sim_over_wall'])
        comp_sep.values.append(crun.get('sim_over_wall', float('nan')))
        comp_sep.baselines.append(run.get('sim_over_wall', float('nan')))
        comp_late.values.append(100.0 * crt.get('late_fraction', float('nan')))
        if args.rt_priority:
            frt = ros_loop.loop('realtime', args.realtime_s, composed=True,
                                rt_priority=args.rt_priority)
            ros_loop.settle_between_runs()
            fifo_late.values.append(100.0 * frt.get('late_fraction', float('nan')))
        lock.values.append(run.get('sim_over_wall', float('nan')))
        ring_fig.values.append(run.get('sim_over_wall', float('nan')))
        ring_fig.baselines.append(base['sim_over_wall'])
        lock_lat.values.append(run.get('latency_ms_p99', float('nan')))
        late.values.append(100.0 * rt.get('late_fraction', float('nan')))
        lat.values.append(rt.get('latency_ms_p99', float('nan')))
    return [(lock, 'lockstep', ''), (ring_fig, 'ring', ''), (late, 'late', ''),
            (lat, 'latency', '' if any(v == v for v in lat.values)
             else 'the bridge does not report it in real time'),
            (lock_lat, 'lock_latency', ''), (comp, 'composed', ''),
            (comp_ring, 'composed_ring', ''), (comp_sep, 'composed_separate', ''),
            (comp_late, 'composed_late', '')] + (
        [(fifo_late, 'fifo_late', 'where SCHED_FIFO is refused the nodes log it and run '
          'normally')] if args.rt_priority else [])


RUNNERS: dict[str, Callable[[argparse.Namespace, int], list[tuple[Figure, str, str]]]] = {
    'hot_path': _hot_path, 'sim': _sim, 'inprocess': _inprocess, 'report': _report,
    'ros': _ros}


def _print_row(fig: Figure, label: str, note: str) -> None:
    base = spread(fig.baselines) if fig.baselines else '-'
    ratio = spread(fig.ratios) if fig.baselines else '-'
    print(f'| {fig.name} | {label} | {spread(fig.values)} {fig.unit} | {base} | {ratio} | '
          f'{fig.target} | {fig.verdict()} |', flush=True)
    if note:
        print(f'|   {note} | | | | | | |', flush=True)


def _print_load_ratio(idle: Figure, loaded: Figure) -> None:
    pairs = [b / a for a, b in zip(idle.values, loaded.values) if a and a == a and b == b]
    if pairs:
        print(f'|   {idle.name.strip()}: loaded / idle | | {spread(pairs)} | | | | |',
              flush=True)


def main(argv: list[str] | None = None) -> int:
    """Run the selected sections and print the table."""
    parser = argparse.ArgumentParser(description=(__doc__ or '').splitlines()[0])
    parser.add_argument('--repeat', type=int, default=3)
    parser.add_argument('--hogs', type=int, default=0, help='CPU-bound processes beside it')
    parser.add_argument('--only', default='', help=f'sections among {",".join(SECTIONS)}')
    parser.add_argument('--skip', default='', help='sections to leave out')
    parser.add_argument('--cycles', type=int, default=3000, help='timed cycles (hot path, sim)')
    parser.add_argument('--sim-s', type=float, default=3.0, help='ROS lockstep sim time, s')
    parser.add_argument('--realtime-s', type=float, default=5.0, help='real-time run, s')
    parser.add_argument('--rt-priority', type=int, default=0,
                        help='also run real time composed with SCHED_FIFO at this priority')
    args = parser.parse_args(sys.argv[1:] if argv is None else argv)
    args.repeat = max(1, args.repeat)
    chosen = [s for s in (args.only.split(',') if args.only else SECTIONS) if s]
    skipped = {s for s in args.skip.split(',') if s}
    unknown = sorted((set(chosen) | skipped) - set(SECTIONS))
    if unknown:
        parser.error(f'expected sections among {list(SECTIONS)}, got {unknown}')
    loads = [0] + ([args.hogs] if args.hogs > 0 else [])
    print(f'# make bench: {args.repeat} repeats, loads {loads} CPU hogs, 1-min load average '
          f'{load_average():.2f} at start\n')
    print('| figure | load | value | baseline (same run) | ratio | target | verdict |')
    print('|---|---|---|---|---|---|---|', flush=True)
    for section in chosen:
        if section in skipped:
            continue
        results: dict[int, list[tuple[Figure, str, str]]] = {}
        for hogs in loads:
            with load(hogs):
                results[hogs] = RUNNERS[section](args, hogs)
            for fig, _, note in results[hogs]:
                _print_row(fig, 'no hogs' if hogs == 0 else f'{hogs} hogs', note)
        if len(loads) > 1:
            for (idle, _, _), (loaded, _, _) in zip(results[0], results[loads[1]]):
                _print_load_ratio(idle, loaded)
    print(f'\n1-min load average at the end: {load_average():.2f}')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
