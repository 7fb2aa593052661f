"""The ``disturbance_observer`` node: momentum observer on ``/joint_states`` -> ``~/wrench``.

Subscriptions:
    ``/joint_states`` (sensor_msgs/JointState): position = encoder (rad), velocity = motor
    velocity signal (rad/s), effort = joint torque from the motor current (N m). The model's
    joints are picked by name: any order, extra joints (a gripper's) ignored, a message
    without one of them dropped (``missing_joint``, throttled error naming it).

Robot model: ``model_file`` (the RB03A1-like arm's nominal URDF by default), or with ``arm``
(``config/arms/NAME.yaml``) any serial arm with 6 or 7 joints, its URDF from the
``robot_description`` parameter, the latched ``/robot_description`` topic
(``robot_description_timeout_s`` > 0) or the arm YAML (:mod:`dobhsmic.nodes.robot_description`).

Publications (header stamp = stamp of the joint state they were computed from):
    ``~/wrench`` (geometry_msgs/WrenchStamped, frame ``tool_frame`` = ``tool0``): estimated
    external wrench ON the robot about the tool0 origin, in tool0 axes (eq. 11). Pressing
    onto a workpiece gives ``force.z < 0``.
    ``~/joint_disturbance`` (sensor_msgs/JointState): ``name`` = joint names, ``effort`` =
    the residual r (estimated external joint torque, N m); position and velocity empty.
    ``~/naive_wrench`` (WrenchStamped, tool0; if ``publish_naive``): the direct estimate
    through the Jacobian without observer (``ObserverEstimate.naive_wrench_tool0``, same sign
    convention as ``~/wrench``), for comparison.

Services:
    ``~/reset`` (std_srvs/Trigger): restart the observer (``p_hat = p``, ``r = 0``) at the
    next joint state.

Parameters: ``dobhsmic/nodes/disturbance_observer_parameters.yaml`` (names, types, defaults,
units, constraints; the README's table is generated from it); the observer is built by
:func:`dobhsmic.core.builder.build_observer` from them. Gains, friction and compensation can
be changed at run time (validated; the observer restarts with the new values). A new
``compensation_file`` alone is hot-loaded into the running observer (its state is kept), as
``python -m dobhsmic.tools.calibrate --observer`` does after a calibration.

Invalid joint states (wrong names or count, NaN/Inf, an older stamp, a stamp further ahead
than the elapsed wall time justifies (``inputs.max_future_s``), an effort beyond the URDF
effort limit times ``inputs.effort_limit_factor``) are dropped and counted with a throttled
error (:class:`dobhsmic.nodes.joint_state_filter.JointStateFilter`). Each accepted joint state
gives exactly one estimate, published once.

Timing from the stamps: each update integrates over the stamp interval to the previous
accepted sample (the discretisation is exact for any interval), so a missed sample costs
nothing; the missed samples are counted. After a gap longer than ``inputs.gap_s`` (the
driver or this node stalled), or when the stream restarts its clock, the observer restarts
*warm*: the residual keeps its last value (:meth:`MomentumObserver.restart_warm`), logged
with the gap. ``input_sync: exact`` takes every joint state in order (lockstep); ``latest``
only the newest, best effort (real time: a late cycle leaves no backlog).

``/diagnostics`` (diagnostic_msgs/DiagnosticArray, 1 Hz): sample rate, last input age,
dropped samples per reason, missed samples, gaps, restarts.

Managed (``--managed``): a ROS 2 lifecycle node (:mod:`dobhsmic.nodes.lifecycle`); it
estimates only while active.
"""

from __future__ import annotations

from dataclasses import dataclass
import sys
import time
from typing import Any

from geometry_msgs.msg import WrenchStamped
import numpy as np
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
from std_srvs.srv import Trigger

from dobhsmic.core.builder import ObserverSettings, build_dynamics, build_observer
from dobhsmic.core.errors import ConfigError, require
from dobhsmic.core.observer import MomentumObserver, TorqueCompensation
from dobhsmic.core.settings import defaults, parse
from dobhsmic.nodes.common import (
    OUTPUT_HISTORY,
    THROTTLE_S,
    JointSample,
    JointStateFilter,
    ns_to_stamp,
    wrench_to_msg,
)
from dobhsmic.nodes.diagnostics import OK, WARN, NodeDiagnostics, RateMeter
from dobhsmic.nodes.parameter_table import ParameterTable
from dobhsmic.nodes.parameters import load_schema, settings_values

NODE_NAME = 'disturbance_observer'
SENSOR_QOS = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
# Real time: the newest sample only, best effort (a lost sample is a missed sample, judged by
# its stamps; a reliable reader would stall ~100 ms for the retransmission of a lost one).
LATEST_QOS = QoSProfile(depth=1, reliability=ReliabilityPolicy.BEST_EFFORT)
OUTPUT_QOS = QoSProfile(depth=OUTPUT_HISTORY, reliability=ReliabilityPolicy.RELIABLE,
                        durability=DurabilityPolicy.TRANSIENT_LOCAL)
"""The estimates, and in lockstep the joint states: a transient-local subscriber matched after a
sample was published still receives it; volatile and best-effort subscribers match too."""
SETTINGS_DEFAULTS = defaults(ObserverSettings)
SCHEMA = load_schema(f'{NODE_NAME}_parameters.yaml', SETTINGS_DEFAULTS)

@dataclass(frozen=True)
class ObserverNodeConfig:
    """Typed configuration of the node.

    Attributes:
        settings: The core observer settings.
        publish_naive: Publish ``~/naive_wrench``.
        input_sync: ``exact`` (every sample) or ``latest`` (the newest only).
    """

    settings: ObserverSettings
    publish_naive: bool
    input_sync: str = 'exact'


def build_config(values: dict[str, Any], n_joints: int | None = None) -> ObserverNodeConfig:
    """Build the node configuration from coerced parameter values (raises ConfigError).

    ``n_joints``: the model's joint count once known (without an arm: ``joint_names``).
    """
    settings = parse(ObserverSettings, settings_values(values, list(SETTINGS_DEFAULTS)))
    if n_joints is None and not settings.arm:
        n_joints = len(settings.joint_names)
    settings.observer_config(n_joints)  # K_I, friction validated now
    path = settings.compensation_path()
    if path is not None:  # validate now, the reason reported to the caller
        table = TorqueCompensation.load(path)
        require(n_joints is None or table.n == n_joints, ConfigError,
                f'compensation_file: expected a table of {n_joints} joints, got {table.n} '
                f'({path})')
    return ObserverNodeConfig(settings, values['publish_naive'], values['input_sync'])


class DisturbanceObserverNode(Node):
    """rclpy adapter around :class:`dobhsmic.core.observer.MomentumObserver`."""

    def __init__(self, *, managed: bool = False, **kwargs: Any) -> None:
        """Declare the parameters; unless ``managed``, configure and start estimating.

        A managed node (:mod:`dobhsmic.nodes.lifecycle`) waits for its configure and
        activate transitions.
        """
        super().__init__(NODE_NAME, **kwargs)
        self._n_joints: int | None = None
        self.active = not managed
        self.params = ParameterTable(self, SCHEMA, self._build_config, self._on_config,
                                     deferred=managed)
        if not managed:
            self.configure()

    def configure(self) -> None:
        """Check the parameters, load the model and create the topics and services."""
        self._n_joints = None
        cfg = self.params.check()
        settings = cfg.settings
        description, source = self._description(settings)
        self.dynamics = build_dynamics(settings, description)
        self._n_joints = self.dynamics.n
        build_config(dict(self.params.values), self._n_joints)   # sizes against the model
        self.observer = self._make_observer(cfg)
        joints = self.dynamics.joint_names
        self.filter = JointStateFilter(joints, self.get_logger(),
                                       checks=settings.inputs.check_config(settings.dt_s),
                                       effort_limit_nm=self.dynamics.effort_limit_nm)
        self.warm_restarts = 0
        self.samples = RateMeter()
        self.diagnostics = NodeDiagnostics(self, 'momentum observer', self._diagnostics)
        self.pub_wrench = self.create_publisher(WrenchStamped, '~/wrench', OUTPUT_QOS)
        self.pub_naive = self.create_publisher(WrenchStamped, '~/naive_wrench', OUTPUT_QOS)
        self.pub_joint = self.create_publisher(JointState, '~/joint_disturbance', OUTPUT_QOS)
        self.create_subscription(JointState, '/joint_states', self._on_joint_state,
                                 OUTPUT_QOS if cfg.input_sync == 'exact' else LATEST_QOS)
        self.create_service(Trigger, '~/reset', self._on_reset)
        # Messages are reused every cycle (publish() serialises synchronously).
        self._wrench_msg = WrenchStamped()
        self._wrench_msg.header.frame_id = settings.tool_frame
        self._naive_msg = WrenchStamped()
        self._naive_msg.header.frame_id = settings.tool_frame
        self._joint_msg = JointState()
        self._joint_msg.header.frame_id = self.dynamics.tool_frame
        self._joint_msg.name = list(joints)
        for msg in (self._wrench_msg, self._naive_msg):
            msg.header.frame_id = self.dynamics.tool_frame
        self.get_logger().info(
            f'observing {list(joints)} with model {source}, '
            f'K_I={list(settings.gains())} 1/s, wrench in {self.dynamics.tool_frame}')

    def _build_config(self, values: dict[str, Any]) -> ObserverNodeConfig:
        return build_config(values, self._n_joints)

    def _description(self, settings: ObserverSettings) -> tuple[str, str]:
        """URDF text from the parameter or the latched topic (``''`` if neither), source."""
        from dobhsmic.nodes.robot_description import parameter_or_topic_description
        timeout_s = float(self.params.values['robot_description_timeout_s'])
        text, source = parameter_or_topic_description(self, settings.robot_description,
                                                      timeout_s)
        return text, source or settings.arm or settings.model_file

    def _make_observer(self, cfg: ObserverNodeConfig) -> MomentumObserver:
        """A fresh observer (its compensation table read anew: no search state carried)."""
        return build_observer(cfg.settings, self.dynamics)

    def _on_config(self, cfg: ObserverNodeConfig, changed: set[str]) -> None:
        if changed == {'compensation_file'}:
            path = cfg.settings.compensation_path()
            table = TorqueCompensation.load(path) if path is not None else None
            self.observer.compensation = table
            self.get_logger().info(f'compensation table {path or "none"} loaded (observer '
                                   'state kept)')
            return
        self.observer = self._make_observer(cfg)
        self.get_logger().info(f'parameters {sorted(changed)} changed: observer restarted')

    def _on_reset(self, request: Trigger.Request, response: Trigger.Response,
                  ) -> Trigger.Response:
        self.observer = self._make_observer(self.params.config)
        response.success = True
        response.message = 'observer restarts at the next joint state (r = 0)'
        return response

    def _on_joint_state(self, msg: JointState) -> None:
        if not self.active:
            return  # inactive (lifecycle): no estimate; the gap restarts the observer warm
        sample, reason = self.filter.classify(msg)
        if sample is None:
            self.filter.reject(msg, reason)  # counts and logs the drop
            return
        self.process(self.filter.commit(sample))

    def process(self, sample: JointSample) -> Any:
        """Run one observer update on an accepted sample and publish the results."""
        timing = sample.timing
        dt = None
        if timing is not None and (timing.gap or timing.resync) and self.observer.initialized:
            self.observer.restart_warm()
            self.warm_restarts += 1
            why = 'the stream restarted its clock' if timing.resync else (
                f'{timing.dt_s:.3f} s without a joint state')
            self.get_logger().warning(f'{why}: observer restarted warm (residual kept); '
                                      f'{self.warm_restarts} restarts so far',
                                      throttle_duration_sec=THROTTLE_S)
        elif timing is not None and timing.missed:
            dt = timing.dt_s  # missed samples: integrate over the stamp interval
        self.samples.tick()
        est = self.observer.update(sample.q_rad, sample.dq_rad_s, sample.tau_nm, dt_s=dt)
        self._publish(sample.stamp_ns, est)
        return est

    def _diagnostics(self) -> tuple[bytes, str, dict[str, Any]]:
        rate = self.samples.rate()
        last = self.filter.timeline.last_arrival_s
        age_ms = (time.monotonic() - last) * 1e3 if self.filter.accepted else float('nan')
        values: dict[str, Any] = {
            'joint_state_rate_hz': rate, 'last_sample_age_ms': age_ms,
            'samples': self.filter.accepted, 'missed_samples': self.filter.timeline.missed,
            'sample_gaps': self.filter.timeline.gaps, 'warm_restarts': self.warm_restarts,
            'stream_resyncs': self.filter.timeline.resyncs}
        for reason, n in self.filter.rejected.counts.items():
            values[f'joint_states_dropped_{reason}'] = n
        if rate > 0.0:
            return OK, f'estimating at {rate:.0f} Hz', values
        return WARN, 'no joint states in the last period', values

    def _publish(self, stamp_ns: int, est: Any) -> None:
        """Publish ``~/wrench`` first (the controller waits for it), then the diagnostics.

        The diagnostics are serialised only when someone subscribes (volatile QoS: a
        message without a matched subscription is lost anyway).
        """
        msg = self._wrench_msg
        ns_to_stamp(stamp_ns, msg.header.stamp)
        wrench_to_msg(est.wrench_tool0, msg)
        self.pub_wrench.publish(msg)
        if self.params.config.publish_naive and self.pub_naive.get_subscription_count():
            naive = self._naive_msg
            naive.header.stamp = msg.header.stamp
            wrench_to_msg(est.naive_wrench_tool0, naive)
            self.pub_naive.publish(naive)
        if self.pub_joint.get_subscription_count():
            joint = self._joint_msg
            joint.header.stamp = msg.header.stamp
            joint.effort = np.asarray(est.r_nm, dtype=np.float64).tolist()
            self.pub_joint.publish(joint)


def main(args: list[str] | None = None) -> int:
    """Entry point of the ``disturbance_observer`` executable (``--managed``: a lifecycle node)."""
    from dobhsmic.nodes import lifecycle
    return lifecycle.main(DisturbanceObserverNode, NODE_NAME, args)


if __name__ == '__main__':
    sys.exit(main())
