"""The in-process force feed of the procedures: the momentum observer and the simulated sensor.

:class:`SimForceFeed` is the :class:`dobhsmic.core.contact_pass.ForceFeed` of a
:class:`sim_experiments.identification_robot.SimJointRobot`: for each joint sample the
observer (the scenario's, on the nominal model) is updated once, as the
``disturbance_observer`` node updates on each ``/joint_states`` message, and the raw F/T
reading of the same cycle is read from the simulator. A new table is set on the observer
(its state kept), as the node's hot reload of ``compensation_file`` does.
:class:`ContactProbeRobot` adds the largest exact contact force the simulator saw (the
calibration's no-contact check).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from dobhsmic.core.identification.robot_interface import JointSample
from dobhsmic.core.observer import MomentumObserver, TorqueCompensation
from sim_experiments.identification_robot import SimJointRobot

Array = NDArray[np.float64]


class SimForceFeed:
    """The observer on every sample and the simulator's F/T reading (module docstring)."""

    def __init__(self, robot: SimJointRobot, observer: MomentumObserver) -> None:
        """Feed ``observer`` from ``robot``'s samples.

        Args:
            robot: The in-process robot (its simulator gives the F/T reading).
            observer: The observer (updated once per sample stamp).
        """
        self.robot = robot
        self.observer = observer
        self._stamp: float | None = None
        self._last: tuple[Array, Array] = (np.zeros(6), np.zeros(6))

    def wrenches(self, sample: JointSample) -> tuple[Array, Array]:
        """Observer estimate and raw F/T reading of ``sample`` (the latest cycle)."""
        if self._stamp is None or sample.t_s > self._stamp:
            est = self.observer.update(sample.q_rad, sample.dq_rad_s, sample.tau_nm)
            ft = np.array(self.robot.sim.signals().ft_wrench_sensor, dtype=np.float64)
            self._stamp = sample.t_s
            self._last = (np.array(est.wrench_tool0, dtype=np.float64), ft)
        return self._last

    def load_compensation(self, table: TorqueCompensation, iteration: int) -> str:
        """Set the observer's table (state kept, as the node's hot reload)."""
        self.observer.compensation = table
        return f'observer table of iteration {iteration}: {len(table)} samples'


class ContactProbeRobot(SimJointRobot):
    """A :class:`SimJointRobot` that keeps the exact contact force of every command, N.

    Attributes:
        contact_forces_n: ``max |F_i|`` of the exact contact wrench after each command.
    """

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self.contact_forces_n: list[float] = []

    def command(self, q_command_rad: Array) -> JointSample:
        """One cycle; the exact contact force is kept."""
        signals = self.sim.step(q_command_rad)
        self.contact_forces_n.append(float(np.max(np.abs(signals.contact_wrench_tool0[:3]))))
        return JointSample(signals.t_s, signals.q_rad, signals.dq_rad_s, signals.tau_nm)
