"""What the simulated hardware reports after one control cycle: :class:`StepSignals`.

The signals and their frames are described in :mod:`sim_bridge.simulator`; the layout of the
cycle's one output vector is :data:`sim_bridge.step_kernel.OUT_FIELDS`.
"""

from __future__ import annotations

from operator import itemgetter
from typing import Any

import numpy as np
from numpy.typing import NDArray

Array = NDArray[np.float64]

_tuple_new = tuple.__new__


def _vector(index: int, name: str, doc: str) -> property:
    def get(self: StepSignals) -> Array:
        return self[1][self[2][index]]
    get.__name__ = name
    get.__doc__ = doc
    return property(get)


class StepSignals(tuple[Any, ...]):
    """What the simulated hardware reports after one control cycle (:mod:`sim_bridge.simulator`).

    Immutable (a tuple underneath). The ten vectors are views of the cycle's one output
    vector, made on access: each cycle allocates one vector, and a reader pays only for the
    fields it reads.

    Attributes:
        t_s: Simulation time at the end of the cycle.
        q_rad: Encoder joint positions.
        dq_rad_s: Velocity signal.
        tau_nm: Effort (measured joint torque).
        ft_wrench_sensor: Raw F/T wrench, ``ft_sensor`` frame, on the robot.
        ft_wrench_sensor_compensated: Raw minus the known shaft weight.
        contact_wrench_tool0: Exact contact wrench on the robot, ``tool0`` frame.
        q_true: True joint positions.
        dq_true: True joint velocities.
        tau_drive_nm: Noise-free torque the drive applied (cycle average).
        ft_wrench_sensor_true: Noise-free raw F/T wrench.
        command_clamped: The command of this cycle was outside the joint limits.
        clamp_count: Number of clamped commands since the last reset.
        in_contact: The tool tip touches the workpiece.
    """

    __slots__ = ()

    def __new__(cls, t_s: float, out: Array, spans: tuple[slice, ...], command_clamped: bool,
                clamp_count: int, in_contact: bool) -> StepSignals:
        """Wrap one cycle's output vector.

        Args:
            t_s: Simulation time at the end of the cycle.
            out: The output vector (:data:`sim_bridge.step_kernel.OUT_FIELDS` layout).
            spans: The slice of each field in ``out``.
            command_clamped: The command was clamped.
            clamp_count: Clamped commands since the last reset.
            in_contact: The tool touches the workpiece.
        """
        return _tuple_new(cls, (t_s, out, spans, command_clamped, clamp_count, in_contact))

    def __repr__(self) -> str:
        return (f'StepSignals(t_s={self.t_s!r}, q_rad={self.q_rad.tolist()!r}, '
                f'in_contact={self.in_contact!r}, ...)')

    t_s = property(itemgetter(0), doc='Simulation time at the end of the cycle, s.')
    command_clamped = property(itemgetter(3),
                               doc='The command of this cycle was outside the joint limits.')
    clamp_count = property(itemgetter(4), doc='Clamped commands since the last reset.')
    in_contact = property(itemgetter(5), doc='The tool tip touches the workpiece.')
    q_rad = _vector(0, 'q_rad', 'Encoder joint positions (n,), rad.')
    dq_rad_s = _vector(1, 'dq_rad_s', 'Velocity signal (n,), rad/s.')
    tau_nm = _vector(2, 'tau_nm', 'Effort, the measured joint torque (n,), N m.')
    ft_wrench_sensor = _vector(3, 'ft_wrench_sensor',
                               'Raw F/T wrench (6,), ``ft_sensor`` frame, on the robot.')
    ft_wrench_sensor_compensated = _vector(4, 'ft_wrench_sensor_compensated',
                                           'Raw F/T wrench minus the known shaft weight (6,).')
    contact_wrench_tool0 = _vector(5, 'contact_wrench_tool0',
                                   'Exact contact wrench on the robot (6,), ``tool0`` frame.')
    q_true = _vector(6, 'q_true', 'True joint positions (n,), rad.')
    dq_true = _vector(7, 'dq_true', 'True joint velocities (n,), rad/s.')
    tau_drive_nm = _vector(8, 'tau_drive_nm',
                           'Noise-free torque the drive applied, cycle average (n,), N m.')
    ft_wrench_sensor_true = _vector(9, 'ft_wrench_sensor_true',
                                    'Noise-free raw F/T wrench (6,).')
