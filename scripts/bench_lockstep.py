#!/usr/bin/env python3
"""Benchmark the ROS closed loop: the three node processes plus the bridge (issue #5, Speed).

Lockstep: ``servo_bridge``, ``disturbance_observer`` and ``hsmic_controller`` run as separate
processes on exp3 (``--profile``, default paper_like); a probe node in this process timestamps
each ``/joint_states`` (cycle k published) and the next command (cycle k answered) to give
the per-cycle latency of observer + controller + DDS, and the whole run gives sim time over
wall time at the 1 ms cycle. Real-time mode: the bridge paced at 1 kHz; its late-cycle count
is read from its final log line.

Usage::

    python scripts/bench_lockstep.py [--sim-s 3] [--realtime-s 5] [--profile paper_like]
"""

from __future__ import annotations

import argparse
import re
import sys
import threading
import time
from typing import Any

import numpy as np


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


def run(mode: str, sim_s: float, profile: str) -> dict[str, Any]:
    """Run the ring once and return timing numbers."""
    from dobhsmic.tools.bringup import BringUp

    lines: list[str] = []
    probe: dict[str, Any] = {}
    stop = threading.Event()
    thread = threading.Thread(target=_probe, args=(stop, probe), daemon=True)
    thread.start()
    time.sleep(1.0)
    overrides: dict[str, dict[str, Any]] = {
        'servo_bridge': {'duration_s': sim_s, 'scenario': 'exp3', 'profile': profile,
                         'min_subscribers': 3},
        'hsmic_controller': {'startup.engage_delay_s': 0.5, 'startup.ramp_s': 0.5}}
    up = BringUp(mode=mode, overrides=overrides, output=None)
    up.start()
    t0 = time.perf_counter()
    ok = up.wait(timeout_s=600.0)
    up.stop()
    stop.set()
    thread.join(10.0)
    lines = up.lines['servo_bridge']
    finished = next((ln for ln in lines if 'finished at' in ln), '')
    late = re.search(r'(\d+) late cycles', finished)
    js, cmd = probe.get('js', np.zeros(0)), probe.get('cmd', np.zeros(0))
    res: dict[str, Any] = {'mode': mode, 'ok': ok, 'finished': finished}
    if len(js) > 10 and len(cmd) > 10:
        n = min(len(js), len(cmd))
        wall = float(js[n - 1] - js[0])
        res['wall_s'] = wall
        res['cycles'] = n - 1
        res['sim_over_wall'] = (n - 1) * 1e-3 / wall if wall > 0 else float('nan')
        lat = (cmd[:n] - js[:n]) * 1e3
        lat = lat[lat > 0]
        res['latency_ms_median'] = float(np.median(lat))
        res['latency_ms_p99'] = float(np.percentile(lat, 99))
    else:
        res['wall_s'] = time.perf_counter() - t0
    if late:
        res['late_cycles'] = int(late.group(1))
        res['late_fraction'] = int(late.group(1)) / max(1, int(round(sim_s * 1000)))
    return res


def main(argv: list[str] | None = None) -> int:
    """Run the lockstep and real-time benchmarks and print the numbers."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('--sim-s', type=float, default=3.0, help='lockstep sim time, s')
    parser.add_argument('--realtime-s', type=float, default=5.0, help='real-time run, s')
    parser.add_argument('--profile', default='paper_like')
    args = parser.parse_args(sys.argv[1:] if argv is None else argv)
    from dobhsmic.tools.bringup import ensure_ros_environment

    ensure_ros_environment(announce=sys.stderr)
    lock = run('lockstep', args.sim_s, args.profile)
    print(f"lockstep: {lock.get('cycles')} cycles in {lock.get('wall_s', 0):.2f} s wall: "
          f"sim/wall = {lock.get('sim_over_wall', float('nan')):.3f}; per-cycle latency "
          f"(joint state -> command, observer + controller + DDS) median "
          f"{lock.get('latency_ms_median', float('nan')):.3f} ms, p99 "
          f"{lock.get('latency_ms_p99', float('nan')):.3f} ms")
    if args.realtime_s > 0:
        rt = run('realtime', args.realtime_s, args.profile)
        print(f"realtime: {rt.get('late_cycles')} late cycles of "
              f"{int(args.realtime_s * 1000)} at 1 kHz (fraction "
              f"{rt.get('late_fraction', float('nan')):.4f}); commands are not paired "
              f"one-to-one with joint states in real time, so no latency is given")
    return 0


if __name__ == '__main__':
    sys.exit(main())
