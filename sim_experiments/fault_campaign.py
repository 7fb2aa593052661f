"""Fault campaigns in real-time mode: the cases of issue 10, run, judged and tabulated.

A campaign runs exp3 (planar workpiece, ``sim_tuned``, -40 N by default) through the three
nodes in real-time mode (:class:`sim_experiments.fault_session.FaultSession`), injects each fault
of :data:`FAULTS` once the force loop is steady, and judges every case by the simulator's
EXACT contact force (never by the estimate the controller uses):

- ``max_dev_n``: max ``|Fz - F_d|`` from the fault's start to the end of its window
  (``recover_s`` after the fault ended); ``peak_n``: max ``|Fz|`` there (the force limit);
- ``back_s``: time from the fault's end to the start of the first ``band_window_s`` slice
  whose median ``|Fz - F_d|`` is at most ``band_n`` (None: never in the window);
  ``drift_after_n``: the largest slice median from then to the end of the window (a second
  excursion, e.g. a catch-up jump or lost contact, shows here); ``max_dev_after_n``: the
  largest ``|Fz - F_d|`` from then on (spikes of a few cycles included); ``worst_slice_n``:
  the largest slice median after the fault's end (of the no-fault window: over all of it).
  Slice medians,
  because a real-time loop on a shared machine adds short spikes (a node suspended for a
  few cycles): the median says whether the force is regulated in the band, the spikes are
  reported apart;
- ``moving``: the held joint command moved in the window's last second: its largest joint
  speed, ``cmd_speed_rad_s``, is at least :data:`MOVING_SHARE` of the no-fault window's
  (the path must outlast the campaign: the reference time stops only while holding);
- ``late_fraction``: late cycles / cycles of the bridge from the fault's end to the end of
  the window (its 1 kHz clock; the same span for the next two);
  ``stale_fraction``: cycles stepped without a new command; ``lost_fraction``: wall time
  the simulation lost against the wall clock (the bridge resynchronises after a stall of
  more than 0.1 s and counts it as one late cycle: this is where such stalls show);
- ``phases`` seen on ``~/state`` in the window, those of its last second (``last_phases``)
  and the ``final_phase``; the nodes' log lines of the window; the change of every numeric
  ``/diagnostics`` value over it (``counters``).

``isolated=True`` runs each fault in a fresh bring-up (the figures of one fault cannot depend
on another); otherwise the faults follow each other in one run, each once the previous
window ended.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass, field
import math
import os
from typing import Any, TextIO

import numpy as np

from sim_experiments.fault_session import CONTROLLER, Fault, FaultSession, Injection, Recording

FAULTS: tuple[Fault, ...] = (
    Fault('hold_0.2s', 'hold', 0.2),
    Fault('hold_1s', 'hold', 1.0),
    Fault('hold_5s', 'hold', 5.0),
    Fault('observer_restart', 'restart'),
    Fault('observer_stall_1s', 'stall', 1.0),
    Fault('spoof_-500N_reset', 'spoof_wrench', 1.0, value=-500.0),
    Fault('future_stamp_1s', 'joint_state', arg='future_stamp'),
    Fault('effort_1e4Nm', 'joint_state', arg='huge_effort'),
    Fault('missed_sample', 'joint_state', arg='drop'),
    Fault('controller_stall_0.5s', 'stall', 0.5, target=CONTROLLER),
)
"""The cases of issue 10, in campaign order."""
EDGE_MARGIN_S = 0.2
"""The no-fault window ends this long before the first fault, s (the next window starts
this long after the previous one ends)."""
MOVING_SHARE = 0.4
"""A case's command is moving when its joint speed is this share of the no-fault window's."""
MIN_MOVING_RAD_S = 1e-3
"""Lowest threshold of a moving command (and that of the no-fault window), rad/s."""
PHASE_NAMES = {-1: 'none', 0: 'waiting', 1: 'ramp', 2: 'active', 3: 'backoff', 4: 'hold',
               5: 'disabled', 6: 'ik_failed'}


@dataclass(frozen=True)
class CampaignSettings:
    """What a campaign runs and how it judges (module docstring).

    Attributes:
        desired_force_n: F_d along tool0 Z, N (pressing < 0).
        gain_set: Controller gain set.
        band_n: Half width of the force band, N.
        band_window_s: Slice over which the median deviation is judged (module docstring), s.
        stay_n: Reported beside ``drift_after_n`` (its bound in the tests), N.
        first_fault_s: Simulation time of the first fault (the loop is steady then), s.
        baseline_start_s: Start of the no-fault window (ends at the first fault), s.
        recover_s: Window after a fault's end in which it is judged, s.
        length_m: Planned path length along base X, m.
        speed_m_s: Planned cruise speed, m/s.
        force_limit_n: The controller's force limit, N.
        cpu_hogs: CPU-bound processes beside the nodes.
        rt_priority: Run the three nodes under ``SCHED_FIFO`` at this priority (0: the
            normal scheduler), as a real-time controller would be deployed.
        overrides: Further ``{node: {parameter: value}}``.
    """

    desired_force_n: float = -40.0
    gain_set: str = 'sim_tuned'
    band_n: float = 3.0
    band_window_s: float = 0.25
    stay_n: float = 6.0
    first_fault_s: float = 8.0
    baseline_start_s: float = 6.5
    recover_s: float = 5.0
    length_m: float = 0.2
    speed_m_s: float = 0.0025
    force_limit_n: float = 150.0
    cpu_hogs: int = 0
    rt_priority: int = 0
    overrides: Mapping[str, Mapping[str, Any]] = field(default_factory=dict)

    def node_overrides(self) -> dict[str, dict[str, Any]]:
        """Parameters of the three nodes for this campaign."""
        params: dict[str, dict[str, Any]] = {
            'servo_bridge': {'scenario': 'exp3', 'duration_s': 0.0},
            CONTROLLER: {'gain_set': self.gain_set, 'desired_force_n': self.desired_force_n,
                         'trajectory.length_m': self.length_m,
                         'trajectory.speed_m_s': self.speed_m_s,
                         'safety.force_limit_n': self.force_limit_n},
        }
        for node, values in self.overrides.items():
            params.setdefault(node, {}).update(values)
        return params


@dataclass
class CaseResult:
    """The figures of one case (module docstring)."""

    name: str
    sim_start_s: float
    sim_end_s: float
    window_end_s: float
    max_dev_n: float
    peak_n: float
    back_s: float | None
    moving: bool
    cmd_speed_rad_s: float
    late_fraction: float
    stale_fraction: float
    phases: list[str]
    final_phase: str
    logs: list[str]
    counters: dict[str, float] = field(default_factory=dict)
    last_phases: list[str] = field(default_factory=list)
    lost_fraction: float = math.nan
    max_dev_after_n: float = math.nan
    drift_after_n: float = math.nan
    worst_slice_n: float = math.nan

    def row(self) -> str:
        """A markdown table row (see :func:`markdown_table`)."""
        back = ('never' if self.back_s is None
                else f'{self.back_s:.2f} s (then slices <= {self.drift_after_n:.1f} N, '
                f'spikes {self.max_dev_after_n:.1f} N)')
        return (f'| {self.name} | {self.max_dev_n:.1f} | {self.peak_n:.1f} | {back} | '
                f'{"yes" if self.moving else "NO"} | {100 * self.late_fraction:.1f} % | '
                f'{100 * self.lost_fraction:.1f} % | {100 * self.stale_fraction:.1f} % | '
                f'{",".join(self.phases)} -> {self.final_phase} |')


def _window(t: np.ndarray, t0: float, t1: float) -> np.ndarray:
    return (t >= t0) & (t <= t1)


def slice_medians(t: np.ndarray, dev: np.ndarray, t_from: float, t_to: float,
                  slice_s: float) -> list[tuple[float, float]]:
    """``(start, median of dev)`` of the slices of ``slice_s`` that cut ``[t_from, t_to)``.

    Args:
        t: Sample times, s (sorted).
        dev: ``|Fz - F_d|`` per sample, N.
        t_from: Start of the first slice, s.
        t_to: End of the last one (a last partial slice shorter than half a slice is
            left out), s.
        slice_s: Slice length, s.
    """
    out = []
    for start in np.arange(t_from, t_to - 0.5 * slice_s, slice_s):
        sel = (t >= start) & (t < min(start + slice_s, t_to))
        if sel.any():
            out.append((float(start), float(np.median(dev[sel]))))
    return out


def back_in_band(slices: list[tuple[float, float]], t_from: float,
                 band_n: float) -> tuple[float | None, float]:
    """When the force is back in the band, and the worst slice from then on.

    Args:
        slices: :func:`slice_medians` from the fault's end.
        t_from: The fault's end, s.
        band_n: Band half width, N.

    Returns:
        ``(back_s, drift_after_n)``: the delay from ``t_from`` to the first slice whose
        median is within ``band_n`` (None when none is) and the largest median from that
        slice on (NaN when none).
    """
    for i, (start, median) in enumerate(slices):
        if median <= band_n:
            return start - t_from, max(m for _, m in slices[i:])
    return None, math.nan


def judge(name: str, rec: Recording, data: dict[str, np.ndarray], t0: float, t_end: float,
          settings: CampaignSettings, window_end: float | None = None,
          moving_rad_s: float = MIN_MOVING_RAD_S) -> CaseResult:
    """Figures of the window ``[t0, t_end + recover_s]`` of a recording (module docstring).

    ``data`` is ``rec.arrays()`` (decoded once per recording); the command counts as moving
    when its largest joint speed over the window's last second exceeds ``moving_rad_s``.
    """
    t1 = t_end + settings.recover_s if window_end is None else window_end
    t, fz = data['t'], data['fz']
    sel = _window(t, t0, t1)
    dev = np.abs(fz - settings.desired_force_n)
    probe = data['probe']
    # The timing of the loop after the fault (a stalled controller's own silence is the
    # fault, not the state of the machine).
    psel = probe[_window(probe[:, 1], t_end, t1)] if len(probe) else probe
    cycles = psel[-1, 2] - psel[0, 2] if len(psel) > 1 else 0.0
    wall = psel[-1, 0] - psel[0, 0] if len(psel) > 1 else 0.0
    lost = 1.0 - (psel[-1, 1] - psel[0, 1]) / wall if wall > 0 else math.nan
    late = (psel[-1, 3] - psel[0, 3]) / cycles if cycles > 0 else math.nan
    stale = (psel[-1, 5] - psel[0, 5]) / cycles if cycles > 0 else math.nan
    last = probe[_window(probe[:, 1], t1 - 1.0, t1)] if len(probe) else probe
    speed = 0.0
    if len(last) > 1:
        q, tt = last[:, 7:13], last[:, 1]
        speed = float(np.max(np.abs(q[-1] - q[0])) / max(tt[-1] - tt[0], 1e-9))
    ssel = _window(data['state_t'], t0, t1)
    codes = data['state_phase'][ssel]
    phases = [PHASE_NAMES.get(int(c), str(int(c))) for c in sorted(set(codes.tolist()))]
    final = PHASE_NAMES.get(int(codes[-1]), '?') if codes.size else 'no state'
    tail = data['state_phase'][_window(data['state_t'], t1 - 1.0, t1)]
    last_phases = [PHASE_NAMES.get(int(c), str(int(c))) for c in sorted(set(tail.tolist()))]
    w0, w1 = _wall_of(rec, t0), _wall_of(rec, t1)
    logs = [f'[{node}] {line}' for wall, node, line in rec.logs if w0 <= wall <= w1]
    counters = counter_changes(rec, w0, w1)
    slices = slice_medians(t, dev, t_end, t1, settings.band_window_s)
    back, drift = back_in_band(slices, t_end, settings.band_n)
    asel = _window(t, t_end + back, t1) if back is not None else np.zeros(0, dtype=bool)
    after = float(dev[asel].max()) if asel.any() else math.nan
    return CaseResult(
        name=name, sim_start_s=t0, sim_end_s=t_end, window_end_s=t1,
        max_dev_n=float(dev[sel].max()) if sel.any() else math.nan,
        peak_n=float(np.abs(fz[sel]).max()) if sel.any() else math.nan,
        back_s=back, max_dev_after_n=after, drift_after_n=drift,
        worst_slice_n=max((m for _, m in slices), default=math.nan),
        moving=speed > moving_rad_s, cmd_speed_rad_s=speed, late_fraction=float(late),
        stale_fraction=float(stale), phases=phases, final_phase=final, logs=logs,
        counters=counters, last_phases=last_phases, lost_fraction=max(float(lost), 0.0))


def counter_changes(rec: Recording, w0: float, w1: float) -> dict[str, float]:
    """Change of every numeric ``/diagnostics`` value over ``[w0, w1]`` (wall times).

    Keys are ``'<status name>/<key>'``; the last status received before ``w0`` (or the first
    after it) is the start, the last one up to ``w1`` the end.
    """
    first: dict[str, float] = {}
    last: dict[str, float] = {}
    for wall, name, _, _, values in list(rec.diagnostics):
        if wall > w1:
            break
        for key, text in values.items():
            try:
                value = float(text)
            except ValueError:
                continue
            full = f'{name}/{key}'
            if wall <= w0 or full not in first:
                first[full] = value
            last[full] = value
    return {k: last[k] - first[k] for k in last if k in first}


def _wall_of(rec: Recording, t_sim: float) -> float:
    probes = list(rec.probes)
    w = np.array([p[0] for p in probes])
    t = np.array([p[1] for p in probes])
    return float(np.interp(t_sim, t, w)) if len(t) else math.nan


@dataclass
class CampaignResult:
    """Figures of a campaign: the no-fault window and one row per fault."""

    settings: CampaignSettings
    baseline: list[CaseResult]
    cases: list[CaseResult]
    exit_codes: list[dict[str, int | None]]
    recordings: list[Recording] = field(default_factory=list, repr=False)
    load_average: list[float] = field(default_factory=list)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dictionary."""
        settings = asdict(self.settings)
        settings['overrides'] = {k: dict(v) for k, v in self.settings.overrides.items()}
        return {'settings': settings, 'load_average': self.load_average,
                'baseline': [asdict(c) for c in self.baseline],
                'cases': [asdict(c) for c in self.cases], 'exit_codes': self.exit_codes}


def markdown_table(result: CampaignResult) -> str:
    """The campaign as a markdown table (one row per no-fault window and fault)."""
    s = result.settings
    sched = f'SCHED_FIFO {s.rt_priority}' if s.rt_priority else 'normal scheduling'
    load = ', '.join(f'{v:.1f}' for v in result.load_average)
    lines = [f'F_d {s.desired_force_n} N, gain set {s.gain_set}, band +-{s.band_n} N, '
             f'{s.cpu_hogs} CPU hogs, {sched}, load average {load} (start, end)',
             '', '| case | max \\|Fz - F_d\\| N | max \\|Fz\\| N | back in band | commands '
             'moving | late cycles | wall time lost | cycles w/o new command | state |',
             '|---|---|---|---|---|---|---|---|---|']
    lines += [c.row() for c in result.baseline + result.cases]
    return '\n'.join(lines) + '\n'


def run_campaign(settings: CampaignSettings, faults: Sequence[Fault] = FAULTS, *,
                 isolated: bool = False, output: TextIO | None = None) -> CampaignResult:
    """Run ``faults`` (module docstring) and return the figures."""
    sessions = [[f] for f in faults] if isolated else [list(faults)]
    baseline, cases, codes, recordings = [], [], [], []
    load = [os.getloadavg()[0]]
    for group in sessions:
        session = FaultSession(settings.node_overrides(), cpu_hogs=settings.cpu_hogs,
                               rt_priority=settings.rt_priority, output=output)
        injections: list[Injection] = []
        try:
            session.start()
            t_next = settings.first_fault_s
            for fault in group:
                session.wait_until(t_next)
                inj = session.finish(session.inject(fault))
                session.wait_until(inj.sim_end + settings.recover_s)
                injections.append(inj)
                t_next = inj.sim_end + settings.recover_s + EDGE_MARGIN_S
        finally:
            codes.append(session.stop())
        rec = session.recording
        recordings.append(rec)
        data = rec.arrays()
        # The no-fault window ends EDGE_MARGIN_S before the first fault: the controller
        # reports the sample it processed (its stamp), which lags the bridge's clock.
        first = (injections[0].sim_start if injections else session.sim_now) - EDGE_MARGIN_S
        base = judge(f'no fault ({group[0].name} run)' if isolated else 'no fault',
                     rec, data, settings.baseline_start_s, settings.baseline_start_s,
                     settings, window_end=first)
        baseline.append(base)
        # Moving = a good part of the cruise speed of the same run (the force loop's own
        # corrections move a stopped command too, by a few mrad/s).
        moving = max(MOVING_SHARE * base.cmd_speed_rad_s, MIN_MOVING_RAD_S)
        cases += [judge(i.fault.name, rec, data, i.sim_start, i.sim_end, settings,
                        moving_rad_s=moving) for i in injections]
    load.append(os.getloadavg()[0])
    return CampaignResult(settings, baseline, cases, codes, recordings, load)
