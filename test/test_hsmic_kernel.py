"""The compiled HSMIC cycle against the numpy reference, and the small math it uses.

:class:`HsmicController` (one kernel call per cycle) and ``hsmic_reference.ReferenceHsmic``
(the numpy form it replaced) run the same 400-cycle input sequences: start-up waiting, ramp
and active phases, sign and boundary-layer switching, a desired-wrench change, a reset; every
output and both states agree to 1e-12.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path
import sys

import numpy as np
import numpy.testing as npt
import pinocchio as pin
import pytest

from dobhsmic.core.config import ControllerConfig, StartupConfig
from dobhsmic.core.errors import InputError
from dobhsmic.core.force_controller import CartesianState
from dobhsmic.core.hsmic import HsmicController
from dobhsmic.core.trajectory import CartesianReference

sys.path.insert(0, str(Path(__file__).parent))
from hsmic_reference import ReferenceHsmic  # noqa: E402

TOL = 1e-12


class _Model:
    def __init__(self, m_x: np.ndarray, c_x: np.ndarray) -> None:
        self.M_x, self.C_x = m_x, c_x


def _inputs(rng: np.random.Generator, k: int) -> tuple[CartesianState, CartesianReference,
                                                         np.ndarray, _Model]:
    pose_d = np.eye(4)
    pose_d[:3, :3] = pin.exp3(np.array([np.pi, 0.0, 0.0]) + rng.normal(scale=0.2, size=3))
    pose_d[:3, 3] = [0.4, 0.01 * k * 1e-2, 0.25]
    pose = pose_d.copy()
    pose[:3, :3] = pose_d[:3, :3] @ pin.exp3(rng.normal(scale=1e-3, size=3))
    pose[:3, 3] += rng.normal(scale=1e-3, size=3)
    twist = rng.normal(scale=0.01, size=6)
    ref = CartesianReference(pose_d, np.r_[0.01, 0.0, 0.0, 0.0, 0.0, 0.0],
                             rng.normal(scale=1e-3, size=6))
    wrench = np.r_[rng.normal(scale=0.5, size=2), -40.0 + rng.normal(scale=3.0),
                   rng.normal(scale=0.02, size=3)]
    a = rng.normal(size=(6, 6))
    m_x = a @ a.T + 3.0 * np.eye(6)
    c_x = rng.normal(scale=0.3, size=(6, 6))
    return CartesianState(pose, twist), ref, wrench, _Model(m_x, c_x)


def _config(boundary_layer: bool) -> ControllerConfig:
    cfg = ControllerConfig(startup=StartupConfig(engage_delay_s=0.05, ramp_s=0.1))
    if not boundary_layer:
        return cfg
    gs = cfg.gain_set
    hs = dataclasses.replace(gs.hsmic, boundary_layer=(0.5, 0.5, 2.0, 0.0, 0.1, 0.1))
    return dataclasses.replace(cfg, gain_set=dataclasses.replace(gs, hsmic=hs))


@pytest.mark.parametrize('boundary_layer', [False, True])
def test_kernel_matches_reference(boundary_layer: bool) -> None:
    cfg = _config(boundary_layer)
    ours, ref = HsmicController(cfg), ReferenceHsmic(cfg)
    rng = np.random.default_rng(7)
    phases = set()
    for k in range(400):
        if k == 250:
            for c in (ours, ref):
                c.set_desired_wrench([0.0, 0.0, -55.0, 0.0, 0.0, 0.0])
        if k == 330:
            ours.reset()
            ref.reset()
        measured, reference, wrench, model = _inputs(rng, k)
        t = k * 1e-3
        a = ours.update(t, measured, reference, wrench, model)
        b = ref.update(t, measured, reference, wrench, model)
        phases.add(a.phase)
        assert a.phase == b.phase
        for name in ('delta_tool0', 'force_error_n', 's', 'z'):
            npt.assert_allclose(getattr(a, name), getattr(b, name), rtol=0, atol=TOL,
                                err_msg=f'cycle {k} {name}')
        npt.assert_allclose(ours.z, ref.z, rtol=0, atol=TOL)
        npt.assert_allclose(ours.w, ref.w, rtol=0, atol=TOL)
    assert phases == {'waiting', 'ramp', 'active'}


def test_kernel_rejects_an_indefinite_inertia() -> None:
    ctrl = HsmicController(_config(False))
    measured, reference, wrench, model = _inputs(np.random.default_rng(0), 0)
    model.M_x = -np.eye(6)
    state = np.r_[ctrl.z, ctrl.w]
    with pytest.raises(InputError):
        ctrl.update(1.0, measured, reference, wrench, model)
    npt.assert_array_equal(np.r_[ctrl.z, ctrl.w], state)
