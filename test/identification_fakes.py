"""Test doubles of the identification procedure: a scripted JointRobot."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from dobhsmic.core.identification.robot_interface import JointSample


class FakeRobot:
    """Follows each position command after one cycle; effort from a callable.

    ``effort(q, dq, t)`` gives the reported joint effort; commands are recorded.
    """

    def __init__(self, joint_names, q0, effort: Callable | None = None, dt_s: float = 1e-3):
        self._names = tuple(joint_names)
        self._dt = dt_s
        self.t = 0.0
        self.q = np.array(q0, dtype=float)
        self.dq = np.zeros_like(self.q)
        self.effort = effort or (lambda q, dq, t: np.zeros_like(q))
        self.commands: list[np.ndarray] = []

    @property
    def joint_names(self):
        return self._names

    @property
    def period_s(self):
        return self._dt

    def read(self):
        return JointSample(self.t, self.q.copy(), self.dq.copy(),
                           self.effort(self.q, self.dq, self.t))

    def command(self, q_command_rad):
        q_new = np.array(q_command_rad, dtype=float)
        self.commands.append(q_new.copy())
        self.dq = (q_new - self.q) / self._dt
        self.q = q_new
        self.t += self._dt
        return self.read()
