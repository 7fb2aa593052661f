"""Planned paths in files (dobhsmic.core.path_file): both forms, sampling, refusals."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from dobhsmic.core.errors import ConfigError
from dobhsmic.core.path_file import load_path_file, save_timed_path, timed_samples
from dobhsmic.core.timed_path import TimedPath
from dobhsmic.core.trajectory import WaypointPath

DOWN = np.diag([1.0, -1.0, -1.0])


def _positions() -> np.ndarray:
    s = np.linspace(0.0, 0.15, 151)
    return np.column_stack([0.3 + s, -0.05 + 0.3 * s, 0.25 - 0.02 * s ** 2])


def test_waypoint_file_is_the_harness_planned_path(tmp_path: Path) -> None:
    from sim_experiments.planned_path import PlannedPath

    planned = PlannedPath(_positions(), DOWN, 0.01)
    planned.save(tmp_path / 'planned.npz')
    loaded = load_path_file(tmp_path / 'planned.npz', blend_s=0.5)
    assert isinstance(loaded, WaypointPath)
    reference = planned.trajectory(0.5)
    assert loaded.duration_s == reference.duration_s
    for t in np.linspace(0.0, reference.duration_s, 37):
        a, b = loaded.sample(t), reference.sample(t)
        np.testing.assert_array_equal(a.pose, b.pose)
        np.testing.assert_array_equal(a.twist_tool0, b.twist_tool0)


def test_timed_samples_round_trip_through_a_timed_path_file(tmp_path: Path) -> None:
    from sim_experiments.planned_path import PlannedPath

    reference = PlannedPath(_positions(), DOWN, 0.01).trajectory(0.5)
    t, poses = timed_samples(reference, 0.1)
    assert t[0] == 0.0 and t[-1] == reference.duration_s
    assert np.all(np.diff(t) > 0.0) and np.max(np.diff(t)) <= 0.1 + 1e-12
    loaded = load_path_file(save_timed_path(tmp_path / 'timed', t, poses))
    assert isinstance(loaded, TimedPath)
    for k in (0, 17, len(t) - 1):          # through the poses at their stamps
        np.testing.assert_allclose(loaded.sample(t[k]).pose, poses[k], atol=1e-12)
    # Between stamps the cubic spline stays within 0.1 mm of the waypoint path.
    for time_s in np.linspace(0.05, reference.duration_s - 0.05, 50):
        gap = loaded.sample(time_s).pose[:3, 3] - reference.sample(time_s).pose[:3, 3]
        assert np.linalg.norm(gap) < 1e-4


def test_files_without_a_path_are_refused(tmp_path: Path) -> None:
    np.savez(tmp_path / 'bad.npz', something=np.zeros(3))
    with pytest.raises(ConfigError, match='expected t_s \\+ poses'):
        load_path_file(tmp_path / 'bad.npz')
    with pytest.raises(ConfigError, match='readable'):
        load_path_file(tmp_path / 'missing.npz')
