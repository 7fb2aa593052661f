"""The robot the identification procedure drives: send a joint command, read joint state.

The procedure never talks to a simulator or to ROS directly. It drives any object that
satisfies :class:`JointRobot`: one position command per control cycle, answered by the joint
sample (position, velocity, effort) measured after that cycle. The in-process simulator
adapter lives in the experiment harness; a ROS adapter publishes the command and waits for
the next ``/joint_states`` message of the driver.

:class:`Recording` keeps every sample of a run (commands and measurements) in preallocated
arrays, so an aborted run still hands back everything up to the stop.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Protocol, runtime_checkable

import numpy as np
from numpy.typing import NDArray

from dobhsmic.core.errors import InputError, require

Array = NDArray[np.float64]


@dataclass(frozen=True, slots=True)
class JointSample:
    """One measurement of the arm's joints.

    Attributes:
        t_s: Time stamp of the sample, s (monotonic within a run).
        q_rad: Joint positions (n,), rad.
        dq_rad_s: Joint velocity signal (n,), rad/s.
        tau_nm: Joint effort from the motor currents (n,), N m.
    """

    t_s: float
    q_rad: Array
    dq_rad_s: Array
    tau_nm: Array


@runtime_checkable
class JointRobot(Protocol):
    """A position-controlled arm, one command per control cycle.

    ``joint_names`` fixes the order of every vector; ``period_s`` is the control period the
    procedure plans with.
    """

    @property
    def joint_names(self) -> tuple[str, ...]:
        """Joint names in the order of every vector."""
        ...

    @property
    def period_s(self) -> float:
        """Control period, s."""
        ...

    def read(self) -> JointSample:
        """The latest joint sample, without commanding anything."""
        ...

    def command(self, q_command_rad: Array) -> JointSample:
        """Send one cycle's joint position command and return the next joint sample."""
        ...


@dataclass
class Recording:
    """Commands and joint samples of one run, preallocated for ``capacity`` cycles.

    Attributes:
        label: What was run (the trajectory's label).
        joint_names: Joint order of every column.
        t_s, q_command_rad, q_rad, dq_rad_s, tau_nm: Arrays (capacity, ...) of which the
            first :attr:`size` rows are valid (read them through :meth:`arrays`).
        plan_index: Index of the planned sample each row commanded (capacity,).
        stop_reason: Why the run ended early (empty when it completed).
    """

    label: str
    joint_names: tuple[str, ...]
    capacity: int
    t_s: Array = field(init=False)
    q_command_rad: Array = field(init=False)
    q_rad: Array = field(init=False)
    dq_rad_s: Array = field(init=False)
    tau_nm: Array = field(init=False)
    plan_index: NDArray[np.int64] = field(init=False)
    size: int = 0
    stop_reason: str = ''

    def __post_init__(self) -> None:
        require(self.capacity > 0, InputError,
                f'capacity: expected a positive number of cycles, got {self.capacity}')
        n = len(self.joint_names)
        self.t_s = np.zeros(self.capacity)
        self.q_command_rad = np.zeros((self.capacity, n))
        self.q_rad = np.zeros((self.capacity, n))
        self.dq_rad_s = np.zeros((self.capacity, n))
        self.tau_nm = np.zeros((self.capacity, n))
        self.plan_index = np.full(self.capacity, -1, dtype=np.int64)

    @property
    def n(self) -> int:
        """Number of joints."""
        return len(self.joint_names)

    @property
    def completed(self) -> bool:
        """The run ended without a stop."""
        return not self.stop_reason

    def append(self, plan_index: int, q_command_rad: Array, sample: JointSample) -> None:
        """Store one cycle, growing the arrays when a stop sequence needs more rows.

        Args:
            plan_index: Planned sample index (-1 for stop/hold cycles).
            q_command_rad: The command sent this cycle (n,), rad.
            sample: The joint sample the robot answered with.
        """
        if self.size == self.capacity:
            self._grow()
        k = self.size
        self.t_s[k] = sample.t_s
        self.q_command_rad[k] = q_command_rad
        self.q_rad[k] = sample.q_rad
        self.dq_rad_s[k] = sample.dq_rad_s
        self.tau_nm[k] = sample.tau_nm
        self.plan_index[k] = plan_index
        self.size = k + 1

    def _grow(self) -> None:
        extra = max(self.capacity // 4, 1000)
        for name in ('t_s', 'q_command_rad', 'q_rad', 'dq_rad_s', 'tau_nm'):
            old = getattr(self, name)
            pad = np.zeros((extra,) + old.shape[1:])
            setattr(self, name, np.concatenate([old, pad]))
        self.plan_index = np.concatenate([self.plan_index,
                                          np.full(extra, -1, dtype=np.int64)])
        self.capacity += extra

    def arrays(self) -> dict[str, Array]:
        """The valid rows as arrays (views): ``t_s, q_command_rad, q_rad, dq_rad_s, tau_nm``."""
        k = self.size
        return {'t_s': self.t_s[:k], 'q_command_rad': self.q_command_rad[:k],
                'q_rad': self.q_rad[:k], 'dq_rad_s': self.dq_rad_s[:k],
                'tau_nm': self.tau_nm[:k]}

    def save(self, path: str) -> None:
        """Write the valid rows to an ``.npz`` file (with label and stop reason)."""
        arrays: dict[str, Any] = dict(self.arrays())
        arrays.update(label=np.array(self.label), stop_reason=np.array(self.stop_reason),
                      joint_names=np.array(self.joint_names),
                      plan_index=self.plan_index[:self.size])
        np.savez_compressed(path, **arrays)
