"""The ``disturbance_observer`` node: momentum observer on ``/joint_states`` -> ``~/wrench``.

Subscriptions:
    ``/joint_states`` (sensor_msgs/JointState): position = encoder (rad), velocity = motor
    velocity signal (rad/s), effort = joint torque from the motor current (N m). Joint order
    comes from the ``joint_names`` parameter, never from message order.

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

Parameters (``config/observer.yaml``): ``joint_names``, ``model_file`` (nominal URDF),
``tool_frame``, ``gains_per_s`` (K_I, 1/s), ``dt_s``, ``friction.viscous_nm_s_rad``,
``friction.coulomb_nm``, ``friction.sign_velocity_rad_s``, ``jacobian_damping``,
``compensation_file`` ('' = none), ``publish_naive``. Gains, friction and compensation can be
changed at run time (validated; the observer restarts with the new values).

Invalid joint states (wrong names or count, NaN/Inf, older stamp) are dropped and counted
with a throttled error. A joint state with the same stamp as the last one processed (a
lockstep start-up resend) is not integrated again; the cached estimate is re-published.
"""

from __future__ import annotations

from dataclasses import dataclass
import sys
from typing import Any

from geometry_msgs.msg import WrenchStamped
import numpy as np
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
from std_srvs.srv import Trigger

from dobhsmic.core.description import JOINT_NAMES
from dobhsmic.core.dynamics import RobotDynamics
from dobhsmic.core.errors import ConfigError
from dobhsmic.core.observer import MomentumObserver, ObserverConfig, TorqueCompensation
from dobhsmic.core.paths import share_file
from dobhsmic.nodes.common import (
    JointSample,
    JointStateFilter,
    ParameterTable,
    ParamSpec,
    ns_to_stamp,
    run_node,
    wrench_to_msg,
)

NODE_NAME = 'disturbance_observer'
DEFAULT_MODEL_FILE = 'description/rb03a1_like_nominal_paper_like.urdf'
# paper_like nominal friction (DESIGN.md section 7): f2 = 0.8 f_c, f1 = 1.2 f_v.
NOMINAL_COULOMB_NM = (0.96, 1.2, 0.64, 0.2, 0.16, 0.096)
NOMINAL_VISCOUS_NM_S_RAD = (2.4, 2.4, 1.44, 0.36, 0.3, 0.18)
PAPER_K_I = (1.0, 10.0, 5.0, 0.5, 1.0, 0.01)
SENSOR_QOS = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)

PARAMS = (
    ParamSpec('joint_names', list(JOINT_NAMES), 'joint order of every vector (the message '
              'order is ignored)', kind='str_array', length=6, read_only=True),
    ParamSpec('model_file', DEFAULT_MODEL_FILE, 'nominal robot URDF (path relative to the '
              'package share directory, or absolute)', kind='str', read_only=True),
    ParamSpec('tool_frame', 'tool0', 'frame of the estimated wrench (URDF frame name)',
              kind='str', read_only=True),
    ParamSpec('gains_per_s', list(PAPER_K_I), 'observer gains K_I (eq. 9) per joint, 1/s '
              '(> 0)', kind='float_array', length=6, low=0.0, high=1e5),
    ParamSpec('dt_s', 0.001, 'sample period of the joint states, s', low=1e-5, high=1.0),
    ParamSpec('friction.viscous_nm_s_rad', list(NOMINAL_VISCOUS_NM_S_RAD), 'nominal viscous '
              'friction f1 (eq. 2), N m s/rad', kind='float_array', length=6, low=0.0),
    ParamSpec('friction.coulomb_nm', list(NOMINAL_COULOMB_NM), 'nominal Coulomb friction f2 '
              '(eq. 2), N m', kind='float_array', length=6, low=0.0),
    ParamSpec('friction.sign_velocity_rad_s', 1e-3, 'velocity scale of the smooth sign '
              'tanh(dq / scale) of eq. 2, rad/s', low=1e-9, high=10.0),
    ParamSpec('jacobian_damping', 1e-4, 'maximum lambda^2 of the damped J^-T', low=0.0,
              high=1.0),
    ParamSpec('compensation_file', '', 'torque compensation table (.npz or .yaml, '
              "see TorqueCompensation); '' = none", kind='str'),
    ParamSpec('publish_naive', True, 'also publish ~/naive_wrench (direct J^-T estimate)',
              kind='bool'),
)


@dataclass(frozen=True)
class ObserverNodeConfig:
    """Typed configuration of the node.

    Attributes:
        joint_names: Joint order.
        model_file: Resolved nominal URDF path.
        tool_frame: Wrench frame.
        observer: Core observer settings.
        compensation_file: Resolved compensation file, or ''.
        publish_naive: Publish ``~/naive_wrench``.
    """

    joint_names: tuple[str, ...]
    model_file: str
    tool_frame: str
    observer: ObserverConfig
    compensation_file: str
    publish_naive: bool


def build_config(values: dict[str, Any]) -> ObserverNodeConfig:
    """Build the node configuration from coerced parameter values (raises ConfigError)."""
    names = tuple(values['joint_names'])
    if len(set(names)) != len(names):
        raise ConfigError(f'joint_names: expected distinct names, got {list(names)}')
    observer = ObserverConfig.from_mapping({
        'gains_per_s': values['gains_per_s'], 'dt_s': values['dt_s'],
        'jacobian_damping': values['jacobian_damping'],
        'friction.viscous_nm_s_rad': values['friction.viscous_nm_s_rad'],
        'friction.coulomb_nm': values['friction.coulomb_nm'],
        'friction.sign_velocity_rad_s': values['friction.sign_velocity_rad_s']})
    comp = values['compensation_file']
    comp_path = str(share_file(comp)) if comp else ''
    if comp_path:
        TorqueCompensation.load(comp_path)  # validate now, reason reported to the caller
    return ObserverNodeConfig(names, str(share_file(values['model_file'])),
                              values['tool_frame'], observer, comp_path,
                              values['publish_naive'])


class DisturbanceObserverNode(Node):
    """rclpy adapter around :class:`dobhsmic.core.observer.MomentumObserver`."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(NODE_NAME, **kwargs)
        self.params = ParameterTable(self, PARAMS, build_config, self._on_config)
        cfg = self.params.config
        self.dynamics = RobotDynamics.from_urdf(cfg.model_file, tool_frame=cfg.tool_frame,
                                                joint_names=cfg.joint_names)
        self.observer = self._make_observer(cfg)
        self.filter = JointStateFilter(cfg.joint_names, self.get_logger())
        self._last: tuple[int, Any] | None = None  # (stamp_ns, estimate)
        self.pub_wrench = self.create_publisher(WrenchStamped, '~/wrench', SENSOR_QOS)
        self.pub_naive = self.create_publisher(WrenchStamped, '~/naive_wrench', SENSOR_QOS)
        self.pub_joint = self.create_publisher(JointState, '~/joint_disturbance', SENSOR_QOS)
        self.create_subscription(JointState, '/joint_states', self._on_joint_state,
                                 SENSOR_QOS)
        self.create_service(Trigger, '~/reset', self._on_reset)
        self.resends = 0
        # Messages are reused every cycle (publish() serialises synchronously).
        self._wrench_msg = WrenchStamped()
        self._wrench_msg.header.frame_id = cfg.tool_frame
        self._naive_msg = WrenchStamped()
        self._naive_msg.header.frame_id = cfg.tool_frame
        self._joint_msg = JointState()
        self._joint_msg.header.frame_id = cfg.tool_frame
        self._joint_msg.name = list(cfg.joint_names)
        self.get_logger().info(
            f'observing {list(cfg.joint_names)} with model {cfg.model_file}, '
            f'K_I={np.asarray(cfg.observer.gains_per_s).tolist()} 1/s, wrench in {cfg.tool_frame}')

    def _make_observer(self, cfg: ObserverNodeConfig) -> MomentumObserver:
        comp = TorqueCompensation.load(cfg.compensation_file) if cfg.compensation_file else None
        return MomentumObserver(self.dynamics, cfg.observer, comp)

    def _on_config(self, cfg: ObserverNodeConfig, changed: set[str]) -> None:
        self.observer = self._make_observer(cfg)
        self._last = None
        self.get_logger().info(f'parameters {sorted(changed)} changed: observer restarted')

    def _on_reset(self, request: Trigger.Request, response: Trigger.Response,
                  ) -> Trigger.Response:
        self.observer = self._make_observer(self.params.config)
        self._last = None
        response.success = True
        response.message = 'observer restarts at the next joint state (r = 0)'
        return response

    def _on_joint_state(self, msg: JointState) -> None:
        sample, reason = self.filter.classify(msg)
        if sample is None:
            if reason == 'duplicate' and self._last is not None:
                self.resends += 1
                self._publish(self._last[0], self._last[1])
                return
            self.filter.reject(msg, reason)  # counts and logs the drop
            return
        self.process(self.filter.commit(sample))

    def process(self, sample: JointSample) -> Any:
        """Run one observer update on an accepted sample and publish the results."""
        est = self.observer.update(sample.q_rad, sample.dq_rad_s, sample.tau_nm)
        self._last = (sample.stamp_ns, est)
        self._publish(sample.stamp_ns, est)
        return est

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
    """Entry point of the ``disturbance_observer`` executable."""
    return run_node(DisturbanceObserverNode, args)


if __name__ == '__main__':
    sys.exit(main())
