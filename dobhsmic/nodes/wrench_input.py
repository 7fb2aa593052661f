"""The wrench input of the ``hsmic_controller`` node: checks, the latest sample, restarts.

Each ``geometry_msgs/WrenchStamped`` is checked before it replaces the latest one: values
must be finite, and its stamp is judged by a :class:`dobhsmic.core.sample_timing.SampleTimeline`
(duplicates are accepted - the lockstep bridge may re-send -, out-of-order and future stamps
are dropped with a throttled error, a suspect stamp waits for the next sample to decide).
A stream that was away for more than ``supervision.wrench_gap_s`` (a restarted or stalled
observer) or re-synchronised its stamps is a *restart*: the node tells the pipeline once,
which then resumes only after ``supervision.wrench_settle_s``.

The wrench is kept as received (tool0 from the observer, the raw ``ft_sensor`` reading with
``wrench_source: sensor``: the node converts it with the cycle's joint positions).
"""

from __future__ import annotations

from collections.abc import Callable
import math
import time
from typing import Any

import numpy as np
from numpy.typing import NDArray

from dobhsmic.core.sample_timing import SampleCheckConfig, SampleTimeline
from dobhsmic.nodes.common import THROTTLE_S, stamp_to_ns, wrench_from_msg

Array = NDArray[np.float64]


class WrenchInput:
    """The latest accepted wrench of a stream, its stamp and its counters.

    Args:
        checks: Stamp thresholds of the stream (``gap_s`` = ``supervision.wrench_gap_s``).
        logger: rclpy logger for the throttled drop errors.
        clock: Wall-clock source of the arrival times, s.

    Attributes:
        wrench: The latest accepted ``[fx, fy, fz, mx, my, mz]`` (N, N m), None before the
            first.
        stamp_ns: Its header stamp, ns (None before the first).
        rejected: Wrenches dropped so far (non-finite values, bad stamps).
        restarts: Times the stream came back after a gap or re-synchronised.
    """

    def __init__(self, checks: SampleCheckConfig, logger: Any, *,
                 clock: Callable[[], float] = time.monotonic) -> None:
        self.timeline = SampleTimeline(checks)
        self._logger = logger
        self._clock = clock
        self.wrench: Array | None = None
        self.stamp_ns: int | None = None
        self.rejected = 0
        self.restarts = 0
        self._restart_pending = False

    def accept(self, msg: Any) -> bool:
        """Check ``msg`` and keep it as the latest wrench; True if it was kept."""
        w = wrench_from_msg(msg)
        stamp = stamp_to_ns(msg.header.stamp)
        values = w.tolist()
        # A sum is finite iff every term is (unless it overflows: then check each).
        if not math.isfinite(sum(values)) and not all(map(math.isfinite, values)):
            self._reject('expected finite values, got NaN or Inf')
            return False
        verdict = self.timeline.classify(stamp, self._clock())
        if verdict.future:
            self._reject(f'stamped in the future: {verdict.future_detail}')
        if not verdict.accepted and verdict.reason not in ('duplicate', 'suspect'):
            self._reject(verdict.detail)
            return False
        if verdict.reason == 'suspect':
            return False  # the next wrench decides (SampleTimeline)
        self.timeline.commit(verdict)
        if verdict.gap or verdict.resync:  # the source was away: it restarted or stalled
            self.restarts += 1
            self._restart_pending = True
        self.wrench = w
        self.stamp_ns = stamp
        return True

    def take_restart(self) -> bool:
        """True once after each restart of the stream (then False until the next one)."""
        pending, self._restart_pending = self._restart_pending, False
        return pending

    def _reject(self, why: str) -> None:
        self.rejected += 1
        self._logger.error(f'dropped wrench: {why} ({self.rejected} so far)',
                           throttle_duration_sec=THROTTLE_S)
