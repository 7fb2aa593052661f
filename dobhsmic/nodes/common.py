"""Shared helpers of the dobhsmic nodes (the servo bridge uses them too).

Stamp and wrench conversions between numpy and ROS messages, the log throttle period, and
the joint-state input types of :mod:`dobhsmic.nodes.joint_state_filter` (re-exported for
the nodes). The Jazzy ``main()`` pattern is :mod:`dobhsmic.nodes.process`; parameters are
declared from the node schemas (:mod:`dobhsmic.nodes.parameters`,
:mod:`dobhsmic.nodes.parameter_table`).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

from dobhsmic.nodes.joint_state_filter import (  # noqa: F401 - re-exported for the nodes
    JointSample,
    JointStateFilter,
    stamp_to_ns,
)

Array = NDArray[np.float64]

THROTTLE_S = 1.0
OUTPUT_HISTORY = 5000
"""History depth of the reliable data outputs (bridge, observer, lockstep controller): a
reliable subscriber that lags behind, a bag recorder on a loaded machine, loses no sample
unless it falls this many samples behind (5 s at 1 kHz); with a shallow history the writer
overwrites what the lagging reader has not acknowledged yet (gaps in the recording)."""


# --------------------------------------------------------------------------- joint states


def ns_to_stamp(t_ns: int, stamp: Any) -> Any:
    """Write integer nanoseconds into a ``builtin_interfaces/Time`` and return it."""
    stamp.sec, stamp.nanosec = divmod(int(t_ns), 1_000_000_000)
    return stamp


def seconds_to_ns(t_s: float) -> int:
    """Round seconds to integer nanoseconds (sim time is a whole number of ns per cycle)."""
    return int(round(t_s * 1e9))


def wrench_from_msg(msg: Any) -> Array:
    """Return a ``geometry_msgs/WrenchStamped`` as ``[fx, fy, fz, mx, my, mz]``."""
    w = msg.wrench
    f, m = w.force, w.torque
    return np.array((f.x, f.y, f.z, m.x, m.y, m.z), dtype=np.float64)


def wrench_to_msg(wrench: Array | Sequence[float], msg: Any) -> Any:
    """Write ``[fx, fy, fz, mx, my, mz]`` into a ``geometry_msgs/WrenchStamped``."""
    w = (wrench.tolist() if isinstance(wrench, np.ndarray) and wrench.dtype == np.float64
         else [float(v) for v in wrench])
    f, m = msg.wrench.force, msg.wrench.torque
    f.x, f.y, f.z, m.x, m.y, m.z = w
    return msg
