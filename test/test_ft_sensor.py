"""dobhsmic.core.ft_sensor: the compiled per-reading conversion against the numpy formula."""

from __future__ import annotations

import numpy as np
import numpy.testing as npt
import pinocchio as pin
import pytest

from dobhsmic.core.errors import InputError
from dobhsmic.core.ft_sensor import FtSensorAdapter


@pytest.mark.parametrize('adapter', [FtSensorAdapter(),
                                     FtSensorAdapter(theta_rad=0.3, distance_m=0.08,
                                                     payload_mass_kg=0.7,
                                                     payload_com_sensor_m=(0.01, -0.02, 0.05))])
def test_to_tool0_matches_the_numpy_formula(adapter: FtSensorAdapter) -> None:
    rng = np.random.default_rng(4)
    for _ in range(200):
        rot = pin.exp3(rng.normal(size=3))
        raw = rng.normal(scale=30.0, size=6)
        ref = adapter.eq12 @ (raw - adapter.payload_wrench_sensor(rot))
        npt.assert_allclose(adapter.to_tool0(raw, rot), ref, rtol=0, atol=1e-12)
        npt.assert_allclose(adapter.to_tool0(raw.tolist(), rot.tolist()), ref, rtol=0,
                            atol=1e-12)
    series = adapter.to_tool0_series(np.tile(raw, (3, 1)), np.tile(rot, (3, 1, 1)))
    npt.assert_allclose(series, np.tile(adapter.to_tool0(raw, rot), (3, 1)), atol=1e-12)


def test_to_tool0_rejects_bad_input() -> None:
    adapter = FtSensorAdapter()
    with pytest.raises(InputError):
        adapter.to_tool0([0.0, 0.0, np.nan, 0.0, 0.0, 0.0], np.eye(3))
    with pytest.raises(InputError):
        adapter.to_tool0(np.zeros(5), np.eye(3))
    with pytest.raises(InputError):
        adapter.to_tool0(np.zeros(6), np.eye(4))
