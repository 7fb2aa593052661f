"""Fault injection in REAL-TIME mode (issue 10): never past the force limit, never silent.

One campaign (:mod:`sim_experiments.fault_campaign`) runs the three nodes wall-clock paced,
as a robot driver would, on exp3 at -40 N (``sim_tuned``, a short start-up), and injects,
one after the other once the force loop is steady: ``~/enable`` off for 0.2, 1 and 5 s,
SIGKILL and restart of the observer, SIGSTOP/SIGCONT of the observer (1 s) and of the
controller (0.5 s), a spoofed -500 N estimate then ``~/reset``, and faulty joint-state
samples (stamped 1 s in the future, an effort of 1e4 N m, missed samples). Each case is
judged by the simulator's EXACT contact force and the controller's ``~/state``, the nodes'
logs and ``/diagnostics``:

- always (whatever the load): the contact force never exceeds the force limit; the state
  and the logs tell the fault (with its reason); a node logs a dropped joint state exactly
  when its drop counter says it dropped one; the path moves again, or the state truthfully
  says it holds; no back-off latch is left after the reset;
- when the loop ran on time after the fault (late cycles <= 5 %, wall time lost by
  the simulation <= 5 %, cycles without a new command <= 20 %): back in the band within
  :data:`BACK_WITHIN_S` of the fault's end (the median of ``|Fz - F_d|`` over a 0.25 s
  slice within +-3 N, see :func:`sim_experiments.fault_campaign.back_in_band`) and no slice
  median beyond :data:`STAY_N` from then to the end of the window (no second excursion: a
  catch-up jump or lost contact); every node saw the faulty joint states.
  Otherwise those checks are skipped with the measured figures: on time or not is a fact
  of the machine (2 cores shared with other work), measured in the same run, never a
  wall-clock deadline of the test; the result must be safe and truthful either way.

The nodes run under ``SCHED_FIFO`` (priority :data:`DEFAULT_RT_PRIORITY`), as a real-time
controller is deployed, where the machine allows it (root); ``DOBHSMIC_RT_PRIORITY=0``
runs them under the normal scheduler. Bounded: the campaign takes 80-90 s of wall time;
every wait in it gives up when the bridge stops advancing. The full table with and without
CPU load: ``scripts/fault_campaign.py`` (docs/REALTIME.md).
"""

from __future__ import annotations

import os

import pytest

from sim_experiments.fault_campaign import (
    FAULTS,
    PHASE_NAMES,
    CampaignResult,
    CampaignSettings,
    CaseResult,
    markdown_table,
    run_campaign,
)
from sim_experiments.fault_session import fifo_available

pytest.importorskip('rclpy')
from sim_experiments.fault_bridge import FAULT_REPEATS  # noqa: E402 - needs rclpy

pytestmark = [pytest.mark.ros, pytest.mark.realtime, pytest.mark.fault]

FORCE_LIMIT_N = 150.0
BAND_N = 3.0
RECOVER_S = 3.5
"""Each case is judged up to this long after its fault ended, s."""
BACK_WITHIN_S = 2.5
"""Back in the band at most this long after the fault's end, s: the longest resume path is a
restarted observer (1 s settling of the wrench source, a 0.5 s re-engage ramp) plus the
force loop's own settling."""
STAY_N = 10.0
"""Once back, no 0.25 s slice median of ``|Fz - F_d|`` beyond this, N. It tells a second
excursion (the old failure modes: lost contact, 40 N off, or a catch-up overshoot, 30 N and
more) from the real-time loop's own wander, which reaches 5-6 N here without any fault
(up to 15-18 % of its cycles without a new command on this 2-core machine) and as much
after a re-engage (docs/REALTIME.md has the measured figures)."""
HEALTHY_LATE = 0.05
HEALTHY_LOST = 0.05
HEALTHY_STALE = 0.20
DEFAULT_RT_PRIORITY = 50
JOINT_STATE_NODES = ('disturbance_observer', 'hsmic_controller')
DIAG_NAME = {'disturbance_observer': 'disturbance_observer: momentum observer',
             'hsmic_controller': 'hsmic_controller: control loop'}
RUNNING = {'waiting', 'ramp', 'active'}
CASES = [f.name for f in FAULTS]


@pytest.fixture(scope='module')
def campaign() -> CampaignResult:
    settings = CampaignSettings(
        first_fault_s=5.0, baseline_start_s=3.0, recover_s=RECOVER_S,
        band_n=BAND_N, stay_n=STAY_N, force_limit_n=FORCE_LIMIT_N,
        rt_priority=_rt_priority(),
        overrides={'hsmic_controller': {'startup.engage_delay_s': 0.5,
                                        'startup.ramp_s': 1.0}})
    result = run_campaign(settings)
    print('\n' + markdown_table(result))
    return result


def _rt_priority() -> int:
    asked = int(os.environ.get('DOBHSMIC_RT_PRIORITY', str(DEFAULT_RT_PRIORITY)))
    return asked if fifo_available(asked) else 0


def _case(campaign: CampaignResult, name: str) -> CaseResult:
    return next(c for c in campaign.cases if c.name == name)


def _healthy(case: CaseResult) -> bool:
    return (case.late_fraction <= HEALTHY_LATE and case.lost_fraction <= HEALTHY_LOST
            and case.stale_fraction <= HEALTHY_STALE)


def _timing(case: CaseResult) -> str:
    return (f'{100 * case.late_fraction:.1f} % late cycles, {100 * case.lost_fraction:.1f} % '
            f'wall time lost, {100 * case.stale_fraction:.1f} % without a new command')


def _log(case: CaseResult, node: str, text: str) -> bool:
    return any(line.startswith(f'[{node}]') and text in line for line in case.logs)


def test_every_node_exits_cleanly(campaign: CampaignResult) -> None:
    assert len(campaign.cases) == len(FAULTS)
    for codes in campaign.exit_codes:
        # The observer killed on purpose was restarted; every process stops with code 0.
        assert set(codes.values()) == {0}, codes


@pytest.mark.parametrize('name', CASES)
def test_never_past_the_force_limit(campaign: CampaignResult, name: str) -> None:
    case = _case(campaign, name)
    assert case.peak_n <= FORCE_LIMIT_N, (case.peak_n, case.logs[-10:])


def test_no_fault_window_is_safe_and_in_band_when_on_time(campaign: CampaignResult) -> None:
    base = campaign.baseline[0]
    assert base.peak_n <= FORCE_LIMIT_N
    assert base.final_phase in RUNNING
    if not _healthy(base):
        pytest.skip(f'loop late ({_timing(base)}): max |Fz - F_d| {base.max_dev_n:.1f} N')
    # Without a fault: every 0.25 s slice median within STAY_N.
    assert base.worst_slice_n <= STAY_N, (base.worst_slice_n, base.max_dev_n)


EXPECTED_TELLS = {
    # case: [(node, log text), ...] and the phases ~/state must show
    'hold_0.2s': ([('hsmic_controller', '-> disabled (disabled)'),
                   ('hsmic_controller', 'disabled (disabled) ->')], {'disabled'}),
    'hold_1s': ([('hsmic_controller', '-> disabled (disabled)'),
                 ('hsmic_controller', 'resumed after')], {'disabled'}),
    'hold_5s': ([('hsmic_controller', 'still disabled (disabled)'),
                 ('hsmic_controller', 'resumed after')], {'disabled'}),
    'observer_restart': ([('hsmic_controller', 'hold (wrench_stale)'),
                          ('hsmic_controller', '(wrench_restart)')], {'hold'}),
    'observer_stall_1s': ([('hsmic_controller', 'hold (wrench_stale)'),
                           ('disturbance_observer', 'observer restarted warm')], {'hold'}),
    'spoof_-500N_reset': ([('hsmic_controller', '-> backoff (force_limit)'),
                           ('hsmic_controller', 'back-off latch cleared')], {'backoff'}),
    'future_stamp_1s': ([], set()),
    'effort_1e4Nm': ([], set()),
    'missed_sample': ([], set()),
    'controller_stall_0.5s': ([('servo_bridge', 'no command for 20 cycles'),
                               ('servo_bridge', 'commands again after')], set()),
}
JOINT_STATE_DROPS = {'future_stamp_1s': 'future_stamp', 'effort_1e4Nm': 'effort_limit'}


@pytest.mark.parametrize('name', CASES)
def test_state_and_logs_tell_the_fault(campaign: CampaignResult, name: str) -> None:
    case = _case(campaign, name)
    lines, phases = EXPECTED_TELLS[name]
    for node, text in lines:
        assert _log(case, node, text), (node, text, case.logs)
    assert phases <= set(case.phases), (phases, case.phases)
    if name.startswith('controller_stall'):
        gaps = case.counters.get('servo_bridge: simulated drive/command_gaps', 0.0)
        assert gaps >= 1.0, case.counters


@pytest.mark.parametrize('name', sorted(JOINT_STATE_DROPS))
def test_a_dropped_joint_state_is_logged_exactly_when_counted(campaign: CampaignResult,
                                                               name: str) -> None:
    """Each node logs the drop (with its reason) iff its counter rose; on time: both did.

    A node behind the stream reads only the newest sample (best effort, depth 1), so under
    load it may never receive a faulty one: then it must neither count nor log a drop.
    """
    case = _case(campaign, name)
    reason = JOINT_STATE_DROPS[name]
    counted = {}
    for node in JOINT_STATE_NODES:
        key = f'{DIAG_NAME[node]}/joint_states_dropped_{reason}'
        assert key in case.counters, sorted(case.counters)
        counted[node] = case.counters[key]
        logged = _log(case, node, f'dropped joint state ({reason})')
        assert logged == (counted[node] >= 1.0), (node, counted[node], case.logs)
        assert counted[node] <= FAULT_REPEATS, counted  # only the injected ones
    if not _healthy(case):
        pytest.skip(f'loop late ({_timing(case)}): drops counted {counted}')
    assert all(n >= 1.0 for n in counted.values()), counted


def test_missed_samples_are_counted(campaign: CampaignResult) -> None:
    case = _case(campaign, 'missed_sample')
    for node in JOINT_STATE_NODES:
        missed = case.counters.get(f'{DIAG_NAME[node]}/missed_samples', 0.0)
        assert missed >= FAULT_REPEATS, (node, case.counters)


@pytest.mark.parametrize('name', CASES)
def test_moves_again_or_truthfully_holds(campaign: CampaignResult, name: str) -> None:
    """In the window's last second the path moves again, or the state says it held."""
    case = _case(campaign, name)
    assert case.final_phase != 'backoff'  # the reset cleared the latch
    running = RUNNING & set(case.last_phases)
    if case.moving:
        assert running, (case.last_phases, case.cmd_speed_rad_s)
    else:  # frozen: ~/state must not claim it ran all along (the old silent freeze)
        assert set(case.last_phases) - RUNNING, (case.last_phases, case.cmd_speed_rad_s,
                                                 case.logs[-10:])
        if _healthy(case):
            pytest.fail(f'the loop ran on time but did not resume: {case.last_phases}')


@pytest.mark.parametrize('name', CASES)
def test_back_in_band_when_the_loop_is_on_time(campaign: CampaignResult, name: str) -> None:
    case = _case(campaign, name)
    if not _healthy(case):
        pytest.skip(f'{name}: loop late ({_timing(case)}): max |Fz - F_d| '
                    f'{case.max_dev_n:.1f} N, back {case.back_s} s (peak {case.peak_n:.1f} N, '
                    f'safe)')
    assert case.back_s is not None and case.back_s <= BACK_WITHIN_S, (
        case.back_s, case.max_dev_n, case.phases)
    assert case.drift_after_n <= STAY_N, (case.drift_after_n, case.back_s, case.phases)


def test_phase_names_cover_the_state_codes() -> None:
    from dobhsmic.core.supervisor import PHASE_CODES

    assert {PHASE_NAMES[code] for code in PHASE_CODES.values()} == set(PHASE_CODES)
