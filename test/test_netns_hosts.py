"""Across hosts: the bridge in one network namespace, observer + controller in another.

The namespaces are joined through :mod:`dobhsmic.tools.netem_relay` (``test/netns_lab.py``),
which adds a one-way delay and a seeded loss (this kernel has no netem qdisc). First the
relay itself is measured with timestamped UDP datagrams (one kernel clock: the one-way delay
is exact), and judged by the relay's own kernel timestamps; then the three nodes run
through it in lockstep (1 ms with multicast discovery, 5 ms with static peers, 1 ms + 1 %
loss) and in real time (5 ms + 1 % loss and a 0.5 s outage of the link, the contact force
recorded beside the bridge): it holds, never past the force limit, and resumes. Skipped
with the reason where namespaces are unavailable (no root, no ``ip``, no veth).
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
import re
import signal
import subprocess
import sys
import threading
import time
from typing import Any

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).parent))
from netns_lab import (  # noqa: E402
    NetnsLab,
    directions,
    measure_reliable_stream,
    measure_udp,
    unavailable,
)

from sim_experiments.fault_campaign import back_in_band, slice_medians  # noqa: E402
from sim_experiments.fault_session import fifo_available  # noqa: E402

_REASON = unavailable()
pytestmark = [pytest.mark.ros,
              pytest.mark.skipif(_REASON is not None, reason=f'netns: {_REASON}')]
HOST = {'servo_bridge': 'a', 'disturbance_observer': 'b', 'hsmic_controller': 'b'}
FORCE_LIMIT_N = 150.0  # safety.force_limit_n of config/controller.yaml
FINISHED = re.compile(r'finished at t = [\d.]+ s after (\d+) cycles: (\d+) commands, \d+ '
                      r'rejected, (\d+) lockstep timeouts')
LATE = re.compile(r'(\d+) late cycles')
STALE = re.compile(r'(\d+) cycles without a new command')
RT_PRIORITY = 50
"""SCHED_FIFO priority of the nodes in real time (test_realtime_faults.DEFAULT_RT_PRIORITY)."""
RELAY_PRIORITY = 60
"""The relay's: above the nodes (a link is not slowed down by the hosts' CPUs)."""
RT_DURATION_S = 6.5
OUTAGE_AFTER_S = 0.5
OUTAGE_S = 0.5
F_D_N = -40.0
BAND_N = 3.0
SLICE_S = 0.25
BACK_WITHIN_S = 2.5
STAY_N = 10.0
"""test_realtime_faults' judgement of a hold: back in the band within BACK_WITHIN_S of its
end, then no 0.25 s slice median beyond STAY_N."""
SETTLED_S = 0.5
"""The slice medians from this long after the controller is active again are reported."""
HEALTHY_LATE = 0.05
HEALTHY_STALE = 0.20
"""The band is judged only when the loop ran on time: the bridge late in at most
HEALTHY_LATE of its cycles and without a new command in at most HEALTHY_STALE of them
(test_realtime_faults' rule: on time or not is a fact of the machine, measured in the same
run, never a deadline of the test)."""


@pytest.mark.parametrize('delay_ms, loss', [(1.0, 0.0), (5.0, 0.0), (0.0, 0.01)])
def test_relay_delay_and_loss(delay_ms: float, loss: float) -> None:
    with NetnsLab(delay_ms=delay_ms, loss=loss, seed=3) as lab:
        m = measure_udp(lab, n=2000)
        stats = lab.stop_relay()
    ab = stats[f'{lab.ifs["a1"]}->{lab.ifs["b1"]}']
    print(f'\nrelay {delay_ms} ms, loss {loss}: end to end (sender and receiver clocks) {m}; '
          f'relay a->b (its kernel timestamps) {ab}; relay CPU {stats["cpu_s"]:.2f} s')
    # Never early, end to end (one kernel clock): a late process cannot make this fail.
    assert m['delay_ms_min'] >= delay_ms - 0.02
    # The relay's own timestamps (kernel receive -> sent on): never early, and the median
    # within 1 ms of the delay (the end-to-end median adds the endpoints' scheduling).
    assert ab['hold_ms_min'] >= delay_ms - 0.001
    assert ab['hold_ms_median'] <= delay_ms + 1.0
    # Every frame is accounted for: none lost in the kernel or refused on sending.
    assert ab['kernel_drops'] == 0 and ab['send_errors'] == 0
    # Every datagram lost was dropped by the relay on purpose; the rest are other frames (ARP).
    lost = m['sent'] - m['received']
    assert 0 <= ab['dropped'] - lost <= ab['received'] - m['sent']
    if loss == 0.0:
        assert lost == 0
    else:  # 2000 draws at 1 %: mean 20, sd 4.4; [4, 40] holds with probability > 0.9999
        assert 4 <= lost <= 40


def test_dds_profile_repairs_every_loss_across_the_link() -> None:
    """The shipped Fast DDS profile takes effect: a reliable stream loses nothing to 1 % loss.

    Fast DDS's defaults repair a lost sample only about 100 ms later (measured: a 101 ms
    stall per lost datagram), when the writer's 100-sample history (0.1 s at 1 kHz) has
    already dropped it: 5-274 of 5000 samples never arrived. The profile's 20 ms heartbeat
    repairs every loss while the writer still has the sample. Both ends under SCHED_FIFO
    where available, so that a starved reader does not drop datagrams itself.
    """
    priority = RT_PRIORITY if fifo_available(RT_PRIORITY) else 0
    with NetnsLab(delay_ms=5.0, loss=0.01, seed=4, fifo=RELAY_PRIORITY) as lab:
        m = measure_reliable_stream(lab, lab.ros_env(dds_profile=True), n=2000,
                                    priority=priority)
        stats = lab.stop_relay()
    dropped = sum(s['dropped'] for s in directions(stats).values())
    print(f'\nreliable stream 5 ms + 1 % with the profile: {m}; relay dropped {dropped}, '
          f'UDP receive errors {stats.get("udp_errors")}')
    assert dropped > 0  # there were losses to repair
    assert m['received'] == m['sent']


class _NsBringUp:
    """``dobhsmic run``'s process set-up, each node inside its namespace."""

    def __init__(self, lab: NetnsLab, priority: int = 0, **kwargs: Any) -> None:
        from dobhsmic.tools.bringup import BringUp

        prefix = ['chrt', '-f', str(priority)] if priority else []

        class NsBringUp(BringUp):
            def command(self, node: str, overrides_file: Path) -> list[str]:
                return lab.exec_argv(HOST[node],
                                     [*prefix, *super().command(node, overrides_file)])

        self.up = NsBringUp(**kwargs)


def _run_nodes(lab: NetnsLab, mode: str, servo: dict[str, Any], env: dict[str, str],
               timeout_s: float, controller: dict[str, Any] | None = None, priority: int = 0,
               on_line: Callable[[str], None] | None = None,
               ) -> tuple[bool, dict[str, Any], str, float]:
    lines: list[str] = []

    class Sink:
        def write(self, text: str) -> int:
            lines.append(text)
            if on_line is not None:
                on_line(text)
            return len(text)

        def flush(self) -> None:
            pass

    up = _NsBringUp(lab, priority, mode=mode, overrides={'servo_bridge': servo,
                                               'hsmic_controller': controller or {}}, env=env,
                    output=Sink()).up
    t0 = time.monotonic()
    up.start()
    try:
        finished = up.wait(timeout_s=timeout_s)
        wall = time.monotonic() - t0
    finally:
        codes = up.stop(grace_s=10.0)
    return finished, codes, ''.join(lines), wall


@pytest.mark.parametrize('delay_ms, static_peers', [(1.0, False), (5.0, True)])
def test_lockstep_across_hosts(delay_ms: float, static_peers: bool) -> None:
    duration = 0.5 if delay_ms < 2 else 0.3
    with NetnsLab(delay_ms=delay_ms, seed=1) as lab:
        finished, codes, log, wall = _run_nodes(
            lab, 'lockstep', {'duration_s': duration},
            lab.ros_env(static_peers=static_peers), timeout_s=180.0)
        stats = lab.stop_relay()
    link = {k: {f: v[f] for f in ('received', 'kernel_drops', 'send_errors', 'late',
                                   'hold_ms_median', 'hold_ms_max', 'wait_ms_max')}
            for k, v in directions(stats).items()}
    print(f'\nlockstep {delay_ms} ms (static peers {static_peers}): wall {wall:.1f} s, '
          f'{[ln for ln in log.splitlines() if "timing:" in ln or "lockstep:" in ln]}; '
          f'relay {link}, UDP receive errors {stats.get("udp_errors")}')
    assert finished, log[-3000:]
    assert codes == {'servo_bridge': 0, 'disturbance_observer': 0, 'hsmic_controller': 0}
    match = FINISHED.search(log)
    assert match, log[-3000:]
    cycles, commands, timeouts = (int(g) for g in match.groups())
    # Every cycle got its command in time (no lockstep timeout); the command of the last
    # cycle may arrive once the bridge has finished (then it is ignored, with an info line).
    assert cycles == round(duration * 1000) and timeouts == 0 and commands >= cycles - 1
    assert min(s['forwarded'] for s in directions(stats).values()) > cycles


def test_lockstep_with_loss_times_out_cleanly() -> None:
    """1 % loss: a lost sample stalls the ring; the bridge times out, says so, goes on."""
    with NetnsLab(delay_ms=1.0, loss=0.01, seed=1) as lab:
        finished, codes, log, wall = _run_nodes(
            lab, 'lockstep', {'duration_s': 0.2, 'lockstep_timeout_s': 0.1}, lab.ros_env(),
            timeout_s=180.0)
        stats = lab.stop_relay()
    dropped = sum(s['dropped'] for s in directions(stats).values())
    match = FINISHED.search(log)
    print(f'\nlockstep 1 ms + 1 % loss: wall {wall:.1f} s, relay dropped {dropped}, '
          f'{match.group(0) if match else None}')
    assert finished and match, log[-3000:]
    assert codes == {'servo_bridge': 0, 'disturbance_observer': 0, 'hsmic_controller': 0}
    cycles, commands, timeouts = (int(g) for g in match.groups())
    assert cycles == 200 and commands + timeouts >= cycles
    assert dropped > 0
    if timeouts:  # every stall is reported (throttled) with the cycle and the hold
        assert re.search(r'lockstep: no command for cycle \d+ within 0.1 s; holding the last '
                         r'command', log)


@pytest.fixture(scope='module')
def realtime_run(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Any]:
    """Real time across 5 ms + 1 % loss, exp3 at -40 N (``sim_tuned``), with a link outage.

    The nodes run under ``SCHED_FIFO`` :data:`RT_PRIORITY` where the machine allows it (as
    a real-time controller is deployed; the relay above them: the link is not on the hosts'
    CPUs), with the shipped DDS profile (:data:`DDS_PROFILE`). The controller engages
    0.5 s after the start and ramps for 1 s; :data:`OUTAGE_AFTER_S` after it logs
    ``ramp -> active`` the link goes down for :data:`OUTAGE_S` (every frame dropped).
    Recorded in ns A (beside the bridge): the exact contact force, and across the link the
    controller's ``~/state`` and commands.
    """
    from dobhsmic.tools.analyze import read_bag

    bag = tmp_path_factory.mktemp('netns') / 'rt_bag'
    outage: dict[str, float] = {}
    priority = RT_PRIORITY if fifo_available(RT_PRIORITY) else 0
    # The recorder below the nodes, as sim_experiments.fault_session runs it.
    rec_prefix = ['chrt', '-f', str(RT_PRIORITY - 10)] if priority else []
    with NetnsLab(delay_ms=5.0, loss=0.01, seed=2, fifo=RELAY_PRIORITY) as lab:
        env = lab.ros_env(dds_profile=True)
        rec = subprocess.Popen(lab.exec_argv('a', [
            *rec_prefix, sys.executable, '-m', 'dobhsmic.tools.record', '-o', str(bag),
            '/servo_bridge/contact_wrench', '/hsmic_controller/state',
            '/forward_position_controller/commands']), env=env, stderr=subprocess.PIPE,
            text=True)
        assert rec.stderr is not None and 'recording' in rec.stderr.readline()

        def on_line(line: str) -> None:
            if 'ramp -> active' in line and not outage:
                outage['logged'] = time.monotonic()
                threading.Thread(target=_outage, args=(lab, outage), daemon=True).start()

        try:
            finished, codes, log, wall = _run_nodes(
                lab, 'realtime', {'duration_s': RT_DURATION_S}, env, timeout_s=180.0,
                controller={'startup.engage_delay_s': 0.5, 'startup.ramp_s': 1.0,
                            'gain_set': 'sim_tuned'},
                priority=priority, on_line=on_line)
        finally:
            rec.send_signal(signal.SIGINT)
            rec_err = rec.communicate(timeout=30)[1]
            stats = lab.stop_relay()
    return {'finished': finished, 'codes': codes, 'log': log, 'wall': wall,
            'data': read_bag(bag), 'recorder': rec_err, 'recorder_rc': rec.returncode,
            'relay': stats, 'outage': outage}


def _outage(lab: NetnsLab, outage: dict[str, float]) -> None:
    time.sleep(OUTAGE_AFTER_S)
    lab.set_link(False)
    outage['down'] = time.monotonic()
    time.sleep(OUTAGE_S)
    lab.set_link(True)
    outage['up'] = time.monotonic()


def _phases(run: dict[str, Any]) -> tuple[np.ndarray, np.ndarray]:
    state = run['data']['state']
    return state['data'][:, 13], state['data'][:, 16]


def test_realtime_across_hosts_stays_within_the_force_limit(
        realtime_run: dict[str, Any]) -> None:
    run = realtime_run
    assert run['finished'], run['log'][-3000:]
    assert run['codes'] == {'servo_bridge': 0, 'disturbance_observer': 0,
                            'hsmic_controller': 0}
    assert run['recorder_rc'] == 0, run['recorder']
    fz = run['data']['contact']['data'][:, 2]
    phase, _ = _phases(run)
    holds = re.findall(r'-> hold \((\w+)\)', run['log'])  # transitions, reported with why
    print(f'\nrealtime 5 ms + 1 %, outage {OUTAGE_S} s: max |Fz| {np.abs(fz).max():.1f} N, '
          f'phases { {int(p): int((phase == p).sum()) for p in np.unique(phase)} }, hold '
          f'reasons logged {sorted(set(holds))}; relay {run["relay"]}; outage {run["outage"]}')
    assert len(fz) > 1000
    assert np.abs(fz).max() <= FORCE_LIMIT_N  # never past the force limit
    # Holds are told, in the log and in ~/state (phase 4), never one without the other.
    assert bool(holds) == bool((phase == 4).any())


def test_realtime_across_hosts_resumes(realtime_run: dict[str, Any]) -> None:
    """The outage holds the loop (told, with its reason); it resumes, engaged and in band."""
    run = realtime_run
    assert {'down', 'up'} <= set(run['outage']), (run['outage'], run['log'][-3000:])
    log = run['log']
    # Told: the bridge misses the commands; the controller holds when samples come again.
    assert re.search(r'servo_bridge.*no command for \d+ cycles', log), log[-3000:]
    holds = re.findall(r'hsmic_controller.*-> hold \((\w+)\)', log)
    assert holds, log[-3000:]
    data = run['data']
    phase, t_s = _phases(run)
    # The outage: the controller saw no joint state for about OUTAGE_S (sample time).
    gaps = np.diff(t_s)
    k = int(np.argmax(gaps))
    assert gaps[k] >= 0.8 * OUTAGE_S, (gaps[k], run['outage'])
    held = k + 1 + np.flatnonzero(phase[k + 1:] == 4)
    assert held.size, phase[k + 1:][:50]  # then it held (in ~/state too) ...
    back = held[0] + np.flatnonzero(phase[held[0]:] == 2)
    assert back.size, phase[held[0]:][:50]  # ... and is engaged (active) again,
    assert phase[-1] == 2, phase[-50:]    # at the end too,
    command = data['command']['data']
    tcmd = (data['command']['stamp_ns'] - data['command']['stamp_ns'][0]) * 1e-9
    last = tcmd > tcmd[-1] - 1.0
    assert np.abs(command[last][-1] - command[last][0]).max() > 1e-5  # and still commanding.
    t_back, t_active = float(t_s[k + 1]), float(t_s[back[0]])
    # The band as test_realtime_faults judges a hold: 0.25 s slice medians of |Fz - F_d| of
    # the exact contact force from the end of the outage; back within +-3 N within
    # BACK_WITHIN_S, no slice beyond STAY_N afterwards (no lost contact, no catch-up jump).
    tc = data['contact']['stamp_ns'] * 1e-9  # sample time (motion_start_s = 0)
    dev = np.abs(data['contact']['data'][:, 2] - F_D_N)
    slices = slice_medians(tc, dev, t_back, float(tc[-1]), SLICE_S)
    back_s, drift_n = back_in_band(slices, t_back, BAND_N)
    engaged = [v for start, v in slices if start >= t_active + SETTLED_S]
    match, late, stale = FINISHED.search(log), LATE.search(log), STALE.search(log)
    assert match and late and stale, log[-3000:]
    late_fraction = int(late.group(1)) / int(match.group(1))
    stale_fraction = int(stale.group(1)) / int(match.group(1))
    print(f'\nresumed: outage {gaps[k]:.3f} s of samples until t = {t_back:.3f} s, holds '
          f'{sorted(set(holds))}, active again at t = {t_active:.3f} s ({t_active - t_back:.3f} '
          f's later); back in band after {back_s} s, worst slice then {drift_n:.2f} N; slice '
          f'medians once engaged {[round(v, 2) for v in engaged]} N (max |Fz - F_d| '
          f'{dev[tc > t_active + SETTLED_S].max():.1f} N); late cycles '
          f'{100 * late_fraction:.1f} %, cycles without a new command '
          f'{100 * stale_fraction:.1f} %')
    if late_fraction > HEALTHY_LATE or stale_fraction > HEALTHY_STALE:
        pytest.skip(f'loop not on time ({100 * late_fraction:.1f} % late cycles, '
                    f'{100 * stale_fraction:.1f} % without a new command): band not judged '
                    f'(back after {back_s} s, worst slice then {drift_n:.1f} N)')
    # The window matters to the band only: under load the outage (set off by the
    # 'ramp -> active' line) can start late in the fixed-length run (a loaded landing run:
    # outage over at 3.54 s of 6.5 s), which says nothing of the hold and the resume.
    assert tc[-1] - t_back >= BACK_WITHIN_S + 1.0  # a window long enough to judge
    assert back_s is not None and back_s <= BACK_WITHIN_S, slices
    assert drift_n <= STAY_N, slices
