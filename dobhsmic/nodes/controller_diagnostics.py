"""The ``hsmic_controller`` status on ``/diagnostics`` (:mod:`dobhsmic.nodes.diagnostics`).

Level ``ERROR`` while backing off or after an IK failure, ``WARN`` while holding or disabled
or when no joint state arrived in the last period, ``OK`` otherwise; the message is the mode
and its reason. Key/values: mode and reason, reference time, input rates and ages, dropped
joint states per reason, missed samples and gaps, dropped and restarted wrench streams,
cycles held, re-engages, estimate jumps, command-bound activity, the back-off latch.
"""

from __future__ import annotations

from typing import Any

from dobhsmic.nodes.diagnostics import ERROR, OK, WARN, NodeDiagnostics, RateMeter

_COUNTED_FLAGS = ('lead_limited', 'rate_limited', 'ik_failed', 'speed_clamped',
                  'limit_clamped')


class ControllerDiagnostics:
    """Counts what the controller node did and publishes it every second.

    Args:
        node: The :class:`HsmicControllerNode`.
        period_s: Publication period, s.
    """

    def __init__(self, node: Any, period_s: float = 1.0) -> None:
        self.node = node
        self.samples = RateMeter()
        self.commands = RateMeter()
        self.flag_cycles = {f: 0 for f in _COUNTED_FLAGS}
        self.publisher = NodeDiagnostics(node, 'control loop', self.collect, period_s)

    def count(self, out: Any) -> None:
        """Count one cycle's output (its flags)."""
        self.commands.tick()
        for flag in out.flags:
            if flag in self.flag_cycles:
                self.flag_cycles[flag] += 1

    def collect(self) -> tuple[bytes, str, dict[str, Any]]:
        """``(level, message, values)`` of :class:`NodeDiagnostics`."""
        node = self.node
        pipe = node.pipeline
        out = node.last_output
        rate = self.samples.rate()
        values: dict[str, Any] = {
            'mode': out.mode if out is not None else 'starting',
            'reason': out.reason if out is not None else '',
            'reference_time_s': out.tau_s if out is not None else float('nan'),
            'joint_state_rate_hz': rate, 'command_rate_hz': self.commands.rate(),
            'joint_state_age_ms': _age_ms(node, node.last_processed_ns),
            'wrench_age_ms': _age_ms(node, node.wrench_input.stamp_ns),
            'joint_states_accepted': node.filter.accepted,
            'missed_samples': node.filter.timeline.missed,
            'sample_gaps': node.filter.timeline.gaps,
            'stream_resyncs': node.filter.timeline.resyncs,
            'wrenches_dropped': node.wrench_input.rejected,
            'wrench_restarts': node.wrench_input.restarts,
            'cycles_held': node.holds,
            'backoff_latched': bool(pipe is not None and pipe.backoff),
        }
        for reason, n in node.filter.rejected.counts.items():
            values[f'joint_states_dropped_{reason}'] = n
        if pipe is not None:
            values.update({
                'reengages': pipe.clock.reengages, 'estimate_jumps': pipe.monitor.jumps,
                'backoff_retracted_mm': pipe.backoff_retracted_m * 1e3,
                **{f'entries_{m}': n for m, n in pipe.supervisor.entries.items() if n},
            })
        values.update({f'cycles_{f}': n for f, n in self.flag_cycles.items()})
        paths = getattr(node, 'paths', None)
        if paths is not None:
            values.update(paths.describe())
        mode = values['mode']
        if mode in ('backoff', 'ik_failed'):
            level = ERROR
        elif mode in ('hold', 'disabled') or not rate > 0.0:
            level = WARN
        else:
            level = OK
        text = mode + (f" ({values['reason']})" if values['reason'] else '')
        if not rate > 0.0:
            text += '; no joint states in the last period'
        return level, text, values


def _age_ms(node: Any, stamp_ns: int | None) -> float:
    if stamp_ns is None:
        return float('nan')
    return (node.get_clock().now().nanoseconds - stamp_ns) * 1e-6
