"""``nav_msgs/Path`` and ``geometry_msgs/PoseStamped`` to and from poses (4x4, base frame).

Quaternions are ``(x, y, z, w)`` as in the messages; one whose norm is off 1 by more than
:data:`QUATERNION_TOLERANCE` is rejected (never silently renormalised from garbage), a
smaller deviation is normalised. A pose of a path with its own ``header.frame_id`` must
name the path's frame (or leave it empty).
"""

from __future__ import annotations

from collections.abc import Sequence
import math

from geometry_msgs.msg import Pose, PoseStamped
from nav_msgs.msg import Path
import numpy as np
from numpy.typing import ArrayLike, NDArray
import pinocchio as pin

from dobhsmic.core.path_validation import PathRejectedError
from dobhsmic.nodes.common import ns_to_stamp, stamp_to_ns

Array = NDArray[np.float64]
QUATERNION_TOLERANCE = 1e-3


def _rotation(x: float, y: float, z: float, w: float) -> Array:
    norm = math.sqrt(x * x + y * y + z * z + w * w)
    if not math.isfinite(norm) or abs(norm - 1.0) > QUATERNION_TOLERANCE:
        raise PathRejectedError(f'orientation: expected a unit quaternion, got norm {norm:.6g}')
    x, y, z, w = x / norm, y / norm, z / norm, w / norm
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


def pose_from_msg(pose: Pose) -> Array:
    """``base_T_tool0`` (4, 4) of a ``geometry_msgs/Pose``.

    Raises:
        PathRejectedError: A non-finite position or a quaternion that is not unit.
    """
    p, o = pose.position, pose.orientation
    out = np.eye(4)
    out[:3, :3] = _rotation(float(o.x), float(o.y), float(o.z), float(o.w))
    out[:3, 3] = (float(p.x), float(p.y), float(p.z))
    if not np.all(np.isfinite(out[:3, 3])):
        raise PathRejectedError(f'position: expected finite values, got {out[:3, 3].tolist()}')
    return out


def pose_to_msg(pose_base: ArrayLike) -> Pose:
    """A ``geometry_msgs/Pose`` of ``base_T_tool0`` (4, 4)."""
    t = np.asarray(pose_base, dtype=np.float64)
    x, y, z, w = (float(v) for v in pin.Quaternion(t[:3, :3]).coeffs())
    msg = Pose()
    msg.position.x, msg.position.y, msg.position.z = (float(v) for v in t[:3, 3])
    msg.orientation.x, msg.orientation.y, msg.orientation.z, msg.orientation.w = x, y, z, w
    return msg


def path_from_msg(msg: Path) -> tuple[str, list[int], list[Array]]:
    """``(frame_id, stamps_ns, poses)`` of a ``nav_msgs/Path``.

    Raises:
        PathRejectedError: A pose in another frame, or a bad pose.
    """
    frame = str(msg.header.frame_id)
    stamps: list[int] = []
    poses: list[Array] = []
    for i, ps in enumerate(msg.poses):
        own = str(ps.header.frame_id)
        if own and own != frame:
            raise PathRejectedError(f'frame: expected pose {i} in the path frame {frame!r} '
                                    f'(or none), got {own!r}')
        stamps.append(stamp_to_ns(ps.header.stamp))
        poses.append(pose_from_msg(ps.pose))
    return frame, stamps, poses


def setpoint_from_msg(msg: PoseStamped) -> tuple[str, int, Array]:
    """``(frame_id, stamp_ns, pose)`` of a ``geometry_msgs/PoseStamped`` setpoint."""
    return str(msg.header.frame_id), stamp_to_ns(msg.header.stamp), pose_from_msg(msg.pose)


def path_to_msg(frame_id: str, stamps_ns: Sequence[int], poses: Sequence[ArrayLike]) -> Path:
    """A ``nav_msgs/Path`` of poses with their stamps (the header stamped with the first)."""
    msg = Path()
    msg.header.frame_id = frame_id
    if stamps_ns:
        ns_to_stamp(int(stamps_ns[0]), msg.header.stamp)
    for stamp, pose in zip(stamps_ns, poses):
        ps = PoseStamped()
        ps.header.frame_id = frame_id
        ns_to_stamp(int(stamp), ps.header.stamp)
        ps.pose = pose_to_msg(pose)
        msg.poses.append(ps)
    return msg
