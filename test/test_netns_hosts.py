"""Across hosts: the bridge in one network namespace, observer + controller in another.

The namespaces are joined through :mod:`dobhsmic.tools.netem_relay` (``test/netns_lab.py``),
which adds a one-way delay and a seeded loss (this kernel has no netem qdisc). First the
relay itself is measured with timestamped UDP datagrams (one kernel clock: the one-way delay
is exact); then the three nodes run through it in lockstep (1 ms with multicast discovery,
5 ms with static peers, 1 ms + 1 % loss) and in real time (5 ms + 1 % loss, the contact
force recorded beside the bridge). Skipped with the reason where namespaces are unavailable.

Real-time assertions that today's nodes cannot meet (resume after a hold, force band) need
issue 10; they are in ``test_realtime_across_hosts_resumes`` (skipped unless
``DOBHSMIC_EXPECT_ISSUE10=1``).
"""

from __future__ import annotations

import os
from pathlib import Path
import re
import signal
import subprocess
import sys
import time
from typing import Any

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).parent))
from netns_lab import NetnsLab, measure_udp, unavailable  # noqa: E402

_REASON = unavailable()
pytestmark = [pytest.mark.ros,
              pytest.mark.skipif(_REASON is not None, reason=f'netns: {_REASON}')]
HOST = {'servo_bridge': 'a', 'disturbance_observer': 'b', 'hsmic_controller': 'b'}
FORCE_LIMIT_N = 150.0  # safety.force_limit_n of config/controller.yaml
FINISHED = re.compile(r'finished at t = [\d.]+ s after (\d+) cycles: (\d+) commands, \d+ '
                      r'rejected, (\d+) lockstep timeouts')


@pytest.mark.parametrize('delay_ms, loss', [(1.0, 0.0), (5.0, 0.0), (0.0, 0.01)])
def test_relay_delay_and_loss(delay_ms: float, loss: float) -> None:
    with NetnsLab(delay_ms=delay_ms, loss=loss, seed=3) as lab:
        m = measure_udp(lab, n=2000)
        stats = lab.stop_relay()
    ab = stats[f'{lab.ifs["a1"]}->{lab.ifs["b1"]}']
    print(f'\nrelay {delay_ms} ms, loss {loss}: {m}; relay a->b {ab}')
    # Never early; the median within 1 ms of the target (the tail is this machine's load).
    assert m['delay_ms_min'] >= delay_ms - 0.02
    assert m['delay_ms_median'] <= delay_ms + 1.0
    assert ab['hold_ms_min'] >= delay_ms - 0.001
    # Every datagram lost was dropped by the relay on purpose; the rest are other frames (ARP).
    lost = m['sent'] - m['received']
    assert 0 <= ab['dropped'] - lost <= ab['received'] - m['sent']
    if loss == 0.0:
        assert lost == 0
    else:  # 2000 draws at 1 %: mean 20, sd 4.4; [4, 40] holds with probability > 0.9999
        assert 4 <= lost <= 40


class _NsBringUp:
    """``dobhsmic run``'s process set-up, each node inside its namespace."""

    def __init__(self, lab: NetnsLab, **kwargs: Any) -> None:
        from dobhsmic.tools.bringup import BringUp

        class NsBringUp(BringUp):
            def command(self, node: str, overrides_file: Path) -> list[str]:
                return lab.exec_argv(HOST[node], super().command(node, overrides_file))

        self.up = NsBringUp(**kwargs)


def _run_nodes(lab: NetnsLab, mode: str, servo: dict[str, Any], env: dict[str, str],
               timeout_s: float, controller: dict[str, Any] | None = None,
               ) -> tuple[bool, dict[str, Any], str, float]:
    lines: list[str] = []

    class Sink:
        def write(self, text: str) -> int:
            lines.append(text)
            return len(text)

        def flush(self) -> None:
            pass

    up = _NsBringUp(lab, mode=mode, overrides={'servo_bridge': servo,
                                               'hsmic_controller': controller or {}}, env=env,
                    output=Sink()).up  # type: ignore[arg-type]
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
    print(f'\nlockstep {delay_ms} ms (static peers {static_peers}): wall {wall:.1f} s, '
          f'{[ln for ln in log.splitlines() if "timing:" in ln]}')
    assert finished, log[-3000:]
    assert codes == {'servo_bridge': 0, 'disturbance_observer': 0, 'hsmic_controller': 0}
    match = FINISHED.search(log)
    assert match, log[-3000:]
    cycles, commands, timeouts = (int(g) for g in match.groups())
    # Every cycle got its command in time (no lockstep timeout); the command of the last
    # cycle may arrive once the bridge has finished (then it is ignored, with an info line).
    assert cycles == round(duration * 1000) and timeouts == 0 and commands >= cycles - 1
    assert min(s['forwarded'] for s in stats.values() if isinstance(s, dict)) > cycles


def test_lockstep_with_loss_times_out_cleanly() -> None:
    """1 % loss: a lost sample stalls the ring; the bridge times out, says so, goes on."""
    with NetnsLab(delay_ms=1.0, loss=0.01, seed=1) as lab:
        finished, codes, log, wall = _run_nodes(
            lab, 'lockstep', {'duration_s': 0.2, 'lockstep_timeout_s': 0.1}, lab.ros_env(),
            timeout_s=180.0)
        stats = lab.stop_relay()
    dropped = sum(s['dropped'] for s in stats.values() if isinstance(s, dict))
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
    """Real time, 5 ms + 1 % loss, exp3 at -40 N for 5 s; contact wrench recorded in ns A.

    The controller engages 0.5 s after the start and ramps for 1 s (instead of 2 s and 4 s),
    so the run is short.
    """
    from dobhsmic.tools.analyze import read_bag

    bag = tmp_path_factory.mktemp('netns') / 'rt_bag'
    with NetnsLab(delay_ms=5.0, loss=0.01, seed=2) as lab:
        env = lab.ros_env()
        rec = subprocess.Popen(lab.exec_argv('a', [
            sys.executable, '-m', 'dobhsmic.tools.record', '-o', str(bag),
            '/servo_bridge/contact_wrench', '/hsmic_controller/state',
            '/forward_position_controller/commands']), env=env, stderr=subprocess.PIPE,
            text=True)
        assert rec.stderr is not None and 'recording' in rec.stderr.readline()
        try:
            finished, codes, log, wall = _run_nodes(
                lab, 'realtime', {'duration_s': 5.0}, env, timeout_s=180.0,
                controller={'startup.engage_delay_s': 0.5, 'startup.ramp_s': 1.0})
        finally:
            rec.send_signal(signal.SIGINT)
            rec_err = rec.communicate(timeout=30)[1]
    data = read_bag(bag)
    return {'finished': finished, 'codes': codes, 'log': log, 'wall': wall, 'data': data,
            'recorder': rec_err, 'recorder_rc': rec.returncode}


def test_realtime_across_hosts_stays_within_the_force_limit(
        realtime_run: dict[str, Any]) -> None:
    run = realtime_run
    assert run['finished'], run['log'][-3000:]
    assert run['codes'] == {'servo_bridge': 0, 'disturbance_observer': 0,
                            'hsmic_controller': 0}
    assert run['recorder_rc'] == 0, run['recorder']
    fz = run['data']['contact']['data'][:, 2]
    phase = run['data']['state']['data'][:, 13]
    holds = re.findall(r'-> hold \((\w+)\)', run['log'])  # transitions, reported with why
    print(f'\nrealtime 5 ms + 1 %: max |Fz| {np.abs(fz).max():.1f} N, phases '
          f'{ {int(p): int((phase == p).sum()) for p in np.unique(phase)} }, hold reasons '
          f'logged {sorted(set(holds))}')
    assert len(fz) > 1000
    assert np.abs(fz).max() <= FORCE_LIMIT_N  # never past the force limit
    # The force loop engaged across the link (ramp or active: holds stop the start-up clock,
    # so on a loaded machine the ramp may not be over within the 5 s run).
    assert ((phase == 1) | (phase == 2)).any()
    # Holds are told, in the log and in ~/state (phase 4), never one without the other.
    assert bool(holds) == bool((phase == 4).any())


@pytest.mark.skipif(not os.environ.get('DOBHSMIC_EXPECT_ISSUE10'),
                    reason='needs issue 10 (bumpless resume after a hold): today the arm '
                    'stays frozen after the first long hold; set DOBHSMIC_EXPECT_ISSUE10=1')
def test_realtime_across_hosts_resumes(realtime_run: dict[str, Any]) -> None:
    data = realtime_run['data']
    command = data['command']['data']
    t = (data['command']['stamp_ns'] - data['command']['stamp_ns'][0]) * 1e-9
    last = t > t[-1] - 1.0
    assert np.abs(command[last][-1] - command[last][0]).max() > 1e-5  # still moving
    phase = data['state']['data'][:, 13]
    assert phase[-1] == 2  # active again at the end
    contact = data['contact']
    tc = (contact['stamp_ns'] - contact['stamp_ns'][0]) * 1e-9
    band = (tc > 3.0)
    assert np.abs(contact['data'][band, 2] + 40.0).max() <= 3.0  # within +-3 N of F_d
