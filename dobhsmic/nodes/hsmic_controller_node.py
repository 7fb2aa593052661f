"""The ``hsmic_controller`` node: joint states + wrench -> joint position commands.

A thin adapter around :class:`dobhsmic.core.pipeline.ForceControlPipeline` (reference
trajectory, HSMIC / impedance / proportional controller, IK, joint-limit and joint-speed
clamps, force-limit back-off).

Subscriptions:
    ``/joint_states`` (sensor_msgs/JointState, order by ``joint_names``);
    the wrench topic ``wrench_topic`` (geometry_msgs/WrenchStamped): by default
    ``/disturbance_observer/wrench`` (``wrench_source: observer``, already in tool0) or
    ``/ft_sensor/wrench`` (``wrench_source: sensor``: raw ``ft_sensor`` reading, converted
    to tool0 by :class:`dobhsmic.core.ft_sensor.FtSensorAdapter`, eq. 12).

Publications (layouts: :mod:`dobhsmic.nodes.controller_messages`):
    ``/forward_position_controller/commands`` (std_msgs/Float64MultiArray, the joint
    positions in ``joint_names`` order, rad);
    ``~/state`` (std_msgs/Float64MultiArray, 17 values, labels in ``layout.dim[0].label``:
    force error, sliding variable, compensator state, phase and reason codes, reference time,
    joint-state time);
    ``/diagnostics`` (diagnostic_msgs/DiagnosticArray, 1 Hz): mode, input rates and ages,
    dropped and missed samples, holds, re-engages, latch state.

Paths at run time (:mod:`dobhsmic.nodes.path_input`): ``~/path`` (nav_msgs/Path),
``~/setpoint`` (geometry_msgs/PoseStamped), ``~/stop_path`` (std_srvs/Trigger),
``~/path_state`` (std_msgs/String, the last verdict); settings ``path.*``.

Services: ``~/enable`` (std_srvs/SetBool; disabled = the last command is held, the reference
stops; enabling again resumes from the measured pose), ``~/reset`` (std_srvs/Trigger;
clears the back-off latch and the controller state and re-engages from where the tool is;
the planned path goes on from where it stopped).

Timing: ``input_sync: exact`` (lockstep): the command for joint state ``k`` is computed once
the wrench with the same stamp ``k`` has arrived (never an older one).
``input_sync: latest`` (real time): each joint state is processed with the latest wrench.
In both, when the joint state or the wrench is older than ``max_input_age_s`` in the node
clock (sim time under ``use_sim_time``), the last command is held (never extrapolated).
Holds, resumes, the estimate checks and the command bounds are the pipeline's
(:mod:`dobhsmic.core.pipeline`, settings ``supervision.*``); the joint-state checks (stamp
timing, effort limits) are :class:`dobhsmic.nodes.joint_state_filter.JointStateFilter`'s,
the wrench checks :class:`dobhsmic.nodes.wrench_input.WrenchInput`'s. A wrench stream
interrupted for more than ``supervision.wrench_gap_s`` (a restarted or stalled observer)
lets the loop resume only after ``supervision.wrench_settle_s``.

The planned trajectory: a straight line from the tool0 pose at the first accepted joint state
(nominal FK), along ``trajectory.direction`` (base frame) for ``trajectory.length_m`` at
``trajectory.speed_m_s``, orientation kept; ``t`` = stamp - ``motion_start_s``; until a path
from ``~/path`` or ``~/setpoint`` takes over (blended in; ``trajectory.length_m: 0`` rests at
the start pose until then).

Parameters: ``dobhsmic/nodes/hsmic_controller_parameters.yaml`` (names, types, defaults,
units, constraints; the README's table is generated from it); the pipeline is built by
:func:`dobhsmic.core.builder.build_pipeline` from them.

Managed (``--managed``): a ROS 2 lifecycle node (:mod:`dobhsmic.nodes.lifecycle`); it
commands only while active and holds while inactive (``~/state`` reason ``inactive``).
"""

from __future__ import annotations

from dataclasses import dataclass
import sys
from typing import Any

from geometry_msgs.msg import WrenchStamped
import numpy as np
from numpy.typing import NDArray
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray
from std_srvs.srv import SetBool, Trigger

from dobhsmic.core.builder import (
    ControllerSettings,
    build_dynamics,
    build_pipeline,
    build_trajectory,
)
from dobhsmic.core.config import ControllerConfig
from dobhsmic.core.ft_sensor import FtSensorAdapter
from dobhsmic.core.path_settings import resolve_base_frame
from dobhsmic.core.pipeline import ForceControlPipeline, PipelineOutput
from dobhsmic.core.settings import defaults, parse
from dobhsmic.core.supervisor import Report
from dobhsmic.nodes import realtime
from dobhsmic.nodes.common import (
    OUTPUT_HISTORY,
    JointSample,
    JointStateFilter,
)
from dobhsmic.nodes.controller_diagnostics import ControllerDiagnostics
from dobhsmic.nodes.controller_messages import command_message, state_message, state_values
from dobhsmic.nodes.parameter_table import ParameterTable
from dobhsmic.nodes.parameters import load_schema, settings_values
from dobhsmic.nodes.path_input import PathInput
from dobhsmic.nodes.wrench_input import WrenchInput

Array = NDArray[np.float64]
NODE_NAME = 'hsmic_controller'
SETTINGS_DEFAULTS = defaults(ControllerSettings)
SCHEMA = load_schema(f'{NODE_NAME}_parameters.yaml', SETTINGS_DEFAULTS)
SENSOR_QOS = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
# Real time: the newest sample only, best effort (a lost sample is a missed sample, judged by
# its stamps; a reliable reader would stall ~100 ms for the retransmission of a lost one).
LATEST_QOS = QoSProfile(depth=1, reliability=ReliabilityPolicy.BEST_EFFORT)
LOCKSTEP_QOS = QoSProfile(depth=OUTPUT_HISTORY, reliability=ReliabilityPolicy.RELIABLE,
                          durability=DurabilityPolicy.TRANSIENT_LOCAL)
"""Lockstep: outputs, and inputs from the transient-local bridge and observer, so a sample
published before a link was matched (discovery under load) is still delivered, once."""
WRENCH_TOPICS = {'observer': '/disturbance_observer/wrench', 'sensor': '/ft_sensor/wrench'}
RUNTIME_PARAMS = {'desired_force_n', 'max_input_age_s'}

@dataclass(frozen=True)
class ControllerNodeConfig:
    """Typed configuration of the controller node.

    Attributes:
        values: Every coerced parameter value.
        settings: The core controller settings.
        controller: Their controller configuration (the gain set loaded).
        ft: The F/T conversion with ``wrench_source: sensor``, else None.
    """

    values: dict[str, Any]
    settings: ControllerSettings
    controller: ControllerConfig
    ft: FtSensorAdapter | None


def _build(values: dict[str, Any]) -> ControllerNodeConfig:
    realtime.request_from(values)  # validated now (priority range, CPUs available)
    settings = parse(ControllerSettings, settings_values(values, list(SETTINGS_DEFAULTS)))
    return ControllerNodeConfig(dict(values), settings, settings.controller_config(),
                                settings.ft_adapter())


class HsmicControllerNode(Node):
    """rclpy adapter around :class:`ForceControlPipeline`."""

    def __init__(self, *, managed: bool = False, **kwargs: Any) -> None:
        """Declare the parameters; unless ``managed``, configure and start commanding.

        A managed node (:mod:`dobhsmic.nodes.lifecycle`) waits for its configure and
        activate transitions; while inactive it holds (``~/state`` reason ``inactive``).
        """
        super().__init__(NODE_NAME, **kwargs)
        self.active = not managed
        self.params = ParameterTable(self, SCHEMA, _build, self._on_config, deferred=managed)
        if not managed:
            self.configure()

    def configure(self) -> None:
        """Check the parameters, load the model and create the topics and services."""
        cfg = self.params.check()
        v = cfg.values
        self.dynamics = build_dynamics(cfg.settings, self._description(cfg.settings))
        settings = cfg.settings
        self.filter = JointStateFilter(
            self.dynamics.joint_names, self.get_logger(),
            checks=settings.inputs.check_config(settings.dt_s,
                                                settings.supervision.reengage_after_s),
            effort_limit_nm=self.dynamics.effort_limit_nm)
        self.wrench_input = WrenchInput(settings.inputs.check_config(
            settings.dt_s, settings.supervision.wrench_gap_s), self.get_logger())
        self.pipeline: ForceControlPipeline | None = None
        self.enabled = bool(v['enabled'])
        self.exact = v['input_sync'] == 'exact'
        self.last_command: Array | None = None
        self.last_output: PipelineOutput | None = None
        self.last_processed_ns: int | None = None
        self.pending: JointSample | None = None
        self.holds = 0
        self.commands_sent = 0
        topic = v['wrench_topic'] or WRENCH_TOPICS[v['wrench_source']]
        out_qos = LOCKSTEP_QOS if self.exact else SENSOR_QOS
        self.pub_cmd = self.create_publisher(
            Float64MultiArray, '/forward_position_controller/commands', out_qos)
        self.pub_state = self.create_publisher(Float64MultiArray, '~/state', out_qos)
        # Lockstep: every sample (deep reliable queue), and the ones published before this
        # subscription was matched (transient local). Real time: only the newest sample
        # (depth 1, best effort), so a slow cycle never builds a backlog of old inputs and a
        # lost sample never stalls the stream.
        in_qos = LOCKSTEP_QOS if self.exact else LATEST_QOS
        self.create_subscription(JointState, '/joint_states', self._on_joint_state, in_qos)
        self.create_subscription(WrenchStamped, topic, self._on_wrench, in_qos)
        self.create_service(SetBool, '~/enable', self._on_enable)
        self.create_service(Trigger, '~/reset', self._on_reset)
        self._cmd = command_message(self.dynamics.n)
        self._state = state_message()
        base_frame = resolve_base_frame(settings.path.base_frame, settings.arm)
        self.paths = PathInput(self, settings.path, base_frame, spread=not self.exact,
                               motion_start_ns=int(round(v['motion_start_s'] * 1e9)))
        self.diagnostics = ControllerDiagnostics(self)
        self.get_logger().info(
            f'{cfg.controller.type} with gain set {cfg.controller.gain_set.name!r}, '
            f'desired fz {cfg.controller.desired_force_n} N, wrench from {topic} '
            f'({v["wrench_source"]}), input_sync {v["input_sync"]}')
        realtime.apply_and_log(realtime.request_from(v), self.get_logger())

    def _description(self, settings: ControllerSettings) -> str:
        """URDF text from the parameter or the latched ``/robot_description`` ('' if none)."""
        from dobhsmic.nodes.robot_description import parameter_or_topic_description
        timeout_s = float(self.params.values['robot_description_timeout_s'])
        return parameter_or_topic_description(self, settings.robot_description, timeout_s)[0]

    # ------------------------------------------------------------------ parameters/services

    def _on_config(self, cfg: ControllerNodeConfig, changed: set[str]) -> None:
        path_keys = {k for k in changed if k.startswith('path.')}
        if path_keys:
            self.paths.configure(cfg.settings.path)
            self.get_logger().info(f'parameters {sorted(path_keys)} changed: path checks '
                                   'updated')
            changed = changed - path_keys
            if not changed:
                return
        if changed <= RUNTIME_PARAMS:
            if self.pipeline is not None and 'desired_force_n' in changed:
                self.pipeline.set_desired_wrench(cfg.controller.desired_wrench_tool0)
            values = ', '.join(f'{n} = {cfg.values[n]}' for n in sorted(changed))
            self.get_logger().info(f'parameters changed: {values}')
            return
        # Gains, limits or trajectory: rebuild the pipeline from the current command.
        if self.pipeline is not None:
            q = self.last_command if self.last_command is not None else None
            self.pipeline = (self._build_pipeline(cfg, q) if q is not None else None)
        self.get_logger().info(f'parameters {sorted(changed)} changed: controller rebuilt')

    def _build_pipeline(self, cfg: ControllerNodeConfig, q0: Array) -> ForceControlPipeline:
        line = build_trajectory(cfg.settings.trajectory, self.dynamics.frame_pose(q0))
        return build_pipeline(cfg.settings, self.dynamics, q0, config=cfg.controller,
                              trajectory=self.paths.make_reference(line))

    def _on_enable(self, request: SetBool.Request, response: SetBool.Response,
                   ) -> SetBool.Response:
        self.enabled = bool(request.data)
        response.success = True
        response.message = ('enabled: resuming from the measured pose' if self.enabled
                            else 'disabled: holding the last command, the reference stops')
        self.get_logger().info(response.message)
        return response

    def _on_reset(self, request: Trigger.Request, response: Trigger.Response,
                  ) -> Trigger.Response:
        latched = self.pipeline is not None and self.pipeline.backoff
        if self.pipeline is not None:
            self.pipeline.request_reset()
        response.success = True
        response.message = ('reset: ' + ('back-off latch cleared, ' if latched else '')
                            + 'controller state cleared; re-engaging from the measured pose, '
                            'the path goes on from where it stopped')
        self.get_logger().info(response.message)
        return response

    # ------------------------------------------------------------------ inputs

    def _on_wrench(self, msg: WrenchStamped) -> None:
        # Raw sensor readings are converted in _process with that cycle's q.
        if self.wrench_input.accept(msg) and self.exact:
            self._try_exact()

    def _on_joint_state(self, msg: JointState) -> None:
        if not self.active and self.pipeline is None:
            return  # managed, never active yet: no command to hold (the drive holds)
        sample, reason = self.filter.classify(msg)
        if sample is None:
            self.filter.reject(msg, reason)  # count + throttled error
            return
        self.filter.commit(sample)
        self.diagnostics.samples.tick()
        if self.exact:
            self.pending = sample
            self._try_exact()
        else:
            self._process(sample)

    def _try_exact(self) -> None:
        s = self.pending
        if s is None:
            return
        stamp_ns = self.wrench_input.stamp_ns
        if stamp_ns == s.stamp_ns:
            self.pending = None
            self._process(s)
        elif stamp_ns is not None and self._age_s(stamp_ns, s.stamp_ns) > self._max_age:
            self.pending = None
            self._process(s)  # holds: the wrench is stale

    @property
    def _max_age(self) -> float:
        return float(self.params.config.values['max_input_age_s'])

    def _age_s(self, stamp_ns: int, reference_ns: int | None = None) -> float:
        """Age of ``stamp_ns`` in the node clock (at least ``reference_ns``), s."""
        now = self.get_clock().now().nanoseconds
        if reference_ns is not None:
            now = max(now, reference_ns)
        return (now - stamp_ns) * 1e-9

    def _hold_reason(self, s: JointSample) -> tuple[str, str]:
        """Why this cycle must hold (``''`` if it need not) and the figures."""
        if not self.active:
            return 'inactive', 'lifecycle state inactive'
        if not self.enabled:
            return 'disabled', 'disabled through ~/enable'
        limit = self._max_age
        age = self._age_s(s.stamp_ns)
        if age > limit:
            return 'joint_state_stale', (f'joint state {age * 1e3:.1f} ms old > '
                                         f'max_input_age_s {limit * 1e3:.0f} ms')
        stamp_ns = self.wrench_input.stamp_ns
        if stamp_ns is None:
            return 'no_wrench', 'no wrench received yet'
        w_age = self._age_s(stamp_ns, s.stamp_ns)
        if w_age > limit:
            return 'wrench_stale', (f'wrench {w_age * 1e3:.1f} ms old > max_input_age_s '
                                    f'{limit * 1e3:.0f} ms')
        return '', ''

    # ------------------------------------------------------------------ control

    def _process(self, s: JointSample) -> None:
        cfg = self.params.config
        self.last_processed_ns = s.stamp_ns
        if self.pipeline is None:
            q_start = cfg.settings.q_start
            q0 = (self.last_command if self.last_command is not None
                  else np.array(q_start, dtype=float) if q_start else s.q_rad)
            self.pipeline = self._build_pipeline(cfg, q0)
            if self.last_command is None:
                self.last_command = q0.copy()
        t_s = self.time_since_start(s.stamp_ns)
        self.paths.cycle(self.pipeline, t_s)  # path requests take effect between two steps
        reason, detail = self._hold_reason(s)
        if reason != 'no_wrench' and self.wrench_input.take_restart():
            self.pipeline.source_restarted(t_s)
        latest = self.wrench_input.wrench
        wrench = latest if latest is not None else np.zeros(6)
        if cfg.ft is not None and latest is not None:  # exp. 2: raw F/T -> tool0 (eq. 12)
            rot = self.dynamics.frame_pose(s.q_rad, 'ft_sensor')[:3, :3]
            wrench = cfg.ft.to_tool0(wrench, rot)
        timing = s.timing
        dt = None if timing is None or timing.missed == 0 else timing.dt_s
        out = self.pipeline.step(t_s, s.q_rad, s.dq_rad_s, wrench, hold_reason=reason,
                                 hold_detail=detail, dt_s=dt)
        if out.controller_step is None and out.mode in ('hold', 'disabled'):
            self.holds += 1
        self.diagnostics.count(out)
        self.last_output = out
        self.last_command = out.q_command
        self._publish_command(out.q_command)
        if out.report is not None:
            self._log(out.report)
        self._publish_state(out, t_s)

    def _log(self, report: Report) -> None:
        log = self.get_logger()  # one call site per severity (rclpy requires it)
        if report.severity == 'error':
            log.error(report.text)
        elif report.severity == 'warning':
            log.warning(report.text)
        else:
            log.info(report.text)

    def time_since_start(self, stamp_ns: int) -> float:
        """Seconds since ``motion_start_s``; snapped to ``k * dt_s`` within 1 us of the grid.

        The bridge stamps cycle ``k`` with ``k * dt`` exactly, so the controller sees the same
        ``t = k * dt`` as the in-process runner (start-up phase switches on the same cycle).
        """
        values = self.params.config.values
        elapsed_ns = stamp_ns - int(round(values['motion_start_s'] * 1e9))
        dt_ns = values['dt_s'] * 1e9
        k = round(elapsed_ns / dt_ns)
        if abs(elapsed_ns - k * dt_ns) < 1000.0:
            return float(k * values['dt_s'])
        return elapsed_ns * 1e-9

    def _publish_command(self, q: Array) -> None:
        self._cmd.data = np.asarray(q, dtype=np.float64).tolist()
        self.pub_cmd.publish(self._cmd)
        self.commands_sent += 1

    def _publish_state(self, out: PipelineOutput, t_s: float) -> None:
        """Publish ``~/state`` (built only when someone subscribes: volatile QoS)."""
        if not self.pub_state.get_subscription_count():
            return
        self._state.data = state_values(out, t_s).tolist()
        self.pub_state.publish(self._state)


def main(args: list[str] | None = None) -> int:
    """Entry point of the ``hsmic_controller`` executable (``--managed``: a lifecycle node)."""
    from dobhsmic.nodes import lifecycle
    return lifecycle.main(HsmicControllerNode, NODE_NAME, args)


if __name__ == '__main__':
    sys.exit(main())
