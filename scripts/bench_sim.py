#!/usr/bin/env python3
"""Benchmark one 1 ms control cycle of the in-process simulator (physics + signals).

Prints the median and 99th percentile of :meth:`sim_bridge.simulator.SimulatedRobot.step`
for the ``paper_like`` profile with the tool pressing on the planar workpiece while the
command moves along a slow joint ramp (so contact, friction and noise are all active), and
the time of the bare MuJoCo physics steps for comparison. Target: median <= 30 us.

Usage: ``python scripts/bench_sim.py [--cycles N] [--profile NAME]``
"""

from __future__ import annotations

import argparse
import time

import mujoco
import numpy as np

from sim_bridge.profile import SimProfile
from sim_bridge.simulator import SimulatedRobot
from sim_bridge.world import PlanarWorkpiece, WorldConfig


def main() -> int:
    """Run the benchmark and print the statistics."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--cycles', type=int, default=5000, help='timed control cycles')
    parser.add_argument('--profile', default='paper_like', help='simulation profile')
    args = parser.parse_args()
    profile = SimProfile.load(args.profile)
    world = WorldConfig(PlanarWorkpiece(surface_height_m=0.25))
    sim = SimulatedRobot(world, profile, seed=0, q_initial=np.zeros(6))
    q0 = sim.world.contact_pose(0.40, 0.0, 0.0015)
    sim.reset(q0)
    sim.settle(200)
    ramp = np.array([2e-6, 0.0, 0.0, 0.0, 0.0, 2e-6])     # joint 1: an arc at constant z
    times = np.empty(args.cycles)
    for k in range(args.cycles):
        q_cmd = q0 + ramp * k
        t0 = time.perf_counter()
        sim.step(q_cmd)
        times[k] = time.perf_counter() - t0
    model, data = sim.model, sim.data
    phys = np.empty(min(args.cycles, 2000))
    for k in range(phys.size):
        t0 = time.perf_counter()
        mujoco.mj_step(model, data, profile.substeps)
        phys[k] = time.perf_counter() - t0
    us = 1e6
    print(f'profile {profile.name}: {args.cycles} cycles of {profile.substeps} physics steps')
    print(f'step(): median {np.median(times) * us:.1f} us, p99 {np.percentile(times, 99) * us:.1f}'
          f' us (target median <= 30 us)')
    print(f'bare mj_step x{profile.substeps}: median {np.median(phys) * us:.1f} us')
    print(f'in contact at the end: {sim.signals().in_contact}')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
