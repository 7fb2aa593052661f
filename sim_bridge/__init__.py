"""Simulated hardware for dobhsmic: MuJoCo arm, servo drives, signals, F/T sensor, workpieces.

The library API (no ROS) is :class:`sim_bridge.simulator.SimulatedRobot`; the ``servo_bridge``
node wraps it. ``dobhsmic`` never imports this package; the experiment harness
(``sim_experiments``) builds on it.
"""

from sim_bridge.profile import SimProfile
from sim_bridge.simulator import SimulatedRobot, StepSignals
from sim_bridge.world import CurvedWorkpiece, PlanarWorkpiece, SimWorld, WorldConfig

__all__ = ['CurvedWorkpiece', 'PlanarWorkpiece', 'SimProfile', 'SimWorld', 'SimulatedRobot',
           'StepSignals', 'WorldConfig']
