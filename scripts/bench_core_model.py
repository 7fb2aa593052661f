#!/usr/bin/env python3
"""Benchmark of the model side of the 1 ms loop: observer update, IK warm start, raw calls.

Prints median and p99 (microseconds) of each, and the ratio of our call to the raw Pinocchio
calls it needs. Not a test: numbers depend on the machine and its load.

Usage: python scripts/bench_core_model.py [--samples 5000] [--urdf PATH]
"""

from __future__ import annotations

import argparse
from pathlib import Path
import sys

import numpy as np
import pinocchio as pin

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from bench_util import raw_cartesian_terms, timed  # noqa: E402

from dobhsmic.core.dynamics import RobotDynamics  # noqa: E402
from dobhsmic.core.friction import FrictionModel  # noqa: E402
from dobhsmic.core.ik import IKConfig, IKSolver  # noqa: E402
from dobhsmic.core.observer import MomentumObserver, ObserverConfig, TorqueCompensation  # noqa: E402


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--samples', type=int, default=5000)
    parser.add_argument('--urdf', default=str(ROOT / 'description' / 'rb03a1_like.urdf'))
    args = parser.parse_args(argv)
    n = args.samples

    dyn = RobotDynamics.from_urdf(args.urdf)
    model = dyn.model                       # raw reference on its own data
    data, fid = model.createData(), model.getFrameId(dyn.tool_frame)
    rng = np.random.default_rng(0)
    q0 = np.array([0.1, 0.4, -0.6, 0.2, 0.9, 0.1])
    qs = q0 + 0.01 * np.sin(np.arange(n + 400)[:, None] * 0.01 + np.arange(6))
    dqs = 0.2 * np.cos(np.arange(n + 400)[:, None] * 0.01 + np.arange(6))
    taus = np.array([dyn.gravity(q) for q in qs[:50]])
    taus = np.resize(taus, (n + 400, 6)) + rng.normal(scale=0.1, size=(n + 400, 6))

    friction = FrictionModel([2.0, 2.0, 1.2, 0.3, 0.25, 0.15], [1.2, 1.5, 0.8, 0.25, 0.2, 0.12])
    config = ObserverConfig(gains_per_s=[1, 10, 5, 0.5, 1, 0.01], friction=friction)
    observer = MomentumObserver(dyn, config)
    observer.reset(qs[0], dqs[0])
    path = qs[::2] + rng.normal(scale=1e-4, size=qs[::2].shape)     # the recorded path
    comp_observer = MomentumObserver(dyn, config, compensation=TorqueCompensation(
        path, rng.normal(size=path.shape)))
    comp_observer.reset(qs[0], dqs[0])

    solver = IKSolver(dyn, IKConfig())
    # Targets 10 um / 10 urad apart, as the force controller produces per cycle.
    targets = []
    pose = dyn.frame_pose(q0)
    for _ in range(n + 400):
        step = np.eye(4)
        step[:3, 3] = rng.normal(scale=1e-5, size=3)
        step[:3, :3] = pin.exp3(rng.normal(scale=1e-5, size=3))
        pose = pose @ step
        targets.append(pose)
    ik_state = {'q': solver.solve(targets[0], q0).q}
    ik_iterations: list[int] = []

    def observer_update(i: int) -> object:
        return observer.update(qs[i], dqs[i], taus[i])

    def observer_comp_update(i: int) -> object:
        return comp_observer.update(qs[i], dqs[i], taus[i])

    def raw_observer(i: int) -> object:
        q, dq = qs[i], dqs[i]
        pin.crba(model, data, q)
        pin.computeCoriolisMatrix(model, data, q, dq)
        pin.getFrameJacobian(model, data, fid, pin.LOCAL)
        return pin.computeGeneralizedGravity(model, data, q)

    def ik_solve(i: int) -> object:
        result = solver.solve(targets[i + 1], ik_state['q'])
        ik_state['q'] = result.q
        ik_iterations.append(result.iterations)
        return result

    target_se3 = pin.SE3(targets[1])

    def raw_ik(i: int) -> object:
        # One DLS iteration + the convergence check from a warm start: the seed's kinematics
        # are kept from the previous solve, so 1 kinematic pass, 2 errors, 1 Jacobian.
        q = qs[i]
        current = data.oMf[fid]
        pin.log6(current.actInv(target_se3))
        pin.getFrameJacobian(model, data, fid, pin.LOCAL)
        pin.computeJointJacobians(model, data, q)
        current = pin.updateFramePlacement(model, data, fid)
        return pin.log6(current.actInv(target_se3))

    def cartesian(i: int) -> object:
        return dyn.cartesian(qs[i], dqs[i])

    def raw_cartesian(i: int) -> object:
        return raw_cartesian_terms(model, data, fid, qs[i], dqs[i])

    rows = [
        ('observer update', observer_update, raw_observer),
        (f'observer update + compensation ({len(path)} pts)', observer_comp_update, raw_observer),
        ('IK warm start (10 um steps)', ik_solve, raw_ik),
        ('RobotDynamics.cartesian (eq. 6)', cartesian, raw_cartesian),
    ]
    print(f'{"call":<50} {"median us":>10} {"p99 us":>9} {"raw med":>8} {"raw p99":>8} '
          f'{"ratio":>6}')
    medians = {}
    for name, ours, raw in rows:
        t_ours = timed(ours, n)
        t_raw = timed(raw, n)
        med, p99 = np.median(t_ours), np.percentile(t_ours, 99)
        rmed, rp99 = np.median(t_raw), np.percentile(t_raw, 99)
        medians[name] = med
        print(f'{name:<50} {med:10.2f} {p99:9.2f} {rmed:8.2f} {rp99:8.2f} {med / rmed:6.2f}')
    its = np.array(ik_iterations[-n:])
    print(f'IK iterations per solve: mean {its.mean():.2f}, max {its.max()}')
    total = medians['observer update'] + medians['IK warm start (10 um steps)']
    print(f'observer + IK median: {total:.2f} us (targets: 20 + 20 us; issue: observer + '
          f'controller + IK <= 60 us, timed as one cycle by scripts/bench_controller.py)')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
