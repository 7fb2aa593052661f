"""Baselines (issue #3 item 6): ordinary impedance (eqs. 13-14) and proportional control."""

from __future__ import annotations

import dataclasses
from types import SimpleNamespace

import numpy as np
import numpy.testing as npt
import pytest

from dobhsmic.core.baselines import ImpedanceController, ProportionalForceController
from dobhsmic.core.config import ControllerConfig, StartupConfig
from dobhsmic.core.force_controller import CartesianState, ForceController
from dobhsmic.core.gain_sets import load_gain_set
from dobhsmic.core.gains import ImpedanceGains
from dobhsmic.core.pipeline import make_controller

FAST = StartupConfig(engage_delay_s=0.0, ramp_s=0.0, max_adjust_speed_m_s=10.0,
                     max_adjust_rot_rad_s=100.0)
DYN = SimpleNamespace(M_x=np.eye(6), C_x=np.zeros((6, 6)))
REF = SimpleNamespace(pose=np.eye(4), twist_tool0=np.zeros(6), accel_tool0=np.zeros(6))
STATE = CartesianState(np.eye(4), np.zeros(6))


def cfg(ctrl: str, fd: float = -40.0, impedance: ImpedanceGains | None = None,
        startup: StartupConfig = FAST) -> ControllerConfig:
    gs = load_gain_set('paper')
    if impedance is not None:
        gs = dataclasses.replace(gs, impedance=impedance)
    return ControllerConfig(type=ctrl, gain_set=gs, desired_wrench_tool0=(0, 0, fd, 0, 0, 0),
                            startup=startup)


def spring_loop(ctrl: ForceController, t_end: float, depth0_m: float = 0.001,
                k_n_m: float = 20000.0) -> np.ndarray:
    """Z against a spring; servo: one-cycle delay then a 20 Hz first-order lag."""
    x, prev_cmd, xd, offset = depth0_m, depth0_m, 0.0, 0.0
    ws, dt = 2 * np.pi * 20.0, 1e-3
    forces = []
    for k in range(int(round(t_end / dt))):
        fz = -k_n_m * max(x, 0.0)
        pose = np.eye(4)
        pose[2, 3] = x
        st = ctrl.update(k * dt, CartesianState(pose, np.array([0, 0, xd, 0, 0, 0])), REF,
                         np.array([0, 0, fz, 0, 0, 0]), DYN)
        offset += st.delta_tool0[2]
        cmd = depth0_m + offset
        xd = (prev_cmd - x) * ws
        x += dt * xd
        prev_cmd = cmd
        forces.append(fz)
    return np.array(forces)


def test_protocol_and_factory() -> None:
    for name, cls in (('hsmic', None), ('impedance', ImpedanceController),
                      ('proportional', ProportionalForceController)):
        ctrl = make_controller(cfg(name))
        assert isinstance(ctrl, ForceController)
        if cls is not None:
            assert isinstance(ctrl, cls)


def test_impedance_reaches_desired_force_against_spring() -> None:
    f = spring_loop(ImpedanceController(cfg('impedance')), 36.0)
    assert f[0] == pytest.approx(-20.0)
    npt.assert_allclose(f[-1], -40.0, atol=1e-3)


def test_impedance_free_space_time_constant_is_md_over_cd() -> None:
    # Eq. 14 along Z with M_d = 10, C_d = 5 (mm units): v -> (F_hat - F_d) / C_d = 4 mm/s
    # with tau = 2 s.
    gains = ImpedanceGains(selection=(1, 1, 0, 1, 1, 1), m_d=(100, 100, 10, 100, 100, 100),
                           c_d=5, k_d=5)
    ctrl = ImpedanceController(cfg('impedance', impedance=gains))
    v = []
    for k in range(6001):
        st = ctrl.update(k * 1e-3, STATE, REF, np.array([0, 0, -20.0, 0, 0, 0]), DYN)
        v.append(st.delta_tool0[2] / 1e-3 * 1000.0)
    npt.assert_allclose(v[2000], 4.0 * (1 - np.exp(-1.0)), rtol=2e-3)
    npt.assert_allclose(v[6000], 4.0 * (1 - np.exp(-3.0)), rtol=2e-3)
    npt.assert_allclose(st.force_error_n[2], -20.0)


def test_impedance_axis_steady_state_is_force_over_stiffness() -> None:
    # Eq. 13 along X (S = 1): K_d e = F_hat -> e = 5 N / (5 N/mm) = +1 mm (the robot yields
    # to the external force). M_d = 1 so that it settles within seconds.
    gains = ImpedanceGains(selection=(1, 1, 0, 1, 1, 1), m_d=(1, 100, 5, 100, 100, 100),
                           c_d=5, k_d=5)
    ctrl = ImpedanceController(cfg('impedance', impedance=gains))
    offset = 0.0
    for k in range(15000):
        st = ctrl.update(k * 1e-3, STATE, REF, np.array([5.0, 0, -40.0, 0, 0, 0]), DYN)
        offset += st.delta_tool0[0]
    npt.assert_allclose(offset, 0.001, rtol=1e-4)


def test_proportional_velocity_and_phases() -> None:
    st_cfg = StartupConfig(engage_delay_s=1.0, ramp_s=0.0, max_adjust_speed_m_s=0.003)
    ctrl = ProportionalForceController(cfg('proportional', fd=-15.0, startup=st_cfg))
    wrench = np.array([3.0, 1.0, -10.0, 0.1, 0, 0])
    st = ctrl.update(0.5, STATE, REF, wrench, DYN)
    assert st.phase == 'waiting' and not st.delta_tool0.any()
    st = ctrl.update(1.5, STATE, REF, wrench, DYN)
    # kp = 0.2 mm/s per N: (F_hat - F_d) = 5 N -> 1 mm/s along +Z (into the workpiece).
    npt.assert_allclose(st.delta_tool0, [0, 0, 1e-6, 0, 0, 0], atol=1e-15)
    npt.assert_allclose(st.force_error_n, [0, 0, -5.0, 0, 0, 0])
    st = ctrl.update(1.5, STATE, REF, np.array([0, 0, 100.0, 0, 0, 0]), DYN)
    npt.assert_allclose(st.delta_tool0[2], 0.003e-3)                   # speed limit
