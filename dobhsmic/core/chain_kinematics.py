"""Compiled forward kinematics and tool Jacobian of a serial chain of revolute joints.

For the IK's inner loop (:mod:`dobhsmic.core.ik_kernel`), which needs the tool pose and its
``LOCAL`` Jacobian at every iterate: Pinocchio computes both, but each call from Python
costs more than the arithmetic of a 6- or 7-joint chain. :func:`serial_chain` reads the
chain once from a Pinocchio model (joint placements, axes, the tool frame's placement);
:func:`fk_jacobian_into` evaluates, for joint positions ``q``::

    oMi = oM(i-1) * jointPlacement_i * Rot(axis_i, q_i),      oMf = oM(parent) * placement_f
    J[:, i] = [R_f^T (a_i x (p_f - o_i)); R_f^T a_i]          (a_i = R_i axis_i, o_i = p_i)

(zero columns for joints after the tool frame's parent). It agrees with Pinocchio's
``framesForwardKinematics`` and ``computeFrameJacobian(..., LOCAL)`` to rounding
(``test/test_ik_kernel.py``). Only serial chains of revolute joints (``RX``, ``RY``,
``RZ``, ``RevoluteUnaligned``) are read; :func:`serial_chain` returns None for any other
model, and the caller keeps Pinocchio.
"""

from __future__ import annotations

from dataclasses import dataclass
import math

import numpy as np
from numpy.typing import NDArray
import pinocchio as pin

from dobhsmic.core.jit import njit

Array = NDArray[np.float64]
_AXES = {'JointModelRX': 0, 'JointModelRY': 1, 'JointModelRZ': 2}


@dataclass(frozen=True)
class SerialChain:
    """The constants of a serial revolute chain and its tool frame.

    Attributes:
        placements: ``jointPlacement`` of each joint in its parent (n, 4, 4).
        axes: Joint axes in the joint frames (n, 3), unit.
        axis_index: 0, 1, 2 for an axis along X, Y, Z (exact rotation), -1 otherwise (n,).
        tool: The tool frame in its parent joint's frame (4, 4).
        support: Number of joints that move the tool (its parent joint's index).
    """

    placements: Array
    axes: Array
    axis_index: NDArray[np.int64]
    tool: Array
    support: int

    @property
    def n(self) -> int:
        """Number of joints."""
        return int(self.axes.shape[0])


def serial_chain(model: pin.Model, frame_id: int) -> SerialChain | None:
    """Read the chain of ``model`` up to frame ``frame_id``, or None when not serial revolute.

    Args:
        model: Pinocchio model (``nq == nv``, joints 1..n).
        frame_id: The tool frame.

    Returns:
        The chain, or None (another joint type, a branching tree, ``nq != nv``).
    """
    n = model.njoints - 1
    if model.nq != n or model.nv != n or n < 1:
        return None
    axes = np.zeros((n, 3))
    index = np.full(n, -1, dtype=np.int64)
    for i in range(1, n + 1):
        if model.parents[i] != i - 1:
            return None
        joint = model.joints[i]
        name = joint.shortname()
        if name in _AXES:
            index[i - 1] = _AXES[name]
            axes[i - 1, _AXES[name]] = 1.0
        elif name == 'JointModelRevoluteUnaligned':
            axis = np.asarray(joint.extract().axis, dtype=np.float64)
            axes[i - 1] = axis / np.linalg.norm(axis)
        else:
            return None
    frame = model.frames[frame_id]
    placements = np.array([model.jointPlacements[i].homogeneous for i in range(1, n + 1)])
    return SerialChain(np.ascontiguousarray(placements), axes, index,
                       np.ascontiguousarray(frame.placement.homogeneous),
                       int(frame.parentJoint))


@njit('void(float64[:, :, ::1], float64[:, ::1], int64[::1], float64[:, ::1], int64, '
      'float64[:], float64[:, ::1], float64[:, ::1], float64[:, ::1])')
def fk_jacobian_into(placements: Array, axes: Array, axis_index: NDArray[np.int64], tool: Array,
                     support: int, q: Array, work: Array, pose: Array, jac: Array) -> None:
    """Tool pose and LOCAL Jacobian at ``q`` (module docstring).

    Args:
        placements: :attr:`SerialChain.placements`.
        axes: :attr:`SerialChain.axes`.
        axis_index: :attr:`SerialChain.axis_index`.
        tool: :attr:`SerialChain.tool`.
        support: :attr:`SerialChain.support`.
        q: Joint positions (n,), rad.
        work: Scratch (n + 5, 6): world axis and origin of each joint, then 3 x 3 blocks.
        pose: Written: ``base_T_tool`` (4, 4).
        jac: Written: the LOCAL Jacobian (6, n).
    """
    n = q.shape[0]
    blocks = work[n:n + 5].reshape((10, 3))
    cur_r = blocks[0:3]
    tmp = blocks[3:6]
    rot = blocks[6:9]
    cur_p = blocks[9]
    for r in range(3):
        cur_p[r] = 0.0
        for c in range(3):
            cur_r[r, c] = 1.0 if r == c else 0.0
    for i in range(n):
        pl = placements[i]
        # cur = cur * placement
        p0 = cur_p[0] + cur_r[0, 0] * pl[0, 3] + cur_r[0, 1] * pl[1, 3] + cur_r[0, 2] * pl[2, 3]
        p1 = cur_p[1] + cur_r[1, 0] * pl[0, 3] + cur_r[1, 1] * pl[1, 3] + cur_r[1, 2] * pl[2, 3]
        p2 = cur_p[2] + cur_r[2, 0] * pl[0, 3] + cur_r[2, 1] * pl[1, 3] + cur_r[2, 2] * pl[2, 3]
        for r in range(3):
            for c in range(3):
                tmp[r, c] = (cur_r[r, 0] * pl[0, c] + cur_r[r, 1] * pl[1, c]
                             + cur_r[r, 2] * pl[2, c])
        cur_p[0] = p0
        cur_p[1] = p1
        cur_p[2] = p2
        c_q = math.cos(q[i])
        s_q = math.sin(q[i])
        ax = axis_index[i]
        if ax >= 0:
            for r in range(3):
                for c in range(3):
                    rot[r, c] = 1.0 if (r == ax and c == ax) else 0.0
            j1 = (ax + 1) % 3
            j2 = (ax + 2) % 3
            rot[j1, j1] = c_q
            rot[j2, j2] = c_q
            rot[j1, j2] = -s_q
            rot[j2, j1] = s_q
        else:
            x, y, z = axes[i, 0], axes[i, 1], axes[i, 2]
            t = 1.0 - c_q
            rot[0, 0] = c_q + t * x * x
            rot[1, 1] = c_q + t * y * y
            rot[2, 2] = c_q + t * z * z
            rot[0, 1] = t * x * y - s_q * z
            rot[1, 0] = t * x * y + s_q * z
            rot[0, 2] = t * x * z + s_q * y
            rot[2, 0] = t * x * z - s_q * y
            rot[1, 2] = t * y * z - s_q * x
            rot[2, 1] = t * y * z + s_q * x
        for r in range(3):
            for c in range(3):
                w = 0.0
                for k in range(3):
                    w += tmp[r, k] * rot[k, c]
                cur_r[r, c] = w
        # World axis and origin of joint i (the rotation about the axis leaves it fixed).
        for r in range(3):
            a = 0.0
            for k in range(3):
                a += tmp[r, k] * axes[i, k]
            work[i, r] = a
            work[i, 3 + r] = cur_p[r]
        if i + 1 == support:
            for r in range(3):
                v = cur_p[r]
                for k in range(3):
                    v += cur_r[r, k] * tool[k, 3]
                pose[r, 3] = v
                for c in range(3):
                    w = 0.0
                    for k in range(3):
                        w += cur_r[r, k] * tool[k, c]
                    pose[r, c] = w
    pose[3, 0] = 0.0
    pose[3, 1] = 0.0
    pose[3, 2] = 0.0
    pose[3, 3] = 1.0
    for i in range(n):
        if i >= support:
            for r in range(6):
                jac[r, i] = 0.0
            continue
        ax0, ax1, ax2 = work[i, 0], work[i, 1], work[i, 2]
        d0 = pose[0, 3] - work[i, 3]
        d1 = pose[1, 3] - work[i, 4]
        d2 = pose[2, 3] - work[i, 5]
        l0 = ax1 * d2 - ax2 * d1
        l1 = ax2 * d0 - ax0 * d2
        l2 = ax0 * d1 - ax1 * d0
        for r in range(3):
            jac[r, i] = pose[0, r] * l0 + pose[1, r] * l1 + pose[2, r] * l2
            jac[3 + r, i] = pose[0, r] * ax0 + pose[1, r] * ax1 + pose[2, r] * ax2
