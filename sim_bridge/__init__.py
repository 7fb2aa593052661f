"""Simulated hardware for dobhsmic: MuJoCo arm, servo drives, signals, F/T sensor, workpieces.

The library API (no ROS) is :class:`sim_bridge.simulator.SimulatedRobot`; the ``servo_bridge``
node wraps it. ``dobhsmic`` never imports this package; the experiment harness
(``sim_experiments``) builds on it.

The names below are imported on first use, so that importing a submodule (the executable's
entry point, :mod:`sim_bridge.entry`) does not load MuJoCo first.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from sim_bridge.profile import SimProfile
    from sim_bridge.simulator import SimulatedRobot
    from sim_bridge.step_signals import StepSignals
    from sim_bridge.world import CurvedWorkpiece, PlanarWorkpiece, SimWorld, WorldConfig

_EXPORTS = {'SimProfile': 'sim_bridge.profile', 'SimulatedRobot': 'sim_bridge.simulator',
            'StepSignals': 'sim_bridge.step_signals', 'CurvedWorkpiece': 'sim_bridge.world',
            'PlanarWorkpiece': 'sim_bridge.world', 'SimWorld': 'sim_bridge.world',
            'WorldConfig': 'sim_bridge.world'}

__all__ = ['CurvedWorkpiece', 'PlanarWorkpiece', 'SimProfile', 'SimWorld', 'SimulatedRobot',
           'StepSignals', 'WorldConfig']


def __getattr__(name: str) -> Any:
    module = _EXPORTS.get(name)
    if module is None:
        raise AttributeError(f'module {__name__!r} has no attribute {name!r}')
    return getattr(importlib.import_module(module), name)
