"""The simulated arm as a :class:`dobhsmic.core.identification.robot_interface.JointRobot`.

The in-process adapter of the identification procedure: one :meth:`SimulatedRobot.step`
per command, the encoder, velocity signal and effort of the cycle as the joint sample. The
procedure itself only sees the :class:`JointRobot` protocol.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from dobhsmic.core.description import JOINT_NAMES
from dobhsmic.core.identification.robot_interface import JointSample
from sim_bridge.profile import SimProfile
from sim_bridge.simulator import SimulatedRobot
from sim_bridge.step_signals import StepSignals
from sim_bridge.world import WorldConfig

Array = NDArray[np.float64]


def _sample(signals: StepSignals) -> JointSample:
    return JointSample(signals.t_s, signals.q_rad, signals.dq_rad_s, signals.tau_nm)


class SimJointRobot:
    """A :class:`SimulatedRobot` behind the joint-command interface.

    Attributes:
        sim: The wrapped simulator (its true state stays readable for evaluation).
    """

    def __init__(self, sim: SimulatedRobot, joint_names: Sequence[str] = JOINT_NAMES) -> None:
        """Wrap ``sim``.

        Args:
            sim: The simulator (already reset and settled).
            joint_names: Its joint order.
        """
        self.sim = sim
        self._names = tuple(joint_names)
        self._period_s = float(sim.profile.control_dt_s)

    @property
    def joint_names(self) -> tuple[str, ...]:
        """Joint names in vector order."""
        return self._names

    @property
    def period_s(self) -> float:
        """Control period, s."""
        return self._period_s

    def read(self) -> JointSample:
        """The signals of the last cycle."""
        return _sample(self.sim.signals())

    def command(self, q_command_rad: Array) -> JointSample:
        """One control cycle with the position command."""
        return _sample(self.sim.step(q_command_rad))


def free_space_robot(profile: SimProfile | str, seed: int, q_initial_rad: ArrayLike,
                     settle_cycles: int = 500) -> SimJointRobot:
    """A settled simulated arm without a workpiece (the identification's free space).

    Args:
        profile: Profile or its name.
        seed: Seed of the simulated robot (ripple phases) and its noise.
        q_initial_rad: Initial configuration (n,), rad.
        settle_cycles: Hold cycles before the robot is handed out.

    Returns:
        The adapter.
    """
    prof = SimProfile.load(profile) if isinstance(profile, str) else profile
    sim = SimulatedRobot(WorldConfig(workpiece=None), prof, seed=seed,
                         q_initial=np.asarray(q_initial_rad, dtype=np.float64))
    sim.settle(settle_cycles)
    return SimJointRobot(sim)
