"""Path topics of the controller: ``~/path``, ``~/setpoint``, ``~/stop_path``, ``~/path_state``.

A thin adapter around :class:`dobhsmic.core.path_requests.PathRequests` (the checks and
the playing are the core's):

* ``~/path`` (nav_msgs/Path, reliable, transient local depth 1: a path published before
  the controller started still arrives): time-stamped poses of tool0 in ``path.base_frame``;
  stamps in the joint-state clock (the driver's stamps; sim time in the simulation). The
  path starts at its first stamp and replaces what plays, blended in bumplessly;
* ``~/setpoint`` (geometry_msgs/PoseStamped, reliable depth 100): a setpoint stream, each
  reached at its stamp;
* ``~/stop_path`` (std_srvs/Trigger): the playing path decelerates to rest;
* ``~/path_state`` (std_msgs/String, transient local depth 1): the last verdict, one line
  (``path accepted: ...``, ``path rejected: speed: expected ..., got ...``, ``stop: ...``,
  ``path queued: ...`` while no joint state arrived yet); each verdict is logged too
  (rejections as errors).

Requests are handled at the start of the next control cycle (:meth:`PathInput.cycle`), so
the reference changes only between two steps of the pipeline, in the control thread.
"""

from __future__ import annotations

from typing import Any

from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Path
import numpy as np
from numpy.typing import NDArray
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import String
from std_srvs.srv import Trigger

from dobhsmic.core.path_reference import PathReference
from dobhsmic.core.path_requests import PathRequests, PathVerdict
from dobhsmic.core.path_settings import PathInputSettings
from dobhsmic.core.path_validation import PathRejectedError
from dobhsmic.core.pipeline import ForceControlPipeline
from dobhsmic.core.trajectory import Trajectory
from dobhsmic.nodes.common import THROTTLE_S
from dobhsmic.nodes.path_messages import path_from_msg, setpoint_from_msg

Array = NDArray[np.float64]
LATCHED_QOS = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)
SETPOINT_QOS = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)


class PathInput:
    """Path topics of one controller node (module docstring).

    Args:
        node: The controller node.
        settings: ``path.*`` settings.
        base_frame: The resolved required frame.
        spread: Spread reachability checks over cycles (``input_sync: latest``).
        motion_start_ns: ``motion_start_s`` in ns (sample time 0 in the joint-state clock).
    """

    def __init__(self, node: Node, settings: PathInputSettings, base_frame: str, *,
                 spread: bool, motion_start_ns: int) -> None:
        self.node = node
        self.settings = settings
        self.requests = PathRequests(settings, base_frame, spread=spread)
        self.motion_start_ns = int(motion_start_ns)
        self.reference: PathReference | None = None
        self.last_t_s: float | None = None
        self.last_verdict = ''
        self.pub_state = node.create_publisher(String, '~/path_state', LATCHED_QOS)
        if settings.enabled:
            node.create_subscription(Path, '~/path', self._on_path, LATCHED_QOS)
            node.create_subscription(PoseStamped, '~/setpoint', self._on_setpoint,
                                     SETPOINT_QOS)
            node.create_service(Trigger, '~/stop_path', self._on_stop)

    def configure(self, settings: PathInputSettings) -> None:
        """New ``path.*`` settings (for requests handled from now on)."""
        self.settings = settings
        self.requests.configure(settings)

    def make_reference(self, line: Trajectory) -> PathReference:
        """The reference of a new pipeline: ``line`` until a path takes over."""
        if self.reference is not None and self.reference.label != 'parameter line':
            self._report(PathVerdict('path', False, f'path dropped: {self.reference.label} '
                                     'ended by the controller rebuild (parameter change)'))
        self.reference = PathReference(line, stop_s=self.settings.stop_s,
                                       blend_s=self.settings.blend_s)
        return self.reference

    # ------------------------------------------------------------------ inputs

    def _sample_time(self, stamp_ns: int) -> float:
        return (int(stamp_ns) - self.motion_start_ns) * 1e-9

    def _arrival_t(self) -> float:
        """Sample time at arrival: the last processed cycle's (-inf before the first)."""
        return self.last_t_s if self.last_t_s is not None else float('-inf')

    def _on_path(self, msg: Path) -> None:
        try:
            frame, stamps, poses = path_from_msg(msg)
        except PathRejectedError as exc:
            self._report(self.requests.reject('path', str(exc)))
            return
        self.requests.submit_path(frame, [self._sample_time(s) for s in stamps], poses,
                                  self._arrival_t())
        if self.reference is None:
            self._publish(f'path queued: {len(poses)} poses, checked at the first joint state')

    def _on_setpoint(self, msg: PoseStamped) -> None:
        try:
            frame, stamp, pose = setpoint_from_msg(msg)
        except PathRejectedError as exc:
            self._report(self.requests.reject('setpoint', str(exc)))
            return
        self.requests.submit_setpoint(frame, self._sample_time(stamp), pose, self._arrival_t())

    def _on_stop(self, request: Trigger.Request, response: Trigger.Response,
                 ) -> Trigger.Response:
        self.requests.submit_stop()
        response.success = True
        response.message = 'stop requested: the path decelerates to rest from the next cycle'
        return response

    # ------------------------------------------------------------------ the cycle

    def cycle(self, pipeline: ForceControlPipeline, t_s: float) -> None:
        """Handle the queued requests before the pipeline's step at sample time ``t_s``."""
        self.last_t_s = t_s
        reference = self.reference
        if reference is None or not self.requests.pending:
            return
        q_now = pipeline.last_q_command
        if q_now is None:
            return
        tau_now = pipeline.clock.sample(t_s).tau_s
        for verdict in self.requests.cycle(reference, tau_now, t_s, q_now, pipeline.ik):
            self._report(verdict)

    def _report(self, verdict: PathVerdict) -> None:
        log = self.node.get_logger()
        if not verdict.accepted and verdict.source == 'setpoint':  # a stream: throttled
            log.error(verdict.text, throttle_duration_sec=THROTTLE_S)
        elif not verdict.accepted:
            log.error(verdict.text)
        elif not verdict.quiet:
            log.info(verdict.text)
        if not verdict.quiet:
            self._publish(verdict.text)

    def _publish(self, text: str) -> None:
        self.last_verdict = text
        msg = String()
        msg.data = text
        self.pub_state.publish(msg)

    def describe(self) -> dict[str, Any]:
        """Counters and what plays (for diagnostics)."""
        return {'path_accepted': self.requests.accepted, 'path_rejected': self.requests.rejected,
                'path_pending': self.requests.pending,
                'path': '' if self.reference is None else self.reference.label}
