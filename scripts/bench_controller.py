#!/usr/bin/env python3
"""Time the real 1 ms cycle: ``observer.update`` then ``pipeline.step`` (HSMIC + IK).

Issue #3 (Speed): one observer update plus one controller update including IK, median
<= 60 us on the 2-core machine. The loop is the one of ``sim_bridge/experiment.py``: separate
nominal ``RobotDynamics`` objects for the observer and the pipeline, the pipeline fed with the
observer's wrench, HSMIC in its active phase, the reference a 10 mm/s line, and a moving
contact state (a first-order lag plant following the command with encoder noise, measured
torques from the model with a -35 N contact force and noise). The plant is not timed.

Printed (microseconds): median and p99 of

1. the cycle: ``MomentumObserver.update``, ``ForceControlPipeline.step`` and their sum;
2. the parts of ``step`` replayed on the recorded states with fresh objects:
   ``dynamics.cartesian``, ``trajectory.sample``, ``HsmicController.update``
   and the warm-started IK;
3. beside each, the raw Pinocchio calls it needs on the same states, and the ratio
   ours / raw of the medians.

Not a test: numbers depend on the machine and its load
(``python scripts/bench_controller.py [--cycles N] [--repeat R]``; the best of ``R`` runs of
the cycle is reported).
"""

from __future__ import annotations

import argparse
from collections.abc import Callable
import gc
import math
from pathlib import Path
import sys
import time

import numpy as np
from numpy.typing import NDArray
import pinocchio as pin

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import bench_util  # noqa: E402

from dobhsmic.core.config import ControllerConfig, StartupConfig  # noqa: E402
from dobhsmic.core.dynamics import RobotDynamics  # noqa: E402
from dobhsmic.core.friction import FrictionModel  # noqa: E402
from dobhsmic.core.hsmic import CartesianState, HsmicController  # noqa: E402
from dobhsmic.core.ik import IKSolver  # noqa: E402
from dobhsmic.core.observer import MomentumObserver, ObserverConfig  # noqa: E402
from dobhsmic.core.pipeline import ForceControlPipeline  # noqa: E402
from dobhsmic.core.trajectory import LinearSegment  # noqa: E402

Array = NDArray[np.float64]
URDF = str(ROOT / 'description' / 'rb03a1_like_nominal_paper_like.urdf')
Q0 = np.deg2rad([0.0, 30.0, -30.0, 0.0, 90.0, 0.0])
FRICTION = FrictionModel([2.0, 2.0, 1.2, 0.3, 0.25, 0.15], [1.2, 1.5, 0.8, 0.25, 0.2, 0.12])
K_I = [1.0, 10.0, 5.0, 0.5, 1.0, 0.01]
DT_S = 1e-3
WARMUP = 200


def _stats(us: Array) -> tuple[float, float]:
    return float(np.median(us)), float(np.percentile(us, 99))


def _row(name: str, ours: Array, raw: Array | None = None) -> str:
    med, p99 = _stats(ours)
    text = f'{name:<34} {med:8.1f} {p99:8.1f}'
    if raw is not None:
        rmed, rp99 = _stats(raw)
        text += f' {rmed:8.1f} {rp99:8.1f} {med / rmed:6.2f}'
    return text


def _objects(startup: StartupConfig) -> tuple[MomentumObserver, ForceControlPipeline]:
    obs_dyn = RobotDynamics.from_urdf(URDF)
    ctl_dyn = RobotDynamics.from_urdf(URDF)
    observer = MomentumObserver(obs_dyn, ObserverConfig(gains_per_s=K_I, dt_s=DT_S,
                                                        friction=FRICTION))
    start = ctl_dyn.frame_pose(Q0)
    end = start.copy()
    end[0, 3] += 0.15
    cfg = ControllerConfig(startup=startup)
    pipe = ForceControlPipeline(ctl_dyn, IKSolver(ctl_dyn), HsmicController(cfg),
                                LinearSegment(start, end, speed_m_s=0.01), cfg)
    pipe.reset(Q0)
    return observer, pipe


def run_cycle(n: int, seed: int = 0) -> dict[str, Array]:
    """Closed loop of ``n`` cycles; returns per-cycle times (us) and the recorded states."""
    true_dyn = RobotDynamics.from_urdf(URDF)
    rng = np.random.default_rng(seed)
    observer, pipe = _objects(StartupConfig(engage_delay_s=0.0, ramp_s=0.0))
    q, dq, ddq = Q0.copy(), np.zeros(6), np.zeros(6)
    rec: dict[str, list[object]] = {k: [] for k in (
        't_obs', 't_pipe', 't', 'q', 'dq', 'tau', 'wrench', 'pose_cmd', 'q_cmd_prev', 'q_cmd')}
    clock = time.perf_counter_ns
    q_cmd_prev = Q0.copy()
    gc.disable()
    try:
        for k in range(n + WARMUP):
            t = k * DT_S
            f_ext = np.array([0.5 * math.sin(3.0 * t), 0.3, -35.0 - 3.0 * math.sin(6.0 * t),
                              0.02, -0.01, 0.005]) + rng.normal(scale=0.05, size=6)
            tau = (true_dyn.mass_matrix(q).dot(ddq) + true_dyn.coriolis_matrix(q, dq).dot(dq)
                   + true_dyn.gravity(q) + FRICTION.torque(dq)
                   - true_dyn.jacobian(q).T.dot(f_ext) + rng.normal(scale=0.05, size=6))
            t0 = clock()
            est = observer.update(q, dq, tau)
            t1 = clock()
            out = pipe.step(t, q, dq, est.wrench_tool0)
            t2 = clock()
            if k >= WARMUP:
                rec['t_obs'].append((t1 - t0) * 1e-3)
                rec['t_pipe'].append((t2 - t1) * 1e-3)
                for key, val in (('t', t), ('q', q), ('dq', dq), ('tau', tau),
                                 ('wrench', est.wrench_tool0), ('pose_cmd', out.pose_command),
                                 ('q_cmd_prev', q_cmd_prev), ('q_cmd', out.q_command)):
                    rec[key].append(val)
            q_cmd_prev = out.q_command
            q_new = q + 0.6 * (out.q_command - q) + rng.normal(scale=2e-6, size=6)
            dq_new = (q_new - q) / DT_S
            ddq = (dq_new - dq) / DT_S
            q, dq = q_new, dq_new
    finally:
        gc.enable()
    return {k: np.array(v) for k, v in rec.items()}


def timed(fn: Callable[[int], object], n: int) -> Array:
    """Per-call wall times (us) of ``fn(i)``, i = 0..n-1, after a short warm-up."""
    return bench_util.timed(fn, n, warmup=min(WARMUP, n))


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=(__doc__ or '').splitlines()[0])
    parser.add_argument('--cycles', type=int, default=3000)
    parser.add_argument('--repeat', type=int, default=2)
    args = parser.parse_args(argv)
    n = args.cycles

    runs = [run_cycle(n, seed=0) for _ in range(max(args.repeat, 1))]
    rec = min(runs, key=lambda r: float(np.median(r['t_obs'] + r['t_pipe'])))
    t_obs, t_pipe = rec['t_obs'], rec['t_pipe']

    # Parts of step() and raw Pinocchio calls, replayed on the recorded states.
    dyn = RobotDynamics.from_urdf(URDF)
    model = dyn.model                       # raw reference on its own data
    data, fid = model.createData(), model.getFrameId(dyn.tool_frame)
    ik = IKSolver(dyn)
    ik_data = model.createData()
    cfg = ControllerConfig(startup=StartupConfig(engage_delay_s=0.0, ramp_s=0.0))
    ctrl = HsmicController(cfg)
    start = dyn.frame_pose(Q0)
    end = start.copy()
    end[0, 3] += 0.15
    traj = LinearSegment(start, end, speed_m_s=0.01)
    qs, dqs, wrenches = rec['q'], rec['dq'], rec['wrench']
    poses, seeds = rec['pose_cmd'], rec['q_cmd_prev']
    targets = [pin.SE3(p) for p in poses]
    cds = [dyn.cartesian(qs[i], dqs[i]) for i in range(n)]
    ts = rec['t']
    refs = [traj.sample(float(ts[i])) for i in range(n)]
    meas = [CartesianState(cds[i].pose, cds[i].J.dot(dqs[i])) for i in range(n)]

    def raw_observer(i: int) -> object:
        q, dq = qs[i], dqs[i]
        pin.crba(model, data, q)
        pin.computeCoriolisMatrix(model, data, q, dq)
        pin.getFrameJacobian(model, data, fid, pin.LOCAL)
        return pin.computeGeneralizedGravity(model, data, q)

    def cartesian(i: int) -> object:
        return dyn.cartesian(qs[i], dqs[i])

    def raw_cartesian(i: int) -> object:
        return bench_util.raw_cartesian_terms(model, data, fid, qs[i], dqs[i])

    def sample(i: int) -> object:
        return traj.sample(float(ts[i]))

    def controller(i: int) -> object:
        return ctrl.update(float(ts[i]), meas[i], refs[i], wrenches[i], cds[i])

    def ik_solve(i: int) -> object:
        return ik.solve(poses[i], seeds[i])

    def raw_ik(i: int) -> object:
        # Minimum of a converged one-iteration warm start: the seed's kinematics (kept from
        # the previous solve), its error and Jacobian, one pass at the update and its error.
        cur = ik_data.oMf[fid]
        pin.log6(cur.actInv(targets[i]))
        pin.getFrameJacobian(model, ik_data, fid, pin.LOCAL)
        pin.computeJointJacobians(model, ik_data, rec['q_cmd'][i])
        cur = pin.updateFramePlacement(model, ik_data, fid)
        return pin.log6(cur.actInv(targets[i]))

    parts = [
        ('  dynamics.cartesian', timed(cartesian, n), timed(raw_cartesian, n)),
        ('  trajectory.sample', timed(sample, n), None),
        ('  HsmicController.update', timed(controller, n), None),
        ('  IKSolver.solve (warm)', timed(ik_solve, n), timed(raw_ik, n)),
    ]
    raw_obs = timed(raw_observer, n)
    raw_pipe = parts[0][2] + parts[3][2]      # type: ignore[operator]
    its = [ik.solve(poses[i], seeds[i]).iterations for i in range(n)]

    print(f'cycles: {n} (best of {len(runs)} runs), HSMIC active, 10 mm/s line, contact')
    print(f'{"":<34} {"median":>8} {"p99":>8} {"raw med":>8} {"raw p99":>8} {"ratio":>6}')
    print(_row('MomentumObserver.update', t_obs, raw_obs))
    print(_row('ForceControlPipeline.step', t_pipe, raw_pipe))
    for name, ours, raw in parts:
        print(_row(name, ours, raw))
    total = t_obs + t_pipe
    print(_row('observer + pipeline (cycle)', total, raw_obs + raw_pipe))
    print(f'IK iterations per solve: mean {np.mean(its):.2f}, max {max(its)}')
    med = float(np.median(total))
    print(f'target: observer + controller + IK median <= 60 us: '
          f'{"met" if med <= 60.0 else "NOT met"} ({med:.1f} us)')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
