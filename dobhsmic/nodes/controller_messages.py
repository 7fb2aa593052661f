"""The output messages of the ``hsmic_controller`` node: the joint command and ``~/state``.

``/forward_position_controller/commands`` (std_msgs/Float64MultiArray): the joint positions
in ``joint_names`` order, rad, layout dim ``joints``.

``~/state`` (std_msgs/Float64MultiArray, 17 values, labels
:data:`dobhsmic.core.supervisor.STATE_LABELS` in ``layout.dim[0].label``):
``[force_error_n, s_0..s_5, z_0..z_5, phase, reason, tau_s, t_s]``, phase codes
:data:`dobhsmic.core.supervisor.PHASE_CODES` (``none -1, waiting 0, ramp 1, active 2,
backoff 3, hold 4, disabled 5, ik_failed 6``), reason codes
:data:`dobhsmic.core.supervisor.REASON_CODES` (why it holds, or what it re-engaged from),
``tau_s`` the reference time (it stops while holding), ``t_s`` the time of the joint state
the cycle processed (since ``motion_start_s``; the message has no header).
``force_error_n`` = desired minus estimated tool0 fz (N); the sliding variable ``s`` and the
compensator state ``z`` (:class:`dobhsmic.core.force_controller.ControllerStep`) are 0 on cycles
without a controller step (holds).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray
from std_msgs.msg import Float64MultiArray, MultiArrayDimension

from dobhsmic.core.pipeline import PipelineOutput
from dobhsmic.core.supervisor import PHASE_CODES, REASON_CODES, STATE_LABELS

Array = NDArray[np.float64]


def command_message(n_joints: int) -> Float64MultiArray:
    """An empty joint command with its layout (dim ``joints`` of ``n_joints``)."""
    msg = Float64MultiArray()
    msg.layout.dim = [MultiArrayDimension(label='joints', size=n_joints, stride=n_joints)]
    return msg


def state_message() -> Float64MultiArray:
    """An empty ``~/state`` message with its labelled layout."""
    msg = Float64MultiArray()
    n = len(STATE_LABELS)
    msg.layout.dim = [MultiArrayDimension(label=','.join(STATE_LABELS), size=n, stride=n)]
    return msg


def state_values(out: PipelineOutput, t_s: float) -> Array:
    """The ``~/state`` values of one cycle's output at joint-state time ``t_s`` (s)."""
    values = np.zeros(len(STATE_LABELS))
    step = out.controller_step
    if step is not None:
        force_error_n = np.asarray(step.force_error_n).reshape(-1)
        values[0] = float(force_error_n[2 if force_error_n.size == 6 else 0])
        values[1:7] = step.s
        values[7:13] = step.z
    values[13] = PHASE_CODES.get(out.mode, -1)
    values[14] = REASON_CODES.get(out.reason, 0)
    values[15] = out.tau_s
    values[16] = t_s
    return values
