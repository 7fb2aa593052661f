"""The controller's mode, its transitions and its steady conditions, reported honestly.

Every cycle the pipeline tells :class:`Supervisor` the mode it ran in and why (a
:class:`Mode` and a reason of :data:`REASONS`). The supervisor returns what to report:

- a **transition** (the mode or the reason changed), reported once, with the reason and the
  figures the pipeline gave (how old the inputs were, the estimate that tripped the limit,
  the IK status, how long a hold lasted and how the loop resumed). A transition into a
  mode and reason already entered less than ``throttle_s`` ago (a loop flapping between
  short holds and running, as a late loop does) is counted instead, and the counts are
  reported once per ``throttle_s`` (``repeated in the last 1.0 s: hold (wrench_stale) x37``);
- while a non-running mode persists (holding, backing off, IK failed, disabled), a
  **reminder** every ``throttle_s`` with its duration.

It also counts entries into each mode and the time spent in each, for diagnostics. The
phase codes of ``~/state`` are :data:`PHASE_CODES`; the reason codes :data:`REASON_CODES`.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import StrEnum

from dobhsmic.core.errors import as_float


class Mode(StrEnum):
    """What the controller is doing."""

    NONE = 'none'            # no force controller (controller_type none): follows the plan
    WAITING = 'waiting'      # start-up: before the controller engages
    RAMP = 'ramp'            # start-up or re-engage ramp
    ACTIVE = 'active'
    BACKOFF = 'backoff'      # force limit latched: retracting, then holding
    HOLD = 'hold'            # last command held (reason says why)
    DISABLED = 'disabled'    # ~/enable false or lifecycle inactive: last command held
    IK_FAILED = 'ik_failed'  # IK did not converge: last command held


PHASE_CODES: dict[str, int] = {'none': -1, 'waiting': 0, 'ramp': 1, 'active': 2,
                               'backoff': 3, 'hold': 4, 'disabled': 5, 'ik_failed': 6}
"""``~/state`` phase codes (the first six are those of the earlier releases)."""

REASONS: tuple[str, ...] = (
    '', 'disabled', 'joint_state_stale', 'wrench_stale', 'no_wrench', 'wrench_restart',
    'estimate_jump', 'sample_gap', 'nonfinite_input', 'force_limit', 'ik_failed',
    'reengage', 'continue', 'reset', 'startup', 'inactive')
REASON_CODES: dict[str, int] = {name: i for i, name in enumerate(REASONS)}
"""``~/state`` reason codes (index in :data:`REASONS`)."""

STATE_LABELS: tuple[str, ...] = (
    'force_error_n', 's_0', 's_1', 's_2', 's_3', 's_4', 's_5', 'z_0', 'z_1', 'z_2', 'z_3',
    'z_4', 'z_5', 'phase', 'reason', 'tau_s', 't_s')
"""Layout of the controller's ``~/state`` vector (the node and the experiment bags)."""

RUNNING = frozenset({Mode.NONE, Mode.WAITING, Mode.RAMP, Mode.ACTIVE})
_SEVERITY = {Mode.BACKOFF: 'error', Mode.HOLD: 'warning', Mode.IK_FAILED: 'error'}


@dataclass(frozen=True)
class Report:
    """One thing to log.

    Attributes:
        t_s: Sample time, s.
        mode: The mode now.
        reason: Its reason.
        text: The log line.
        severity: ``'info'``, ``'warning'`` or ``'error'``.
        transition: True for a transition, False for a reminder of a steady condition.
    """

    t_s: float
    mode: Mode
    reason: str
    text: str
    severity: str
    transition: bool


class Supervisor:
    """Tracks the mode and produces :class:`Report` s (module docstring).

    Args:
        throttle_s: Period of the reminders of a steady non-running mode (> 0), s.
    """

    def __init__(self, throttle_s: float = 1.0) -> None:
        self.throttle_s = as_float('throttle_s', throttle_s, positive=True)
        self.mode: Mode | None = None
        self.reason = ''
        self.reason_before = ''
        self.since_s = 0.0
        self._last_t = 0.0
        self._reminded_s = 0.0
        self.entries: dict[str, int] = {m.value: 0 for m in Mode}
        self.time_in_s: dict[str, float] = {m.value: 0.0 for m in Mode}
        self._entered: dict[tuple[str, str], float] = {}
        self._repeats: dict[tuple[str, str], int] = {}
        self._summary_s: float | None = None

    @property
    def phase_code(self) -> int:
        """The ``~/state`` phase code of the current mode (-1 before the first update)."""
        return PHASE_CODES[self.mode.value] if self.mode is not None else -1

    @property
    def reason_code(self) -> int:
        """The ``~/state`` reason code of the current reason."""
        return REASON_CODES.get(self.reason, 0)

    def update(self, t_s: float, mode: Mode, reason: str = '',
               detail: str = '') -> Report | None:
        """Record the mode of the cycle at ``t_s``; return what to log, if anything.

        Args:
            t_s: Sample time, s.
            mode: The mode the cycle ran in.
            reason: Why (one of :data:`REASONS`).
            detail: Figures for the log line of a transition or reminder.
        """
        previous = self.mode
        if mode is previous and reason == self.reason and mode in RUNNING and \
                not self._repeats:  # the common case: running on, nothing to report
            self.time_in_s[mode.value] += t_s - self._last_t
            self._last_t = t_s
            return None
        if previous is not None:
            self.time_in_s[previous.value] += max(t_s - self._last_t, 0.0)
        self._last_t = t_s
        if self._summary_s is None:
            self._summary_s = t_s
        if mode != previous or reason != self.reason:
            self.reason_before = self.reason
            self.mode, self.reason = mode, reason
            self.since_s = self._reminded_s = t_s
            self.entries[mode.value] += 1
            was = previous.value if previous is not None else 'start'
            key = (_label_str(was, self.reason_before), _label(mode, reason))
            entered = self._entered.get(key)
            self._entered[key] = t_s
            if entered is not None and t_s - entered < self.throttle_s:
                self._repeats[key] = self._repeats.get(key, 0) + 1
                return self._summary(t_s)
            text = f'{key[0]} -> {key[1]}' + (f': {detail}' if detail else '')
            return Report(t_s, mode, reason, f'{text} [t = {t_s:.3f} s]',
                          _SEVERITY.get(mode, 'info'), True)
        if mode in RUNNING or t_s - self._reminded_s < self.throttle_s:
            return self._summary(t_s)
        self._reminded_s = t_s
        text = f'still {_label(mode, reason)} for {t_s - self.since_s:.1f} s'
        return Report(t_s, mode, reason, text + (f': {detail}' if detail else '') +
                      f' [t = {t_s:.3f} s]', _SEVERITY.get(mode, 'info'), False)

    def _summary(self, t_s: float) -> Report | None:
        start = t_s if self._summary_s is None else self._summary_s
        if not self._repeats or t_s - start < self.throttle_s:
            return None
        self._summary_s = t_s
        counts = ', '.join(f'{a} -> {b} x{n}' for (a, b), n in sorted(
            self._repeats.items(), key=lambda item: -item[1]))
        severity = 'warning' if any(_is_hold(b) for _, b in self._repeats) else 'info'
        self._repeats = {}
        return Report(t_s, self.mode or Mode.HOLD, self.reason,
                      f'repeated in the last {t_s - start:.1f} s: {counts} '
                      f'[t = {t_s:.3f} s]', severity, False)


def _is_hold(label: str) -> bool:
    return label.split(' ', 1)[0] not in {m.value for m in RUNNING}


def _label(mode: Mode, reason: str) -> str:
    return _label_str(mode.value, reason)


def _label_str(mode: str, reason: str) -> str:
    return f'{mode} ({reason})' if reason else mode
