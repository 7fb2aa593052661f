"""A driver's view of its controller in real time: a dead or late controller is noticed.

A real-time driver steps every cycle whether a new command came or not (it holds the last
one). :class:`CommandWatchdog` counts the cycles stepped without a new command and reports:

- once, when ``max_missing_cycles`` consecutive cycles passed without a command (the
  controller is late or dead): a warning with how long it has been;
- while it lasts, a reminder every ``throttle_s``;
- once, when commands come again: how long the gap was.

Counters (for the summary line and the diagnostics): cycles without a new command, gaps
reported, the longest gap.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any


@dataclass
class WatchdogEvent:
    """Something to log.

    Attributes:
        severity: ``'warning'`` or ``'info'``.
        text: The log line.
    """

    severity: str
    text: str


class CommandWatchdog:
    """Counts cycles without a new command (module docstring).

    Args:
        max_missing_cycles: Consecutive cycles without a command that count as a gap (>= 1).
        dt_s: Cycle period, s.
        throttle_s: Reminder period while a gap lasts, s.
    """

    def __init__(self, max_missing_cycles: int, dt_s: float, throttle_s: float = 1.0) -> None:
        if max_missing_cycles < 1:
            raise ValueError(f'max_missing_cycles: expected >= 1, got {max_missing_cycles}')
        self.max_missing_cycles = int(max_missing_cycles)
        self.dt_s = float(dt_s)
        self.throttle_cycles = max(1, int(round(throttle_s / dt_s)))
        self.missing_run = 0
        self.cycles_without_command = 0
        self.gaps = 0
        self.longest_gap_cycles = 0
        self._reminded_at = 0

    @property
    def in_gap(self) -> bool:
        """True while a reported gap lasts."""
        return self.missing_run >= self.max_missing_cycles

    def step(self, fresh: bool) -> WatchdogEvent | None:
        """Record one stepped cycle (``fresh``: a new command arrived since the last one)."""
        if fresh:
            ended = self.in_gap
            run, self.missing_run = self.missing_run, 0
            if ended:
                return WatchdogEvent('info', f'commands again after {run} cycles '
                                     f'({run * self.dt_s * 1e3:.0f} ms) without one')
            return None
        self.missing_run += 1
        self.cycles_without_command += 1
        self.longest_gap_cycles = max(self.longest_gap_cycles, self.missing_run)
        if self.missing_run == self.max_missing_cycles:
            self.gaps += 1
            self._reminded_at = self.missing_run
            return WatchdogEvent('warning', f'no command for {self.missing_run} cycles '
                                 f'({self.missing_run * self.dt_s * 1e3:.0f} ms): the '
                                 f'controller is late or dead; holding the last command '
                                 f'({self.gaps} such gaps so far)')
        if self.in_gap and self.missing_run - self._reminded_at >= self.throttle_cycles:
            self._reminded_at = self.missing_run
            return WatchdogEvent('warning', f'still no command after '
                                 f'{self.missing_run * self.dt_s:.1f} s; holding the last '
                                 'command')
        return None

    def summary(self) -> str:
        """One phrase for the bridge's final log line."""
        return (f'{self.cycles_without_command} cycles without a new command, {self.gaps} '
                f'gaps of >= {self.max_missing_cycles} cycles (longest '
                f'{self.longest_gap_cycles * self.dt_s * 1e3:.0f} ms)')


def bridge_status(bridge: Any) -> tuple[bytes, str, dict[str, Any]]:
    """``/diagnostics`` content of the servo bridge (:class:`NodeDiagnostics` callback).

    ``WARN`` while the controller is late or dead (a gap lasts) or when more than 10 % of
    the cycles since the start were late; ``OK`` otherwise.
    """
    from dobhsmic.nodes.diagnostics import OK, WARN

    dog = bridge.watchdog
    cycles = max(bridge.cycle, 1)
    values: dict[str, Any] = {
        'mode': bridge.mode, 'sim_time_s': float(bridge.signals.t_s), 'cycles': bridge.cycle,
        'late_cycles': bridge.late_cycles, 'late_fraction': bridge.late_cycles / cycles,
        'commands_received': bridge.commands_received,
        'commands_rejected': bridge.commands_rejected,
        'cycles_without_new_command': dog.cycles_without_command,
        'command_gaps': dog.gaps, 'longest_command_gap_ms': dog.longest_gap_cycles * dog.dt_s
        * 1e3, 'lockstep_timeouts': bridge.timeouts, 'clamped_cycles': bridge.clamped_cycles,
        'finished': bridge.finished}
    if dog.in_gap:
        return WARN, (f'no command for {dog.missing_run * dog.dt_s * 1e3:.0f} ms: controller '
                      'late or dead'), values
    if bridge.late_cycles > 0.1 * cycles:
        return WARN, f'{100 * bridge.late_cycles / cycles:.0f} % late cycles', values
    return OK, f'{bridge.mode}, {bridge.cycle} cycles', values
