#!/usr/bin/env python3
"""Benchmark the ROS closed loop: the three node processes plus the bridge (issue #5, Speed).

Lockstep: ``servo_bridge``, ``disturbance_observer`` and ``hsmic_controller`` run as separate
processes on exp3 (``--profile``, default paper_like). The bridge measures itself (its final
``timing:`` log line): the wall time of the cycles after the start-up handshake, so sim time
over wall time at the 1 ms cycle, and per cycle the round-trip latency from ``/joint_states``
published to the first command received (observer + controller + DDS). No extra subscriber
perturbs the loop; ``--probe`` adds the old external probe node (a third ``/joint_states``
and a second command subscriber in this process) as a cross-check.

Real-time mode: the bridge paced at 1 kHz; its late-cycle count is read from its final log
line. Each mode runs ``--repeat`` times (the machine is shared: report the spread).
``--cpus 1`` confines the node processes to CPU 1 (:class:`dobhsmic.tools.bringup.BringUp`
``cpus``).

Usage::

    python scripts/bench_lockstep.py [--sim-s 3] [--realtime-s 5] [--repeat 1]
        [--profile paper_like] [--cpus LIST] [--probe]
"""

from __future__ import annotations

import argparse
import re
import sys
import threading
import time
from typing import Any

import numpy as np

TIMING_RE = re.compile(r'timing: (\d+) cycles in ([\d.]+) s wall, sim/wall ([\d.naN]+)'
                       r'(?:; latency joint state -> command over (\d+) cycles: median '
                       r'([\d.]+) ms, p99 ([\d.]+) ms, max ([\d.]+) ms)?')


def _probe(stop: threading.Event, out: dict[str, Any]) -> None:
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from rclpy.signals import SignalHandlerOptions
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Float64MultiArray

    ctx = rclpy.Context()
    rclpy.init(context=ctx, signal_handler_options=SignalHandlerOptions.NO)
    node = rclpy.create_node('bench_probe', context=ctx)
    qos = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
    js_t: list[float] = []
    cmd_t: list[float] = []
    node.create_subscription(JointState, '/joint_states',
                             lambda m: js_t.append(time.perf_counter()), qos)
    node.create_subscription(Float64MultiArray, '/forward_position_controller/commands',
                             lambda m: cmd_t.append(time.perf_counter()), qos)
    ex = SingleThreadedExecutor(context=ctx)
    ex.add_node(node)
    try:
        while not stop.is_set():
            ex.spin_once(timeout_sec=0.01)
    finally:
        ex.shutdown()
        node.destroy_node()
        ctx.try_shutdown()
    out['js'] = np.array(js_t)
    out['cmd'] = np.array(cmd_t)


def _probe_latency(js: np.ndarray, cmd: np.ndarray) -> dict[str, float]:
    """Latency of each command after the latest joint state before it (robust to drops)."""
    if js.size < 10 or cmd.size < 10:
        return {}
    idx = np.searchsorted(js, cmd, side='right') - 1
    ok = idx >= 0
    lat = (cmd[ok] - js[idx[ok]]) * 1e3
    return {'probe_latency_ms_median': float(np.median(lat)),
            'probe_latency_ms_p99': float(np.percentile(lat, 99))}


def run(mode: str, sim_s: float, profile: str, probe: bool = False,
        cpus: str | None = None) -> dict[str, Any]:
    """Run the ring once and return timing numbers."""
    from dobhsmic.tools.bringup import BringUp

    probed: dict[str, Any] = {}
    stop = threading.Event()
    thread = None
    if probe:
        thread = threading.Thread(target=_probe, args=(stop, probed), daemon=True)
        thread.start()
        time.sleep(1.0)
    overrides: dict[str, dict[str, Any]] = {
        'servo_bridge': {'duration_s': sim_s, 'scenario': 'exp3', 'profile': profile,
                         'min_subscribers': 3 if probe else 2},
        'hsmic_controller': {'startup.engage_delay_s': 0.5, 'startup.ramp_s': 0.5}}
    up = BringUp(mode=mode, overrides=overrides, output=None, cpus=cpus)
    up.start()
    t0 = time.perf_counter()
    ok = up.wait(timeout_s=600.0)
    wall_total = time.perf_counter() - t0
    up.stop()
    stop.set()
    if thread is not None:
        thread.join(10.0)
    lines = up.lines['servo_bridge']
    finished = next((ln for ln in lines if 'finished at' in ln), '')
    timing = next((m for m in map(TIMING_RE.search, lines) if m), None)
    late = re.search(r'(\d+) late cycles', finished)
    res: dict[str, Any] = {'mode': mode, 'ok': ok, 'finished': finished,
                           'wall_total_s': wall_total}
    if timing:
        res['cycles'] = int(timing.group(1))
        res['wall_s'] = float(timing.group(2))
        res['sim_over_wall'] = float(timing.group(3))
        if timing.group(4):
            res['latency_ms_median'] = float(timing.group(5))
            res['latency_ms_p99'] = float(timing.group(6))
            res['latency_ms_max'] = float(timing.group(7))
    if probe:
        res.update(_probe_latency(probed.get('js', np.zeros(0)),
                                  probed.get('cmd', np.zeros(0))))
    if late:
        res['late_cycles'] = int(late.group(1))
        res['late_fraction'] = int(late.group(1)) / max(1, int(round(sim_s * 1000)))
    return res


def _spread(values: list[float]) -> str:
    if not values:
        return 'n/a'
    if len(values) == 1:
        return f'{values[0]:.3f}'
    return (f'median {float(np.median(values)):.3f} (min {min(values):.3f}, max '
            f'{max(values):.3f}, {len(values)} runs)')


def main(argv: list[str] | None = None) -> int:
    """Run the lockstep and real-time benchmarks and print the numbers."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('--sim-s', type=float, default=3.0, help='lockstep sim time, s')
    parser.add_argument('--realtime-s', type=float, default=5.0, help='real-time run, s')
    parser.add_argument('--repeat', type=int, default=1, help='runs of each mode')
    parser.add_argument('--profile', default='paper_like')
    parser.add_argument('--cpus', default=None, metavar='LIST',
                        help='confine the node processes to these CPUs, e.g. 1')
    parser.add_argument('--probe', action='store_true',
                        help='also time the loop from an external subscriber (perturbs it)')
    args = parser.parse_args(sys.argv[1:] if argv is None else argv)
    from dobhsmic.tools.bringup import ensure_ros_environment

    ensure_ros_environment(announce=sys.stderr)
    locks = []
    for _ in range(max(1, args.repeat)):
        lock = run('lockstep', args.sim_s, args.profile, args.probe, args.cpus)
        locks.append(lock)
        text = (f"lockstep: {lock.get('cycles')} cycles in {lock.get('wall_s', 0):.2f} s "
                f"wall: sim/wall = {lock.get('sim_over_wall', float('nan')):.3f}; per-cycle "
                f"latency (joint state -> command, observer + controller + DDS) median "
                f"{lock.get('latency_ms_median', float('nan')):.3f} ms, p99 "
                f"{lock.get('latency_ms_p99', float('nan')):.3f} ms")
        if args.probe:
            text += (f"; probe median {lock.get('probe_latency_ms_median', float('nan')):.3f}"
                     f" ms, p99 {lock.get('probe_latency_ms_p99', float('nan')):.3f} ms")
        print(text if lock['ok'] else f'lockstep run failed: {lock}', flush=True)
    if len(locks) > 1:
        def pick(key: str) -> list[float]:
            return [float(r[key]) for r in locks if key in r]
        print(f"lockstep summary: sim/wall {_spread(pick('sim_over_wall'))}; latency "
              f"median {_spread(pick('latency_ms_median'))} ms; p99 "
              f"{_spread(pick('latency_ms_p99'))} ms")
    if args.realtime_s > 0:
        fractions = []
        for _ in range(max(1, args.repeat)):
            rt = run('realtime', args.realtime_s, args.profile, cpus=args.cpus)
            fractions.append(float(rt.get('late_fraction', float('nan'))))
            print(f"realtime: {rt.get('late_cycles')} late cycles of "
                  f"{int(args.realtime_s * 1000)} at 1 kHz (fraction "
                  f"{rt.get('late_fraction', float('nan')):.4f}); commands are not paired "
                  f"one-to-one with joint states in real time, so no latency is given",
                  flush=True)
        if len(fractions) > 1:
            print(f'realtime summary: late fraction {_spread(fractions)}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
