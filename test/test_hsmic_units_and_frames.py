"""HSMIC (dobhsmic.core.hsmic): unit convention and frames of eqs. 17-31, checked directly.

1. Units of eqs. 30/31. ``M_x`` and ``C_x`` are SI; the controller's vectors are in the gain
   set's unit (mm/s for translations). The diagonal blocks of ``M_x`` are unit-neutral, the
   translation-rotation blocks are not, so the controller converts at its boundary: the same
   controller in mm and in m gives the same SI adjustment, and a translational sliding term
   ``D s`` does not drive the rotational adjustment through the coupling blocks.
2. Frames. The measured twist (actual tool0 axes) is compared with the reference twist and
   the pose error in the same axes: with the tool tilted by theta, moving exactly with the
   reference leaves no velocity error along the force-controlled Z.
"""

from __future__ import annotations

import dataclasses
from types import SimpleNamespace
from typing import Any

import numpy as np
import numpy.testing as npt
import pinocchio as pin

from dobhsmic.core.config import ControllerConfig, StartupConfig
from dobhsmic.core.force_controller import CartesianState
from dobhsmic.core.gain_sets import GainSet, load_gain_set
from dobhsmic.core.gains import HsmicGains
from dobhsmic.core.hsmic import HsmicController

FAST = StartupConfig(engage_delay_s=0.0, ramp_s=0.0, max_adjust_speed_m_s=10.0,
                     max_adjust_rot_rad_s=100.0)
# Cartesian inertia of the nominal arm at the exp2 start pose (coupled, SPD), SI.
M_X_EXP2 = np.array([
    [10.4303, 0.5767, 2.7179, 0.1362, -2.4133, 0.0020],
    [0.5767, 4.8629, 0.2909, 1.0954, -0.1364, -0.0074],
    [2.7179, 0.2909, 4.3556, 0.0651, -0.6304, 0.0],
    [0.1362, 1.0954, 0.0651, 0.2690, -0.0311, -0.0035],
    [-2.4133, -0.1364, -0.6304, -0.0311, 0.5727, -0.0006],
    [0.0020, -0.0074, 0.0, -0.0035, -0.0006, 0.0035]])
R_DOWN = np.diag([1.0, -1.0, -1.0])      # tool Z pointing down onto the plate


def _pose(rotation: np.ndarray, position: np.ndarray) -> np.ndarray:
    out = np.eye(4)
    out[:3, :3] = rotation
    out[:3, 3] = position
    return out


def _reference(pose: np.ndarray, twist: np.ndarray) -> SimpleNamespace:
    return SimpleNamespace(pose=pose, twist_tool0=twist, accel_tool0=np.zeros(6))


def _config(gain_set: GainSet, fd: float = -40.0) -> ControllerConfig:
    return ControllerConfig(type='hsmic', gain_set=gain_set,
                            desired_wrench_tool0=(0, 0, fd, 0, 0, 0), startup=FAST)


def _in_metres(gs: GainSet) -> GainSet:
    """The same controller written with translations in metres (unit-invariance check)."""
    g = gs.hsmic
    t = np.array([1e3, 1e3, 1e3, 1.0, 1.0, 1.0])      # mm -> m scale of N/mm-type gains

    def vec(v: tuple[float, ...], scale: np.ndarray) -> Any:
        return tuple(float(x) for x in np.asarray(v) * scale)

    hs = HsmicGains(selection=g.selection, m_d=vec(g.m_d, t), c_d=vec(g.c_d, t),
                    k_d=vec(g.k_d, t), c1=g.c1, c2=vec(g.c2, 1.0 / t), a=g.a, d=g.d,
                    epsilon=g.epsilon, boundary_layer=vec(g.boundary_layer, 1.0 / t))
    return dataclasses.replace(gs, translation_unit='m', hsmic=hs, impedance=None)


def test_tilted_tool_moving_with_the_reference_has_no_force_axis_velocity_error() -> None:
    """The physical motion equals the reference, so e_I_dot (and s) along Z is 0."""
    ctrl = HsmicController(_config(load_gain_set('paper')))
    pose_d = _pose(R_DOWN, np.array([0.40, -0.05, 0.248]))
    tilt = pin.exp3(np.array([0.0, 0.05, 0.0]))          # 50 mrad about tool0 Y
    pose = _pose(R_DOWN @ tilt, pose_d[:3, 3])
    v_ref = np.array([0.010, 0.0, 0.0, 0.0, 0.0, 0.0])
    # Same base-frame velocity as the reference, expressed in the actual tool0 axes.
    v_meas = np.concatenate([tilt.T @ v_ref[:3], np.zeros(3)])
    dyn = SimpleNamespace(M_x=np.diag([10.0, 5.0, 4.0, 0.3, 0.6, 0.004]), C_x=np.zeros((6, 6)))
    step = ctrl.update(1.0, CartesianState(pose, v_meas), _reference(pose_d, v_ref),
                       np.array([0, 0, -40.0, 0, 0, 0]), dyn)
    # Comparing in mixed axes would give s_z = 10 mm/s * sin(0.05) = 0.5 mm/s.
    npt.assert_allclose(step.s[2], 0.0, atol=1e-9)
    npt.assert_allclose(step.s[0], 0.0, atol=1e-9)


def test_adjustment_is_invariant_under_the_translation_unit_with_coupled_m_x() -> None:
    """The same controller in mm and in m gives the same SI adjustment."""
    rng = np.random.default_rng(3)
    base = dataclasses.replace(load_gain_set('paper'))
    base = dataclasses.replace(base, hsmic=dataclasses.replace(base.hsmic, epsilon=1e-12))
    ctrl_mm = HsmicController(_config(base))
    ctrl_m = HsmicController(_config(_in_metres(base)))
    pose_d = _pose(R_DOWN, np.array([0.40, -0.05, 0.248]))
    c_x = 0.05 * rng.standard_normal((6, 6))
    dyn = SimpleNamespace(M_x=M_X_EXP2, C_x=c_x)
    v_ref = np.array([0.010, 0.0, 0.0, 0.0, 0.0, 0.0])
    rot_moved = 0.0
    for k in range(200):
        offset = np.concatenate([1e-4 * rng.standard_normal(3), 1e-3 * rng.standard_normal(3)])
        pose = pose_d.copy()
        pose[:3, 3] += pose_d[:3, :3] @ offset[:3]
        pose[:3, :3] = pose_d[:3, :3] @ pin.exp3(offset[3:])
        twist = v_ref + np.concatenate([1e-3 * rng.standard_normal(3),
                                        3e-3 * rng.standard_normal(3)])
        wrench = np.array([-5.0, 0.3, -38.0, 0.01, -0.02, 0.0]) + 0.3 * rng.standard_normal(6)
        state = CartesianState(pose, twist)
        a = ctrl_mm.update(1.0 + 1e-3 * k, state, _reference(pose_d, v_ref), wrench, dyn)
        b = ctrl_m.update(1.0 + 1e-3 * k, state, _reference(pose_d, v_ref), wrench, dyn)
        npt.assert_allclose(a.delta_tool0, b.delta_tool0, rtol=1e-7, atol=1e-15)
        rot_moved += float(np.abs(a.delta_tool0[3:]).sum())
    assert rot_moved > 0.0      # the rotational channel is exercised, not trivially zero


def test_coupled_m_x_does_not_turn_translational_sliding_into_rotation() -> None:
    """A pure X sliding error with the exp2 M_x stays translational.

    With the paper set (D_x = 0.5, s_x = 5 mm/s) and the mm-valued ``D s`` multiplied by the
    SI coupling M_x^-1 [ry, x] = 16.3 1/(kg m) without conversion, the tool0 Y rotation would
    accelerate at 16 rad/s^2 and reach the 0.1 rad/s speed limit within 6 ms.
    """
    ctrl = HsmicController(_config(load_gain_set('paper'), fd=-40.0))
    pose_d = _pose(R_DOWN, np.array([0.40, -0.05, 0.248]))
    v_ref = np.zeros(6)
    twist = np.array([0.005, 0.0, 0.0, 0.0, 0.0, 0.0])      # s_x = 5 mm/s (z = 0)
    dyn = SimpleNamespace(M_x=M_X_EXP2, C_x=np.zeros((6, 6)))
    for k in range(10):
        step = ctrl.update(1.0 + 1e-3 * k, CartesianState(pose_d, twist),
                           _reference(pose_d, v_ref), np.array([0, 0, -40.0, 0, 0, 0]), dyn)
    rot_speed = np.abs(ctrl.w[3:])
    # Physical coupling: M^-1[ry, x] * D_x s_x scaled by 1/1000 -> ~4e-4 rad/s after 10 ms.
    assert float(rot_speed.max()) < 2e-3, rot_speed
    assert abs(step.s[0]) > 1.0
