"""Trajectories (issue #3 item 8): endpoints, speed, C1 continuity, local twist."""

from __future__ import annotations

import numpy as np
import numpy.testing as npt
import pinocchio as pin
import pytest

from dobhsmic.core.errors import ConfigError
from dobhsmic.core.trajectory import LinearSegment, WaypointPath, hold


def pose(p: list[float], rot: list[float] | None = None) -> np.ndarray:
    out = np.eye(4)
    out[:3, :3] = pin.exp3(np.array(rot or [np.pi, 0.0, 0.0]))  # tool Z pointing down
    out[:3, 3] = p
    return out


def numeric_twist(traj, t: float, h: float = 1e-5) -> np.ndarray:
    a, b = traj.sample(t - h).pose, traj.sample(t + h).pose
    c = traj.sample(t).pose
    v_world = (b[:3, 3] - a[:3, 3]) / (2 * h)
    w = pin.log3(a[:3, :3].T @ b[:3, :3]) / (2 * h)
    return np.concatenate([c[:3, :3].T @ v_world, w])


@pytest.mark.parametrize('profile', ['trapezoid', 'quintic'])
def test_linear_segment_endpoints_speed_and_continuity(profile: str) -> None:
    start = pose([0.3, -0.05, 0.25])
    end = pose([0.45, -0.05, 0.25], [np.pi, 0.0, 0.2])
    seg = LinearSegment(start, end, speed_m_s=0.01, profile=profile, blend_s=0.5)
    if profile == 'trapezoid':
        assert seg.duration_s == pytest.approx(15.5)
    else:
        assert seg.duration_s == pytest.approx(1.875 * 15.0)
    npt.assert_allclose(seg.sample(0.0).pose, start, atol=1e-12)
    npt.assert_allclose(seg.sample(seg.duration_s).pose, end, atol=1e-12)
    for t in (-1.0, seg.duration_s + 1.0):
        ref = seg.sample(t)
        assert not ref.twist_tool0.any() and not ref.accel_tool0.any()
    npt.assert_allclose(seg.sample(-1.0).pose, start)
    npt.assert_allclose(seg.sample(99.0).pose, end)
    ts = np.linspace(0, seg.duration_s, 3001)
    speed = np.array([np.linalg.norm(seg.sample(t).twist_tool0[:3]) for t in ts])
    npt.assert_allclose(speed.max(), 0.01, rtol=1e-3)
    if profile == 'trapezoid':
        cruise = (ts > 0.5) & (ts < seg.duration_s - 0.5)
        npt.assert_allclose(speed[cruise], 0.01, rtol=1e-9)
    # C1 (and continuous acceleration): no jump across the blend ends or the end points.
    dt = ts[1] - ts[0]
    acc = np.array([np.linalg.norm(seg.sample(t).accel_tool0[:3]) for t in ts])
    assert np.max(np.abs(np.diff(speed))) <= acc.max() * dt * 1.001
    for tb in (0.0, 0.5, seg.duration_s - 0.5, seg.duration_s):
        lo, hi = seg.sample(tb - 1e-9), seg.sample(tb + 1e-9)
        npt.assert_allclose(lo.twist_tool0, hi.twist_tool0, atol=1e-10)
        npt.assert_allclose(lo.accel_tool0, hi.accel_tool0, atol=1e-6)
    assert speed[0] == 0.0 and speed[-1] == 0.0
    # The analytic local twist and its derivative match finite differences.
    for t in (0.2, 3.0, seg.duration_s - 0.3):
        npt.assert_allclose(seg.sample(t).twist_tool0, numeric_twist(seg, t), atol=1e-8)
        h = 1e-5
        acc = (seg.sample(t + h).twist_tool0 - seg.sample(t - h).twist_tool0) / (2 * h)
        npt.assert_allclose(seg.sample(t).accel_tool0, acc, atol=1e-7)


def test_twist_is_local_in_tool0() -> None:
    # Tool Z points down (rotation pi about base X): base +X stays +X, base +Z is -Z tool.
    seg = LinearSegment(pose([0, 0, 0.3]), pose([0, 0, 0.2]), duration_s=2.0,
                        profile='quintic')
    tw = seg.sample(1.0).twist_tool0
    assert tw[2] > 0.0                                  # moving down = +Z tool0
    npt.assert_allclose(tw[[0, 1, 3, 4, 5]], 0.0, atol=1e-12)


def test_short_segment_blends_meet() -> None:
    seg = LinearSegment(pose([0, 0, 0]), pose([0.001, 0, 0]), speed_m_s=0.01, blend_s=0.5)
    assert seg.duration_s == pytest.approx(1.0)
    npt.assert_allclose(seg.sample(1.0).pose[0, 3], 0.001)


def test_hold_and_validation() -> None:
    h = hold(pose([0.1, 0.2, 0.3]), 3.0)
    assert h.duration_s == 3.0
    ref = h.sample(1.0)
    assert not ref.twist_tool0.any()
    npt.assert_allclose(ref.pose, pose([0.1, 0.2, 0.3]))
    with pytest.raises(ConfigError, match='expected speed_m_s or duration_s'):
        LinearSegment(pose([0, 0, 0]), pose([1, 0, 0]))
    with pytest.raises(ConfigError, match='expected a finite 4x4'):
        LinearSegment(np.eye(3), pose([1, 0, 0]), speed_m_s=1.0)
    bad = pose([0, 0, 0])
    bad[0, 0] = 2.0
    with pytest.raises(ConfigError, match='expected a rotation block'):
        LinearSegment(bad, pose([1, 0, 0]), speed_m_s=1.0)
    with pytest.raises(ConfigError, match='expected at least 2 waypoints'):
        WaypointPath([pose([0, 0, 0])], speed_m_s=0.01)


def test_waypoint_path_constant_speed_through_a_curve() -> None:
    xs = np.linspace(0.3, 0.45, 31)
    ys = np.linspace(-0.05, 0.0, 31)
    zs = 0.25 + 0.01 * np.sin((xs - 0.3) / 0.15 * np.pi)    # curved in Z only
    poses = [pose([x, y, z]) for x, y, z in zip(xs, ys, zs)]
    path = WaypointPath(poses, speed_m_s=0.01, blend_s=0.5)
    length = np.sum(np.linalg.norm(np.diff(np.c_[xs, ys, zs], axis=0), axis=1))
    assert path.length_m == pytest.approx(length)
    assert path.duration_s == pytest.approx(length / 0.01 + 0.5)
    npt.assert_allclose(path.sample(0.0).pose, poses[0], atol=1e-12)
    npt.assert_allclose(path.sample(path.duration_s).pose, poses[-1], atol=1e-12)
    for t in np.linspace(1.0, path.duration_s - 1.0, 40):
        ref = path.sample(t)
        npt.assert_allclose(np.linalg.norm(ref.twist_tool0[:3]), 0.01, rtol=1e-9)
        # The sampled position lies on the polyline: linear between waypoints in X and Y.
        p = ref.pose[:3, 3]
        npt.assert_allclose(np.interp(p[0], xs, ys), p[1], atol=1e-9)
    # Arc length at time t equals the travelled distance.
    p_mid = path.sample(5.25).pose[:3, 3]
    cum = np.concatenate([[0], np.cumsum(np.linalg.norm(np.diff(np.c_[xs, ys, zs], axis=0),
                                                        axis=1))])
    i = np.searchsorted(cum, 0.01 * (5.25 - 0.25)) - 1
    frac = (0.01 * 5.0 - cum[i]) / (cum[i + 1] - cum[i])
    expected = np.c_[xs, ys, zs][i] * (1 - frac) + np.c_[xs, ys, zs][i + 1] * frac
    npt.assert_allclose(p_mid, expected, atol=1e-9)
