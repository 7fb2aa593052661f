"""The 1 ms cycle of the algorithm: ``observer.update`` + ``pipeline.step`` (HSMIC + IK).

The loop of the in-process runner: separate nominal ``RobotDynamics`` for the observer and
the pipeline, the pipeline fed with the observer's wrench, HSMIC in its active phase, the
reference a 10 mm/s line, and a moving contact state (a first-order lag plant following the
command with encoder noise, measured torques from the model with a -35 N contact force and
noise). The plant is not timed.

Baseline, timed right after each cycle on the same state (interleaved, so load drifts
cancel in the ratio): the raw Pinocchio calls of the cycle on their own ``pin.Data``, as
the issue counts them: the observer's (CRBA, Coriolis matrix, Jacobian, gravity), the
controller's eq. 6 terms (the same plus the Jacobian's time variation and the frame
placement) and a converged one-iteration IK warm start (two errors, one Jacobian, one
kinematic pass). ``strict`` is the smaller baseline of one shared pass (eq. 6 terms once
plus the IK): what a cycle needs at the least.
"""

from __future__ import annotations

import gc
import math
from pathlib import Path
import time
from typing import Any

import numpy as np
import pinocchio as pin

from benchmarks.common import Array, median, percentile

ROOT = Path(__file__).resolve().parents[1]
URDF = str(ROOT / 'description' / 'rb03a1_like_nominal_paper_like.urdf')
Q0 = np.deg2rad([0.0, 30.0, -30.0, 0.0, 90.0, 0.0])
COULOMB_NM = [2.0, 2.0, 1.2, 0.3, 0.25, 0.15]
VISCOUS_NM_S_RAD = [1.2, 1.5, 0.8, 0.25, 0.2, 0.12]
K_I = [1.0, 10.0, 5.0, 0.5, 1.0, 0.01]
DT_S = 1e-3
WARMUP = 200


def _objects() -> tuple[Any, Any, Any]:
    """``(observer, pipeline, friction)`` of the cycle (no start-up delay: HSMIC active)."""
    from dobhsmic.core.config import ControllerConfig, StartupConfig
    from dobhsmic.core.dynamics import RobotDynamics
    from dobhsmic.core.friction import FrictionModel
    from dobhsmic.core.hsmic import HsmicController
    from dobhsmic.core.ik import IKSolver
    from dobhsmic.core.observer import MomentumObserver, ObserverConfig
    from dobhsmic.core.pipeline import ForceControlPipeline
    from dobhsmic.core.trajectory import LinearSegment

    friction = FrictionModel(COULOMB_NM, VISCOUS_NM_S_RAD)
    obs_dyn = RobotDynamics.from_urdf(URDF)
    ctl_dyn = RobotDynamics.from_urdf(URDF)
    observer = MomentumObserver(obs_dyn, ObserverConfig(gains_per_s=K_I, dt_s=DT_S,
                                                        friction=friction))
    start = ctl_dyn.frame_pose(Q0)
    end = start.copy()
    end[0, 3] += 0.15
    cfg = ControllerConfig(startup=StartupConfig(engage_delay_s=0.0, ramp_s=0.0))
    pipe = ForceControlPipeline(ctl_dyn, IKSolver(ctl_dyn), HsmicController(cfg),
                                LinearSegment(start, end, speed_m_s=0.01), cfg)
    pipe.reset(Q0)
    return observer, pipe, friction


class _Raw:
    """The raw Pinocchio calls of one cycle on their own data (see module docstring)."""

    def __init__(self) -> None:
        model = pin.buildModelFromUrdf(URDF)
        from dobhsmic.core.description import JOINT_NAMES
        from dobhsmic.core.urdf_drives import read_transmissions

        ratio, inertia = read_transmissions(URDF, JOINT_NAMES)
        model.armature[:] = inertia * ratio * ratio
        self.model = model
        self.data = model.createData()
        self.ik_data = model.createData()
        self.fid = model.getFrameId('tool0')
        pin.framesForwardKinematics(model, self.ik_data, Q0)

    def observer(self, q: Array, dq: Array) -> None:
        m, d, f = self.model, self.data, self.fid
        pin.crba(m, d, q)
        pin.computeCoriolisMatrix(m, d, q, dq)
        pin.getFrameJacobian(m, d, f, pin.LOCAL)
        pin.computeGeneralizedGravity(m, d, q)

    def cartesian(self, q: Array, dq: Array) -> None:
        m, d, f = self.model, self.data, self.fid
        pin.crba(m, d, q)
        pin.computeCoriolisMatrix(m, d, q, dq)
        pin.getFrameJacobian(m, d, f, pin.LOCAL)
        pin.getFrameJacobianTimeVariation(m, d, f, pin.LOCAL)
        pin.updateFramePlacement(m, d, f)
        pin.computeGeneralizedGravity(m, d, q)

    def ik(self, target: pin.SE3, q_solution: Array) -> None:
        # A converged one-iteration warm start: the seed's kinematics are kept from the
        # previous solve; its error and Jacobian, one pass at the update and its error.
        m, d, f = self.model, self.ik_data, self.fid
        pin.log6(d.oMf[f].actInv(target))
        pin.getFrameJacobian(m, d, f, pin.LOCAL)
        pin.computeJointJacobians(m, d, q_solution)
        pin.log6(pin.updateFramePlacement(m, d, f).actInv(target))


def measure(cycles: int = 3000, seed: int = 0) -> dict[str, float]:
    """Run the closed loop and return the figures of one repeat (microseconds).

    Args:
        cycles: Timed cycles (after :data:`WARMUP`).
        seed: Seed of the plant noise.

    Returns:
        ``cycle_us`` (median), ``cycle_p99_us``, ``raw_us`` (median of the issue's
        baseline), ``strict_raw_us``, ``ratio`` (median of the per-cycle ratios),
        ``p99_over_median``, ``observer_us``, ``pipeline_us``.
    """
    from dobhsmic.core.dynamics import RobotDynamics

    true_dyn = RobotDynamics.from_urdf(URDF)
    raw = _Raw()
    observer, pipe, friction = _objects()
    rng = np.random.default_rng(seed)
    q, dq, ddq = Q0.copy(), np.zeros(6), np.zeros(6)
    n = cycles + WARMUP
    t_obs, t_pipe, t_raw, t_strict = (np.empty(n) for _ in range(4))
    clock = time.perf_counter_ns
    gc.disable()
    try:
        for k in range(n):
            t = k * DT_S
            f_ext = np.array([0.5 * math.sin(3.0 * t), 0.3, -35.0 - 3.0 * math.sin(6.0 * t),
                              0.02, -0.01, 0.005]) + rng.normal(scale=0.05, size=6)
            tau = (true_dyn.mass_matrix(q).dot(ddq) + true_dyn.coriolis_matrix(q, dq).dot(dq)
                   + true_dyn.gravity(q) + friction.torque(dq)
                   - true_dyn.jacobian(q).T.dot(f_ext) + rng.normal(scale=0.05, size=6))
            t0 = clock()
            est = observer.update(q, dq, tau)
            t1 = clock()
            out = pipe.step(t, q, dq, est.wrench_tool0)
            t2 = clock()
            target = pin.SE3(out.pose_command)
            t3 = clock()
            raw.observer(q, dq)
            t4 = clock()
            raw.cartesian(q, dq)
            raw.ik(target, out.q_command)
            t6 = clock()
            t_obs[k], t_pipe[k] = t1 - t0, t2 - t1
            t_raw[k], t_strict[k] = t6 - t3, t6 - t4
            q_new = q + 0.6 * (out.q_command - q) + rng.normal(scale=2e-6, size=6)
            dq_new = (q_new - q) / DT_S
            ddq = (dq_new - dq) / DT_S
            q, dq = q_new, dq_new
    finally:
        gc.enable()
    sl = slice(WARMUP, None)
    cycle = (t_obs[sl] + t_pipe[sl]) * 1e-3
    base = t_raw[sl] * 1e-3
    med = median(cycle)
    return {'cycle_us': med, 'cycle_p99_us': percentile(cycle, 99),
            'raw_us': median(base), 'strict_raw_us': median(t_strict[sl] * 1e-3),
            'ratio': median(cycle / base), 'strict_ratio': median(cycle / (t_strict[sl] * 1e-3)),
            'p99_over_median': percentile(cycle, 99) / med,
            'observer_us': median(t_obs[sl] * 1e-3), 'pipeline_us': median(t_pipe[sl] * 1e-3)}
