#!/usr/bin/env python3
"""Time one controller update and one full pipeline cycle (dynamics + controller + IK).

Prints median and p99 (microseconds) of:

- ``dynamics.cartesian`` (the eq. 6 terms, computed once per cycle by the pipeline),
- ``HsmicController.update`` alone,
- ``IKSolver.solve`` warm-started (the per-cycle case),
- ``ForceControlPipeline.step`` (all of the above plus reference and safety clamps),

for the nominal paper_like model, in the HSMIC's active phase, along a 10 mm/s line. Not a
test: run it on a quiet machine (``python scripts/bench_controller.py [--cycles N]``).
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from dobhsmic.core.config import ControllerConfig, StartupConfig
from dobhsmic.core.dynamics import RobotDynamics
from dobhsmic.core.hsmic import CartesianState, HsmicController
from dobhsmic.core.ik import IKSolver
from dobhsmic.core.pipeline import ForceControlPipeline
from dobhsmic.core.trajectory import LinearSegment

URDF = 'description/rb03a1_like_nominal_paper_like.urdf'
Q0 = np.deg2rad([0.0, 30.0, -30.0, 0.0, 90.0, 0.0])


def _stats(samples: list[float]) -> str:
    arr = np.array(samples) * 1e6
    return f'median {np.median(arr):7.1f} us   p99 {np.percentile(arr, 99):7.1f} us'


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--cycles', type=int, default=3000)
    args = parser.parse_args()
    n = args.cycles
    dyn = RobotDynamics.from_urdf(URDF)
    ik = IKSolver(dyn)
    start = dyn.frame_pose(Q0)
    end = start.copy()
    end[0, 3] += 0.15
    traj = LinearSegment(start, end, speed_m_s=0.01)
    cfg = ControllerConfig(startup=StartupConfig(engage_delay_s=0.0, ramp_s=0.0))
    ctrl = HsmicController(cfg)
    pipe = ForceControlPipeline(dyn, ik, HsmicController(cfg), traj, cfg)
    pipe.reset(Q0)
    wrench = np.array([1.0, 0.5, -35.0, 0.01, 0.02, 0.0])
    dq = np.zeros(6)

    t_dyn, t_ctrl, t_ik, t_pipe = [], [], [], []
    q = Q0.copy()
    perf = time.perf_counter
    for k in range(n):
        t = 1.0 + k * 1e-3
        t0 = perf()
        cd = dyn.cartesian(q, dq)
        t1 = perf()
        ref = traj.sample(t)
        meas = CartesianState(cd.pose, cd.J.dot(dq))
        t2 = perf()
        ctrl.update(t, meas, ref, wrench, cd)
        t3 = perf()
        ik.solve(ref.pose, q)
        t4 = perf()
        out = pipe.step(t, q, dq, wrench)
        t5 = perf()
        dq = (out.q_command - q) / 1e-3
        q = out.q_command
        if k >= 50:
            t_dyn.append(t1 - t0)
            t_ctrl.append(t3 - t2)
            t_ik.append(t4 - t3)
            t_pipe.append(t5 - t4)
    print(f'cycles: {n - 50}')
    print(f'dynamics.cartesian          {_stats(t_dyn)}')
    print(f'HsmicController.update      {_stats(t_ctrl)}')
    print(f'IKSolver.solve (warm)       {_stats(t_ik)}')
    print(f'ForceControlPipeline.step   {_stats(t_pipe)}')


if __name__ == '__main__':
    main()
