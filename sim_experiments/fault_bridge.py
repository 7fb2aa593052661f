"""The servo bridge with injectable driver faults and a compact probe, for fault campaigns.

:class:`FaultInjectingBridge` is the ``servo_bridge`` node (same name, parameters, topics and
timing) plus two things a fault-injection run needs and a real driver never has:

- ``~/inject/joint_state_fault`` (std_msgs/String): the next ``/joint_states`` sample (and
  :data:`FAULT_REPEATS` - 1 more, :data:`FAULT_SPACING` cycles apart) is published faulty,
  as a broken driver would publish it: ``future_stamp`` (stamped
  :data:`FUTURE_STAMP_S` ahead of the simulation time; the real sample is not published),
  ``huge_effort`` (``effort[1]`` replaced by :data:`HUGE_EFFORT_NM`), ``drop`` (not published
  at all: a missed sample). Anything else is rejected with a log line.
- ``~/inject/wrench_fz`` (std_msgs/Float64): for the next :data:`SPOOF_CYCLES` cycles a
  ``WrenchStamped`` with that fz, stamped :data:`SPOOF_STAMP_LEAD_NS` after the cycle's
  stamp, is published on ``/disturbance_observer/wrench``, as a rogue second publisher on
  the estimate's topic would. The lead makes the spoof win whatever the arrival order: the
  real estimate of the same cycle is then older than the last accepted stamp (the controller
  drops it, with its log line); stamped like the real estimate, the spoof would be taken only
  when it happened to arrive last.
- ``~/probe`` (std_msgs/Float64MultiArray, every :data:`PROBE_DIVISOR` cycles): the bridge's
  view of the run, so an observer of the experiment needs no 1 kHz subscription of its own
  (which would load the machine it measures): :data:`PROBE_LABELS` (sim time, the bridge's
  ``time.monotonic()``, cycles, late cycles, commands received, cycles stepped without a
  new command, injected faults, the held joint command) followed by ``(t_s, contact fz)``
  pairs of every cycle since the previous probe: the simulator's EXACT contact force along
  tool0 Z, the quantity ``~/contact_wrench`` carries.

Run as ``python -m sim_experiments.fault_bridge --ros-args ...`` (the campaign's bring-up does).
"""

from __future__ import annotations

import sys
import time
from typing import Any

from geometry_msgs.msg import WrenchStamped
from std_msgs.msg import Float64, Float64MultiArray, MultiArrayDimension, String

from dobhsmic.nodes.common import ns_to_stamp, seconds_to_ns
from sim_bridge.servo_bridge_node import NODE_NAME, ServoBridgeNode

FUTURE_STAMP_S = 1.0
"""``future_stamp``: how far ahead of the simulation time the faulty sample is stamped, s."""
HUGE_EFFORT_NM = 1e4
"""``huge_effort``: the effort written into joint 2 of the faulty sample, N m."""
JOINT_STATE_FAULTS = ('future_stamp', 'huge_effort', 'drop')
SPOOF_CYCLES = 100
"""``~/inject/wrench_fz``: the spoofed wrench is published this many cycles."""
SPOOF_STAMP_LEAD_NS = 1000
"""The spoofed wrench is stamped this long after the cycle's stamp (1 us), ns."""
FAULT_REPEATS = 5
"""A faulty joint-state sample is published this often, :data:`FAULT_SPACING` cycles apart (a
late node reading only the newest sample could otherwise miss a single one)."""
FAULT_SPACING = 20
PROBE_DIVISOR = 10
PROBE_DEPTH = 6000
"""History depth of ``~/probe`` (reliable): 60 s of probes. A reliable writer whose history
is full of samples a slow reader has not acknowledged blocks (Fast DDS: up to 100 ms); the
recorder runs at normal priority on a loaded machine and must not stall the bridge."""
PROBE_LABELS = ('t_s', 'wall_s', 'cycle', 'late_cycles', 'commands_received',
                'stale_command_cycles', 'injected_faults', 'q_cmd_0', 'q_cmd_1', 'q_cmd_2',
                'q_cmd_3', 'q_cmd_4', 'q_cmd_5')
"""Leading values of ``~/probe``; ``(t_s, fz_n)`` pairs follow."""


class FaultInjectingBridge(ServoBridgeNode):
    """``servo_bridge`` with driver-fault injection and the ``~/probe`` topic."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(**kwargs)
        self.pending_fault: str | None = None
        self._repeats_left = 0
        self._next_fault_cycle = 0
        self.injected = 0
        self.stale_command_cycles = 0
        self._commands_at_last_step = 0
        self._contact: list[float] = []
        self.pub_probe = self.create_publisher(Float64MultiArray, '~/probe', PROBE_DEPTH)
        self.create_subscription(String, '~/inject/joint_state_fault', self._on_fault, 10)
        self.create_subscription(Float64, '~/inject/wrench_fz', self._on_spoof, 10)
        self.pub_spoof = self.create_publisher(WrenchStamped, '/disturbance_observer/wrench', 100)
        self._spoof_left = 0
        self._spoof = WrenchStamped()
        self._spoof.header.frame_id = 'tool0'
        self._probe = Float64MultiArray()
        self._probe.layout.dim = [MultiArrayDimension(label=','.join(PROBE_LABELS),
                                                      size=len(PROBE_LABELS), stride=2)]

    def _on_fault(self, msg: String) -> None:
        if msg.data not in JOINT_STATE_FAULTS:
            self.get_logger().error(f'inject: expected one of {list(JOINT_STATE_FAULTS)}, got '
                                    f'{msg.data!r}')
            return
        self.pending_fault = msg.data
        self._repeats_left = FAULT_REPEATS
        self._next_fault_cycle = self.cycle
        self.get_logger().warning(f'inject: the next {FAULT_REPEATS} /joint_states samples, '
                                  f'{FAULT_SPACING} cycles apart, are {msg.data}')

    def _on_spoof(self, msg: Float64) -> None:
        self._spoof.wrench.force.z = float(msg.data)
        self._spoof_left = SPOOF_CYCLES
        self.injected += 1
        self.get_logger().warning(f'inject: fz {msg.data} N on /disturbance_observer/wrench '
                                  f'for {SPOOF_CYCLES} cycles')

    def step_once(self) -> None:
        """Count a cycle stepped without a new command, then step."""
        if self.commands_received == self._commands_at_last_step:
            self.stale_command_cycles += 1
        self._commands_at_last_step = self.commands_received
        super().step_once()

    def publish_signals(self) -> None:
        """Publish the signals (with the pending fault, if any) and, every N cycles, the probe."""
        fault = self.pending_fault
        if fault is None or self.cycle < self._next_fault_cycle:
            super().publish_signals()
        else:
            self._repeats_left -= 1
            self._next_fault_cycle = self.cycle + FAULT_SPACING
            if self._repeats_left <= 0:
                self.pending_fault = None
            self._publish_faulty(fault)
        sig = self.signals
        if self._spoof_left > 0:
            self._spoof_left -= 1
            ns_to_stamp(seconds_to_ns(sig.t_s) + SPOOF_STAMP_LEAD_NS, self._spoof.header.stamp)
            self.pub_spoof.publish(self._spoof)
        self._contact += (float(sig.t_s), float(sig.contact_wrench_tool0[2]))
        if self.cycle % PROBE_DIVISOR == 0:
            self._publish_probe()

    def _publish_faulty(self, fault: str) -> None:
        self.injected += 1
        pub = self.pub_js
        faulty: Any
        if fault == 'drop':
            faulty = _NullPublisher()
        elif fault == 'future_stamp':
            faulty = _StampShifter(pub, int(FUTURE_STAMP_S * 1e9))
        else:
            faulty = _EffortSpoofer(pub, 1, HUGE_EFFORT_NM)
        self.pub_js = faulty  # duck-typed stand-in for this one sample
        try:
            super().publish_signals()
        finally:
            self.pub_js = pub

    def _publish_probe(self) -> None:
        head = [float(self.signals.t_s), time.monotonic(), float(self.cycle),
                float(self.late_cycles),
                float(self.commands_received), float(self.stale_command_cycles),
                float(self.injected), *(float(v) for v in self.command)]
        self._probe.data = head + self._contact
        self._contact = []
        self.pub_probe.publish(self._probe)


class _NullPublisher:
    """Stands in for the joint-state publisher for one sample: publishes nothing."""

    def publish(self, msg: Any) -> None:
        """Drop ``msg``."""

    def get_subscription_count(self) -> int:
        """No subscribers (never asked for the joint states)."""
        return 0


class _StampShifter:
    """Publishes one joint state with its stamp shifted by ``shift_ns``."""

    def __init__(self, pub: Any, shift_ns: int) -> None:
        self.pub, self.shift_ns = pub, shift_ns

    def publish(self, msg: Any) -> None:
        """Publish ``msg`` with the shifted stamp (the message is restored afterwards)."""
        stamp = msg.header.stamp
        sec, nsec = stamp.sec, stamp.nanosec
        t_ns = sec * 1_000_000_000 + nsec + self.shift_ns
        stamp.sec, stamp.nanosec = divmod(t_ns, 1_000_000_000)
        try:
            self.pub.publish(msg)
        finally:
            stamp.sec, stamp.nanosec = sec, nsec

    def get_subscription_count(self) -> int:
        """The wrapped publisher's count."""
        return int(self.pub.get_subscription_count())


class _EffortSpoofer:
    """Publishes one joint state with ``effort[index] = value_nm``."""

    def __init__(self, pub: Any, index: int, value_nm: float) -> None:
        self.pub, self.index, self.value_nm = pub, index, value_nm

    def publish(self, msg: Any) -> None:
        """Publish ``msg`` with the spoofed effort."""
        effort = list(msg.effort)
        effort[self.index] = self.value_nm
        msg.effort = effort
        self.pub.publish(msg)

    def get_subscription_count(self) -> int:
        """The wrapped publisher's count."""
        return int(self.pub.get_subscription_count())


def main(args: list[str] | None = None) -> int:
    """Run :class:`FaultInjectingBridge` like the ``servo_bridge`` executable."""
    from dobhsmic.nodes.process import run_node

    return run_node(FaultInjectingBridge, args, logger_name=NODE_NAME, flush_timeout_s=5.0)


if __name__ == '__main__':
    sys.exit(main())
