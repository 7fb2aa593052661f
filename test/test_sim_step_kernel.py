"""The compiled simulator cycle (sim_bridge.step_kernel) against the reference list code.

Every output of :meth:`SimulatedRobot.step` and :meth:`SimulatedRobot.reset` must be
bit-identical to :class:`sim_step_reference.ReferenceSimulator` (the pure-Python cycle the
kernels replaced) for each profile variant that takes a different branch: command delay
and feed-forward on/off, 1, 2 and 4 physics steps per cycle, Stribeck friction, no encoder
quantization, no noise; with contact, clamped commands, list inputs and a re-seeded reset.
The kernels also run interpreted (``DOBHSMIC_JIT=0``) with the same bits.
"""

from __future__ import annotations

import dataclasses
import json
import os
from pathlib import Path
import subprocess
import sys
from typing import Any

import numpy as np
import pytest

from dobhsmic.core.errors import InputError
from sim_bridge.profile import SimProfile
from sim_bridge.simulator import SimulatedRobot
from sim_bridge.world import PlanarWorkpiece, WorldConfig

sys.path.insert(0, str(Path(__file__).parent))
from sim_step_reference import FIELDS, ReferenceSimulator  # noqa: E402

FLAGS = ('t_s', 'command_clamped', 'clamp_count', 'in_contact')


def _variant(name: str) -> SimProfile:
    p = SimProfile.load('paper_like')
    rep = dataclasses.replace
    return {
        'paper_like': p,
        'ideal': SimProfile.load('ideal'),
        'no_delay_no_feedforward': rep(p, servo=rep(p.servo, command_delay_cycles=0,
                                                     velocity_feedforward=False)),
        'delay_3': rep(p, servo=rep(p.servo, command_delay_cycles=3)),
        'one_physics_step': rep(p, physics_dt_s=1e-3),
        'four_physics_steps': rep(p, physics_dt_s=2.5e-4),
        'stribeck': rep(p, friction=rep(p.friction, stribeck_peak_ratio=1.5)),
        'no_quantization': rep(p, signals=rep(p.signals, encoder_bits_per_motor_rev=0)),
    }[name]


def _commands(q0: np.ndarray, upper: np.ndarray, n: int) -> list[Any]:
    """A slow multi-joint motion with a burst of clamped commands; every third as a list."""
    ramp = np.resize([2e-5, -1e-5, 0.0, 1e-5, 0.0, 2e-5], q0.size)
    out: list[Any] = []
    for k in range(n):
        q = q0 + ramp * k + 1e-3 * np.sin(0.01 * k)
        if n // 3 <= k < n // 3 + 10:
            q[4] = upper[4] + 0.1
        out.append(q.tolist() if k % 3 == 0 else q)
    return out


def _record(signals: Any) -> dict[str, Any]:
    if isinstance(signals, dict):
        return signals
    out = {f: np.array(getattr(signals, f)) for f in FIELDS}
    out.update({f: getattr(signals, f) for f in FLAGS})
    return out


def _run(sim: Any, n: int, reseed_at: int, seed: int,
         q0: np.ndarray | None = None) -> list[dict[str, Any]]:
    q0 = sim.world.contact_pose(0.40, 0.0, 0.0015) if q0 is None else q0
    rows = [_record(sim.reset(q0))]
    for k, q in enumerate(_commands(q0, sim.world.upper_rad, n)):
        rows.append(_record(sim.step(q)))
        if k == reseed_at:
            rows.append(_record(sim.reset(None, seed + 7)))
    return rows


def _assert_identical(ours: list[dict[str, Any]], ref: list[dict[str, Any]]) -> None:
    assert len(ours) == len(ref)
    for k, (a, b) in enumerate(zip(ours, ref)):
        for f in FIELDS:
            assert a[f].tobytes() == b[f].tobytes(), (
                f'cycle {k} {f}: max diff {np.max(np.abs(a[f] - b[f]))}')
        for f in FLAGS:
            assert a[f] == b[f], f'cycle {k} {f}: {a[f]} != {b[f]}'


@pytest.mark.parametrize('variant', ['paper_like', 'ideal', 'no_delay_no_feedforward',
                                     'delay_3', 'one_physics_step', 'four_physics_steps',
                                     'stribeck', 'no_quantization'])
def test_step_bit_identical_to_reference(variant: str) -> None:
    profile = _variant(variant)
    world = WorldConfig(PlanarWorkpiece(surface_height_m=0.25))
    n = 1500        # > one noise block (1024 cycles), so the block refill is covered
    ours = _run(SimulatedRobot(world, profile, seed=3, q_initial=np.zeros(6)), n, 1100, 3)
    ref = _run(ReferenceSimulator(world, profile, seed=3, q_initial=np.zeros(6)), n, 1100, 3)
    _assert_identical(ours, ref)
    assert any(r['in_contact'] for r in ours) and any(r['command_clamped'] for r in ours)


def test_panda_with_held_fingers_bit_identical_to_reference() -> None:
    """Seven joints and two extra (finger) joints held by their own actuators."""
    profile = SimProfile.load('paper_like')
    world = WorldConfig(None, arm='panda')
    ours_sim = SimulatedRobot(world, profile, seed=4, q_initial=np.zeros(7))
    q0 = 0.5 * (ours_sim.world.lower_rad + ours_sim.world.upper_rad)
    ours = _run(ours_sim, 1100, 700, 4, q0)
    ref = _run(ReferenceSimulator(world, profile, seed=4, q_initial=np.zeros(7)), 1100, 700,
               4, q0)
    _assert_identical(ours, ref)
    assert ours[0]['q_rad'].shape == (7,) and ours_sim.extra_joint_names


def test_rejected_command_changes_nothing() -> None:
    """A non-finite or wrong-size command raises and leaves the state untouched."""
    world = WorldConfig(PlanarWorkpiece(surface_height_m=0.25))
    profile = SimProfile.load('paper_like')
    sim = SimulatedRobot(world, profile, seed=1, q_initial=np.zeros(6))
    ref = ReferenceSimulator(world, profile, seed=1, q_initial=np.zeros(6))
    q0 = sim.world.contact_pose(0.40, 0.0, 0.0015)
    rows = [(_record(sim.reset(q0)), ref.reset(q0))]
    bad = q0.copy()
    bad[2] = np.nan
    for wrong in (bad, q0[:5], np.array([q0, q0])):
        with pytest.raises(InputError):
            sim.step(wrong)
    rows += [(_record(sim.step(q0 + 1e-4)), ref.step(q0 + 1e-4)) for _ in range(50)]
    ours, theirs = zip(*rows)
    _assert_identical(list(ours), list(theirs))


def test_friction_matches_reference() -> None:
    world = WorldConfig(PlanarWorkpiece(surface_height_m=0.25))
    profile = _variant('stribeck')
    sim = SimulatedRobot(world, profile, seed=0, q_initial=np.zeros(6))
    ref = ReferenceSimulator(world, profile, seed=0, q_initial=np.zeros(6))
    for v in np.linspace(-0.05, 0.05, 41):
        dq = np.array([v, -v, 2 * v, 0.5 * v, v * v, -3 * v])
        tau_f, slope = sim.friction(dq)
        ref_slope, applied = ref._friction(dq.tolist())
        assert slope.tobytes() == np.array(ref_slope).tobytes()
        expected = [s * x - a for s, x, a in zip(ref_slope, dq.tolist(), applied)]
        assert tau_f.tobytes() == np.array(expected).tobytes()


_INTERPRETED = """
import json, sys
import numpy as np
from sim_bridge.profile import SimProfile
from sim_bridge.simulator import SimulatedRobot
from sim_bridge.world import PlanarWorkpiece, WorldConfig
from dobhsmic.core.jit import JIT_ENABLED
FIELDS = %r
def flat(s):
    return np.concatenate([getattr(s, f) for f in FIELDS]).tolist()
sim = SimulatedRobot(WorldConfig(PlanarWorkpiece(surface_height_m=0.25)),
                     SimProfile.load('paper_like'), seed=2, q_initial=np.zeros(6))
q0 = sim.world.contact_pose(0.40, 0.0, 0.0015)
rows = [flat(sim.reset(q0))]
for k in range(60):
    rows.append(flat(sim.step(q0 + 1e-5 * k)))
print(json.dumps({'jit': JIT_ENABLED, 'rows': [[float(x).hex() for x in r] for r in rows]}))
"""


def _subprocess_rows(jit: str) -> dict[str, Any]:
    env = dict(os.environ, DOBHSMIC_JIT=jit)
    done = subprocess.run([sys.executable, '-c', _INTERPRETED % (FIELDS,)], env=env, check=True,
                          capture_output=True, text=True, timeout=300)
    return json.loads(done.stdout.strip().splitlines()[-1])  # type: ignore[no-any-return]


def test_interpreted_kernels_give_the_same_bits() -> None:
    """``DOBHSMIC_JIT=0`` (no numba) runs the same kernels as Python: the same outputs."""
    interpreted = _subprocess_rows('0')
    compiled = _subprocess_rows('1')
    assert interpreted['jit'] is False
    assert interpreted['rows'] == compiled['rows']
