"""HSMIC (issue #3 item 5): eq. 21, the linear stage, and pure-math closed loops.

The closed loops use no MuJoCo: the commanded tool0 offset goes through a position servo
(one cycle of delay, then a first-order lag of 20 Hz bandwidth, like the paper_like drives)
and the environment is a linear spring of 20 kN/m along +Z of tool0 (pressing gives fz < 0
on the robot). The Cartesian model is a constant M_x (C_x = 0).
"""

from __future__ import annotations

import dataclasses
from types import SimpleNamespace

import numpy as np
import numpy.testing as npt
import pytest

from dobhsmic.core.config import ControllerConfig, StartupConfig
from dobhsmic.core.errors import InputError
from dobhsmic.core.force_controller import CartesianState, apply_offset_tool0, pose_error_tool0
from dobhsmic.core.gain_sets import load_gain_set
from dobhsmic.core.gains import HsmicGains
from dobhsmic.core.hsmic import (
    HsmicController,
    eq21_gains,
    hsmic_equations,
    linear_stage_matrix,
    switching,
)

K_ENV_N_M = 20000.0
M_X = np.diag([12.0, 9.0, 7.0, 0.04, 0.03, 0.02])
FAST = StartupConfig(engage_delay_s=0.0, ramp_s=0.0, max_adjust_speed_m_s=10.0,
                     max_adjust_rot_rad_s=100.0)


def config(unit: str = 'mm', fd: float = -40.0, startup: StartupConfig = FAST,
           ctrl: str = 'hsmic', **kw: object) -> ControllerConfig:
    gs = dataclasses.replace(load_gain_set('paper'), translation_unit=unit)
    return ControllerConfig(type=ctrl, gain_set=gs, desired_wrench_tool0=(0, 0, fd, 0, 0, 0),
                            startup=startup, **kw)  # type: ignore[arg-type]


def random_gains(rng: np.random.Generator) -> HsmicGains:
    return HsmicGains(
        selection=tuple(rng.integers(0, 2, 6).astype(float)),
        m_d=tuple(rng.uniform(0.5, 200, 6)), c_d=tuple(rng.uniform(0.1, 20, 6)),
        k_d=tuple(rng.uniform(0, 20, 6)), c1=tuple(rng.uniform(0, 1, 6)),
        c2=tuple(rng.uniform(1e-3, 1, 6) * rng.choice([-1, 1], 6)),
        a=tuple(-rng.uniform(0, 1, 6)), d=tuple(rng.uniform(0.1, 2, 6)), epsilon=0.01)


@pytest.mark.parametrize('seed', [None, 0, 1, 2, 3])
def test_eq21_makes_eq20_coincide_with_eq16(seed: int | None) -> None:
    g = (load_gain_set('paper').hsmic if seed is None
         else random_gains(np.random.default_rng(seed)))
    m_d, c_d, k_d = (np.diag(v) for v in (g.m_d, g.c_d, g.k_d))
    c1, c2, a = (np.diag(v) for v in (g.c1, g.c2, g.a))
    k_pz, k_vz, k_fz = eq21_gains(m_d, c_d, k_d, c1, c2, a)
    # The diagonal shortcut of the config agrees with the matrix formula.
    for diag, full in zip(g.compensator_gains(), (k_pz, k_vz, k_fz)):
        npt.assert_allclose(np.diag(diag), full, rtol=1e-12, atol=1e-12)
    c2_inv = np.linalg.inv(c2)
    m_inv = np.linalg.inv(m_d)
    # Coefficients of eq. 20 against eq. 16 divided by M_d.
    npt.assert_allclose(c2 @ k_vz - c2 @ a @ c2_inv, m_inv @ c_d, rtol=1e-10, atol=1e-12)
    npt.assert_allclose(c2 @ k_pz - c2 @ a @ c2_inv @ c1, m_inv @ k_d, rtol=1e-10,
                        atol=1e-12)
    npt.assert_allclose(c2 @ k_fz, m_inv, rtol=1e-10, atol=1e-12)
    # Independent check: states obeying eq. 16 with z, z_dot of eq. 19 satisfy eq. 17.
    rng = np.random.default_rng(100 if seed is None else seed + 100)
    for _ in range(5):
        e, e_dot, ei_dot, e_f = (rng.normal(size=6) for _ in range(4))
        ei_ddot = m_inv @ (-e_f - c_d @ ei_dot - k_d @ e)          # eq. 16
        z = -c2_inv @ (ei_dot + c1 @ e)                               # eq. 19
        z_dot = -c2_inv @ (ei_ddot + c1 @ e_dot)
        rhs = a @ z + k_pz @ e - c2_inv @ c1 @ e_dot + k_vz @ ei_dot + k_fz @ e_f  # eq. 17
        npt.assert_allclose(z_dot, rhs, rtol=1e-9, atol=1e-9)
        # ... and a state violating eq. 16 does not.
        rhs_bad = rhs + k_fz @ np.ones(6)
        assert np.max(np.abs(z_dot - rhs_bad)) > 1e-6


def test_linear_stage_matrix_equals_term_by_term_equations() -> None:
    rng = np.random.default_rng(5)
    g = random_gains(rng)
    u = np.array([1000.0] * 3 + [1.0] * 3)
    for ff in (np.ones(6), np.array(g.selection)):
        fd = rng.normal(size=6)
        G = linear_stage_matrix(g, u, ff, fd)
        for _ in range(3):
            x = rng.normal(size=36)
            ref = hsmic_equations(g, u, ff, fd, *(x[6 * i:6 * i + 6] for i in range(6)))
            y = G @ np.concatenate([x, [1.0]])
            for i, key in enumerate(('z_dot', 's', 'v_eq_rel', 'a_eq_rel', 'e_f')):
                npt.assert_allclose(y[6 * i:6 * i + 6], ref[key], rtol=1e-10, atol=1e-9)


def test_sign_convention_error_and_equivalent_velocity_along_z() -> None:
    g = load_gain_set('paper').hsmic
    u = np.array([1000.0] * 3 + [1.0] * 3)
    fd = np.array([0, 0, -40.0, 0, 0, 0])
    zero = np.zeros(6)
    out = hsmic_equations(g, u, np.ones(6), fd, zero, zero, zero, zero,
                          np.array([0, 0, -20.0, 0, 0, 0]), zero)
    # |F| too small: e_f,z = F_d - F_hat < 0 and z grows negative, so the equivalent velocity
    # -C2 z points along +Z tool0, into the workpiece.
    assert out['e_f'][2] == pytest.approx(-20.0)
    assert out['z_dot'][2] == pytest.approx(2.0 * -20.0)


def test_pose_error_and_offset_are_inverse() -> None:
    rng = np.random.default_rng(1)
    import pinocchio as pin
    base = np.eye(4)
    base[:3, :3] = pin.exp3(rng.normal(size=3))
    base[:3, 3] = rng.normal(size=3)
    off = np.array([0.002, -0.001, 0.003, 0.01, -0.02, 0.005])
    npt.assert_allclose(pose_error_tool0(base, apply_offset_tool0(base, off)), off, atol=1e-12)


def test_switching_sign_and_boundary_layer() -> None:
    s = np.array([-2.0, -0.05, 0.0, 0.05, 2.0, 0.5])
    npt.assert_array_equal(switching(s, np.zeros(6)), np.sign(s))
    npt.assert_allclose(switching(s, np.full(6, 0.1)), [-1, -0.5, 0, 0.5, 1, 1])


class ZLoop:
    """Z along tool0 against a spring; servo = one-cycle delay + first-order lag."""

    def __init__(self, cfg: ControllerConfig, depth0_m: float = 0.001,
                 servo_hz: float = 20.0, ideal: bool = False) -> None:
        self.ctrl = HsmicController(cfg) if cfg.type == 'hsmic' else None
        if self.ctrl is None:
            from dobhsmic.core.pipeline import make_controller
            self.c = make_controller(cfg)
        else:
            self.c = self.ctrl
        self.dyn = SimpleNamespace(M_x=M_X, C_x=np.zeros((6, 6)))
        ref_pose = np.eye(4)
        ref_pose[2, 3] = depth0_m
        self.ref = SimpleNamespace(pose=ref_pose, twist_tool0=np.zeros(6),
                                   accel_tool0=np.zeros(6))
        self.offset = np.zeros(6)
        self.x = np.zeros(6)
        self.x[2] = depth0_m
        self.prev_cmd = self.x.copy()
        self.xd = np.zeros(6)
        self.ws = 2 * np.pi * servo_hz
        self.ideal = ideal
        self.dt = cfg.dt_s

    def force(self, x: np.ndarray) -> np.ndarray:
        return np.array([0, 0, -K_ENV_N_M * max(x[2], 0.0), 0, 0, 0])

    def run(self, t_end: float, wrench_fn=None) -> dict[str, np.ndarray]:
        out: dict[str, list] = {'t': [], 'fz': [], 'v': [], 's': [], 'delta': [], 'phase': []}
        for k in range(int(round(t_end / self.dt))):
            t = k * self.dt
            pose = np.eye(4)
            pose[:3, 3] = self.x[:3]
            f = self.force(self.x) if wrench_fn is None else wrench_fn(t)
            st = self.c.update(t, CartesianState(pose, self.xd.copy()), self.ref, f, self.dyn)
            self.offset = self.offset + st.delta_tool0
            cmd = self.ref.pose[:3, 3].tolist() + [0, 0, 0]
            cmd = np.array(cmd) + self.offset
            if self.ideal:
                self.xd = (cmd - self.x) / self.dt
                self.x = cmd
            else:
                self.xd = (self.prev_cmd - self.x) * self.ws
                self.x = self.x + self.dt * self.xd
                self.prev_cmd = cmd
            out['t'].append(t)
            out['fz'].append(f[2])
            out['v'].append(st.delta_tool0[2] / self.dt)
            out['s'].append(st.s.copy())
            out['delta'].append(st.delta_tool0.copy())
            out['phase'].append(st.phase)
        return {k: np.array(v) for k, v in out.items()}


def test_hsmic_reaches_desired_force_without_steady_state_error_in_mm() -> None:
    res = ZLoop(config('mm', fd=-40.0)).run(36.0)
    assert res['fz'][0] == pytest.approx(-20.0)
    npt.assert_allclose(res['fz'][-1], -40.0, atol=1e-3)
    assert np.max(np.abs(res['fz'][-2000:] + 40.0)) < 1e-3
    # Slow, damped loop s^2 + s + 4: about 2 rad/s (period ~3.2 s), not a 10 Hz loop.
    assert np.max(np.abs(np.diff(res['fz']))) < 0.1


def test_paper_gains_in_metres_are_unstable_against_20_kn_m() -> None:
    res = ZLoop(config('m', fd=-40.0)).run(8.0)
    tail = res['fz'][-3000:]
    # Sustained violent oscillation (lift-off and impacts) instead of convergence.
    assert np.std(tail) > 5.0
    assert np.max(np.abs(tail + 40.0)) > 20.0


def test_free_space_response_is_eq14_first_order_with_1_s_time_constant() -> None:
    # No spring: constant F_hat = -20 N against F_d = -40 N, ideal servo. On the sliding
    # surface eq. 14 holds: 5 v' + 5 v = F_hat - F_d = 20 -> v = 4 mm/s (1 - exp(-t / 1 s)).
    for ctrl in ('hsmic', 'impedance'):
        loop = ZLoop(config('mm', fd=-40.0, ctrl=ctrl), ideal=True)
        res = loop.run(4.0, wrench_fn=lambda t: np.array([0, 0, -20.0, 0, 0, 0]))
        t, v_mm = res['t'], res['v'] * 1000.0
        expected = 4.0 * (1.0 - np.exp(-t))
        npt.assert_allclose(v_mm[1000], expected[1000], rtol=0.02, err_msg=ctrl)
        npt.assert_allclose(v_mm[-1], expected[-1], rtol=0.02, err_msg=ctrl)


def test_lyapunov_function_decreases_along_the_reaching_phase() -> None:
    # 6-D, ideal position servo (the pose follows the command exactly, the measured twist is
    # the commanded adjustment velocity). An initial pose error along the impedance axes
    # makes s(0) != 0; V = s^T M_x s / 2 (eq. 26) must then decrease monotonically.
    # V is taken in SI (s converted back to m/s and rad/s, the units of M_x): eq. 30 runs in
    # controller units with M_u = U M_x U^-1, whose reaching dynamics are those of SI. The
    # pure sgn(s) chatters at the 1 ms rate with a V-level of ~(eps dT)^2 / (2 M_rot), the size
    # of this test's V; a boundary layer (0.1 mm/s, 1e-3 rad/s) makes the law continuous.
    base = config('mm', fd=-40.0)
    gains = dataclasses.replace(base.gain_set.hsmic,
                                boundary_layer=(0.1, 0.1, 0.1, 1e-3, 1e-3, 1e-3))
    cfg = dataclasses.replace(base, gain_set=dataclasses.replace(base.gain_set, hsmic=gains))
    ctrl = HsmicController(cfg)
    u = cfg.gain_set.unit_scale()
    dyn = SimpleNamespace(M_x=M_X + 0.3 * np.ones((6, 6)) * 0.01, C_x=np.zeros((6, 6)))
    ref = SimpleNamespace(pose=np.eye(4), twist_tool0=np.zeros(6), accel_tool0=np.zeros(6))
    offset = np.array([0.002, -0.001, 0.0, 0.01, -0.02, 0.0])
    twist = np.zeros(6)
    v_hist: list[float] = []
    s_hist: list[np.ndarray] = []
    for k in range(3000):
        pose = apply_offset_tool0(ref.pose, offset)
        f = np.array([0, 0, -40.0, 0, 0, 0])  # force already at the desired value
        st = ctrl.update(k * 1e-3, CartesianState(pose, twist), ref, f, dyn)
        s_si = st.s / u
        v_hist.append(0.5 * s_si @ dyn.M_x @ s_si)
        s_hist.append(s_si)
        offset = offset + st.delta_tool0
        twist = st.delta_tool0 / 1e-3
    v = np.array(v_hist)
    assert v[0] > 1e-8
    dv = np.diff(v)
    assert np.all(dv < 0.0)
    # Eq. 27: V_dot = -s^T D s - eps |s|_1 <= -s^T D s, so V is at most the D-only solution
    # s(t) = expm(-M_x^-1 D t) s(0) (reaching rates D / M_x: slow along translations).
    from scipy.linalg import expm
    d = np.diag(cfg.gain_set.hsmic.d)
    s0 = s_hist[0]
    for k in (500, 1500, 2999):
        s_pred = expm(-np.linalg.solve(dyn.M_x, d) * k * 1e-3) @ s0
        v_pred = 0.5 * s_pred @ dyn.M_x @ s_pred
        assert v[k] <= v_pred * (1 + 1e-3)
        assert v[k] >= 0.5 * v_pred        # and it is that law, not something faster


def test_start_up_phases_hold_then_ramp_then_limit() -> None:
    st = StartupConfig(engage_delay_s=2.0, ramp_s=4.0, max_adjust_speed_m_s=0.002,
                       max_adjust_rot_rad_s=0.05)
    loop = ZLoop(config('mm', fd=-40.0, startup=st), ideal=True)
    # Far too little force for ever: the controller wants to move in fast.
    res = loop.run(8.0, wrench_fn=lambda t: np.array([0, 0, -1.0, 0, 0, 0]))
    t, d, phase = res['t'], res['delta'], res['phase']
    waiting = t < 2.0
    assert set(phase[waiting]) == {'waiting'}
    assert np.all(d[waiting] == 0.0)
    ramp = (t >= 2.0) & (t < 6.0)
    assert set(phase[ramp]) == {'ramp'}
    bound = (t[ramp] - 2.0) / 4.0 * 0.002 * 1e-3
    assert np.all(np.abs(d[ramp, 2]) <= bound + 1e-15)
    assert np.any(np.abs(d[ramp, 2]) > 0.5 * bound)          # the limit actually binds
    active = t >= 6.0
    assert set(phase[active]) == {'active'}
    npt.assert_allclose(np.abs(d[active, 2]), 0.002 * 1e-3, rtol=1e-9)
    assert d[-1, 2] > 0.0                                      # moving into the workpiece


def test_reset_and_bad_wrench() -> None:
    ctrl = HsmicController(config())
    ctrl.z[:] = 1.0
    ctrl.w[:] = 1.0
    ctrl.reset()
    assert not ctrl.z.any() and not ctrl.w.any()
    dyn = SimpleNamespace(M_x=M_X, C_x=np.zeros((6, 6)))
    ref = SimpleNamespace(pose=np.eye(4), twist_tool0=np.zeros(6), accel_tool0=np.zeros(6))
    with pytest.raises(InputError, match='wrench_tool0: expected 6 finite numbers'):
        ctrl.update(3.0, CartesianState(np.eye(4), np.zeros(6)), ref,
                    np.array([0, 0, np.nan, 0, 0, 0]), dyn)


def test_force_dims_feedforward_modes() -> None:
    g = load_gain_set('paper').hsmic
    u = np.array([1000.0] * 3 + [1.0] * 3)
    zero = np.zeros(6)
    ref_twist = np.array([0.01, 0, 0.001, 0, 0, 0])    # reference sinks along Z at 1 mm/s
    fd = np.array([0, 0, -40.0, 0, 0, 0])
    f = -fd
    kw = dict(err=zero, twist_tool0=ref_twist, ref_twist_tool0=ref_twist,
              ref_accel_tool0=zero, wrench_tool0=-f, z=zero)
    ff = hsmic_equations(g, u, np.ones(6), fd, **kw)
    lit = hsmic_equations(g, u, np.array(g.selection), fd, **kw)
    npt.assert_allclose(ff['v_eq_rel'], 0.0, atol=1e-12)       # follow the reference
    npt.assert_allclose(lit['v_eq_rel'][2], -1.0, atol=1e-12)   # paper: ignore it along Z
    npt.assert_allclose(lit['v_eq_rel'][[0, 1, 3, 4, 5]], 0.0, atol=1e-12)
