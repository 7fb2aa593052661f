"""One simulator control cycle, :meth:`SimulatedRobot.step`, against bare ``mj_step`` x 2.

The ``paper_like`` profile with the tool pressing on the planar workpiece while the
command moves along a slow joint ramp (contact, friction, noise all active).

Baselines, in the same run:

* ``replay``: the exact physics states of the timed cycles (recorded before each physics
  step: ``mjSTATE_INTEGRATION``, which includes the controls, the applied forces and the
  solver warm start, and the friction slope in ``dof_damping``) restored into a second
  ``MjData`` and stepped with bare ``mujoco.mj_step`` (sensors on), so the baseline does
  the same physics work as the cycle (the contact solver's cost depends on the state);
* ``static``: two bare ``mj_step`` calls on a held state (what the issue's first figure
  used; cheaper physics than a moving contact).
"""

from __future__ import annotations

import time

import mujoco
import numpy as np

from benchmarks.common import median, percentile


def measure(cycles: int = 3000) -> dict[str, float]:
    """Time the cycle and its baselines; return the figures of one repeat (microseconds).

    Args:
        cycles: Timed cycles.

    Returns:
        ``step_us`` (median), ``step_p99_us``, ``replay_us`` (median bare physics of the
        same cycles), ``static_us``, ``ratio`` (step over replay, median of per-cycle
        ratios), ``static_ratio``.
    """
    from sim_bridge.profile import SimProfile
    import sim_bridge.simulator as simulator
    from sim_bridge.world import PlanarWorkpiece, WorldConfig

    profile = SimProfile.load('paper_like')
    world = WorldConfig(PlanarWorkpiece(surface_height_m=0.25))
    sim = simulator.SimulatedRobot(world, profile, seed=0, q_initial=np.zeros(6))
    q0 = sim.world.contact_pose(0.40, 0.0, 0.0015)
    ramp = np.array([2e-6, 0.0, 0.0, 0.0, 0.0, 2e-6])      # joint 1: an arc at constant z
    commands = [q0 + ramp * k for k in range(cycles)]
    m = sim.model
    spec = mujoco.mjtState.mjSTATE_INTEGRATION
    size = mujoco.mj_stateSize(m, spec)
    states = np.empty((cycles * profile.substeps, size))
    damping = np.empty((cycles * profile.substeps, m.nv))
    real_step = simulator._mj_step
    counter = [0]

    def recording_step(model: mujoco.MjModel, data: mujoco.MjData) -> None:
        i = counter[0]
        mujoco.mj_getState(model, data, states[i], spec)
        damping[i] = model.dof_damping
        counter[0] = i + 1
        real_step(model, data)

    # Pass 1 (untimed): record the physics state before every physics step.
    sim.reset(q0)
    sim.settle(200)
    simulator._mj_step = recording_step
    try:
        for q in commands:
            sim.step(q)
    finally:
        simulator._mj_step = real_step
    # Pass 2: the same cycles (bit-identical), timed; after each, its baseline: bare
    # mj_step on the recorded states in a second MjData (interleaved: drifts cancel).
    sim.reset(q0)
    sim.settle(200)
    data = mujoco.MjData(m)
    sub = profile.substeps
    clock = time.perf_counter_ns
    step_ns = np.empty(cycles)
    replay_ns = np.zeros(cycles)
    for k, q in enumerate(commands):
        t0 = clock()
        sim.step(q)
        step_ns[k] = clock() - t0
        saved = m.dof_damping.copy()
        for i in range(k * sub, (k + 1) * sub):
            mujoco.mj_setState(m, data, states[i], spec)
            m.dof_damping[:] = damping[i]
            t0 = clock()
            mujoco.mj_step(m, data)
            replay_ns[k] += clock() - t0
        m.dof_damping[:] = saved
    static_ns = np.empty(min(cycles, 2000))
    mujoco.mj_setState(m, data, states[0], spec)
    for k in range(static_ns.size):
        t0 = clock()
        for _ in range(sub):
            mujoco.mj_step(m, data)
        static_ns[k] = clock() - t0
    step, replay, static = step_ns * 1e-3, replay_ns * 1e-3, static_ns * 1e-3
    return {'step_us': median(step), 'step_p99_us': percentile(step, 99),
            'replay_us': median(replay), 'static_us': median(static),
            'ratio': median(step / replay), 'static_ratio': median(step) / median(static),
            'in_contact': float(sim.signals().in_contact)}
