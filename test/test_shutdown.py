"""Clean shutdown at any moment: SIGINT/SIGTERM to each node and to ``dobhsmic run``.

``dobhsmic run --managed`` (lifecycle nodes driven to active by the bring-up) too.

Each trial sends a signal at a random moment of the run (start-up imports, discovery, the
1 kHz loop; sometimes a second signal while the first shutdown runs, as ``ros2 launch`` and
a double Ctrl-C do) and scans the target's output: exit code 0, no traceback, no FATAL line,
no "context is invalid", within a bounded time. The seed of each trial is in the assertion
message (``DOBHSMIC_SHUTDOWN_SEED`` replays a run).

The test command runs :data:`REPEATS` trials per target and signal. The stress run (marked
``stress``, skipped unless ``DOBHSMIC_STRESS=N``) runs ``N`` per target and signal and
prints the clean counts::

    DOBHSMIC_STRESS=20 .venv/bin/python -m pytest -m stress test/test_shutdown.py -s
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass
import os
from pathlib import Path
import random
import re
import signal
import subprocess
import sys
import time

import pytest

from dobhsmic import stop
from dobhsmic.tools.bringup import NODES, BringUp

pytestmark = pytest.mark.ros

REPEATS = 2
"""Trials per target and signal in the test command."""
MANAGED_REPEATS = 1
"""Trials per signal of ``dobhsmic run --managed`` in the test command."""
LATEST_SIGNAL_S = 8.0
"""Signals fall uniformly in [0, this] s after the start (start-up takes 2-5 s here)."""
EXIT_TIMEOUT_S = 10.0
"""Bound from the (first) signal to the exit of the target."""
BAD = re.compile(r'Traceback|FATAL|KeyboardInterrupt|terminate called|Segmentation fault|'
                 r'context is invalid|Failed to publish|RCLError|Exception ignored|'
                 r'Unable to convert')
SIGNALS = (signal.SIGINT, signal.SIGTERM)
ROOT = Path(__file__).resolve().parents[1]


@dataclass
class Outcome:
    """One trial: the target's exit code, time to exit and offending output lines."""

    target: str
    signal: str
    seed: int
    at_s: float
    code: int | None
    exit_s: float
    bad: list[str]

    @property
    def clean(self) -> bool:
        """Exit code 0 within the bound and no offending line."""
        return self.code == 0 and not self.bad and self.exit_s <= EXIT_TIMEOUT_S

    def __str__(self) -> str:
        return (f'{self.target} {self.signal} at {self.at_s:.2f} s (seed {self.seed}): exit '
                f'{self.code} after {self.exit_s:.2f} s, {self.bad[:3]}')


def _seeds(n: int, salt: int) -> Iterator[int]:
    base = int(os.environ.get('DOBHSMIC_SHUTDOWN_SEED', random.SystemRandom().randrange(10**6)))
    for k in range(n):
        yield base + 1000 * salt + k


def _bad_lines(lines: list[str]) -> list[str]:
    return [line for line in lines if BAD.search(line)]


def _wait_exit(proc: subprocess.Popen[str], t0: float) -> tuple[int | None, float]:
    try:
        code = proc.wait(EXIT_TIMEOUT_S)
    except subprocess.TimeoutExpired:
        code = None
    return code, time.monotonic() - t0


def trio_trial(seed: int, first: signal.Signals) -> list[Outcome]:
    """Start the three nodes (real time, no end); signal each at its own random moment.

    The servo bridge gets ``first``, the observer the other signal, the controller
    ``first`` again (so a run of trials covers both signals on every node); each also gets
    a second SIGINT within 0.3 s in one trial of three.
    """
    rng = random.Random(seed)
    other = signal.SIGTERM if first == signal.SIGINT else signal.SIGINT
    plan = {'servo_bridge': first, 'disturbance_observer': other, 'hsmic_controller': first}
    times = {n: rng.uniform(0.0, LATEST_SIGNAL_S) for n in plan}
    again = {n: rng.random() < 1 / 3 for n in plan}
    up = BringUp(mode='realtime', output=None,
                 overrides={'servo_bridge': {'duration_s': 0.0}})
    outcomes = []
    t0 = time.monotonic()
    up.start()
    try:
        for node in sorted(plan, key=times.__getitem__):
            time.sleep(max(0.0, t0 + times[node] - time.monotonic()))
            proc = up.processes[node]
            t_sig = time.monotonic()
            proc.send_signal(plan[node])
            if again[node]:
                time.sleep(rng.uniform(0.0, 0.3))
                proc.send_signal(signal.SIGINT)
            code, exit_s = _wait_exit(proc, t_sig)
            outcomes.append(Outcome(node, plan[node].name, seed, times[node], code, exit_s,
                                    []))
    finally:
        up.stop()
    for out in outcomes:
        out.bad = _bad_lines(up.lines[out.target])
    return outcomes


def _children_of(pid: int) -> list[int]:
    """Live processes started by ``dobhsmic run`` ``pid`` (they carry its pid in their env)."""
    found = []
    marker = f'{stop.PARENT_PID_ENV}={pid}'.encode()
    for entry in Path('/proc').iterdir():
        if not entry.name.isdigit():
            continue
        try:
            if marker in (entry / 'environ').read_bytes().split(b'\0'):
                found.append(int(entry.name))
        except OSError:
            continue
    return found


def _wait_for_handlers(pid: int, timeout_s: float = 30.0) -> None:
    """Wait until ``pid`` catches SIGINT and SIGTERM (``SigCgt`` in ``/proc/PID/status``).

    Before that the interpreter is starting (and the ROS wheels re-exec it): no code of the
    package has run, a signal gets the default action (``KeyboardInterrupt`` traceback /
    exit -15, nothing started yet). That window (about 0.05-0.3 s after the exec here) is
    outside the package's reach and is reported, not tested; from the first line of the
    entry point on, every moment is.
    """
    want = (1 << (signal.SIGINT - 1)) | (1 << (signal.SIGTERM - 1))
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        try:
            status = Path(f'/proc/{pid}/status').read_text()
        except OSError:
            return  # already gone: the trial reports it
        caught = int(next(ln.split()[1] for ln in status.splitlines()
                          if ln.startswith('SigCgt:')), 16)
        if caught & want == want:
            return
        time.sleep(0.002)


def _start_run(*args: str) -> subprocess.Popen[str]:
    cmd = [sys.executable, '-c', 'import sys; from sim_experiments.entry import main; '
           'sys.argv[0] = "dobhsmic"; sys.exit(main())', 'run', *args]
    return subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                            start_new_session=True, cwd=ROOT)


def run_trial(seed: int, sig: signal.Signals, *, managed: bool = False) -> Outcome:
    """``dobhsmic run`` (lockstep, no end) signalled at a random moment; no node left.

    ``managed``: lifecycle nodes, the signal may come before, during or after their
    configure/activate transitions.
    """
    rng = random.Random(seed)
    at_s = rng.uniform(0.0, LATEST_SIGNAL_S)
    proc = _start_run('--duration', '0', *(['--managed'] if managed else []))
    _wait_for_handlers(proc.pid)  # then: imports, node start-up, discovery, the loop
    time.sleep(at_s)
    t_sig = time.monotonic()
    proc.send_signal(sig)
    code, exit_s = _wait_exit(proc, t_sig)
    if code is None:
        proc.kill()
    out = proc.communicate(timeout=30)[0]
    bad = _bad_lines(out.splitlines())
    left = _children_of(proc.pid)
    for pid in left:
        os.kill(pid, signal.SIGKILL)
    if left:
        bad.append(f'{len(left)} node processes left running')
    target = 'dobhsmic run --managed' if managed else 'dobhsmic run'
    return Outcome(target, sig.name, seed, at_s, code, exit_s, bad)


def _summary(outcomes: list[Outcome]) -> str:
    counts: dict[tuple[str, str], list[int]] = {}
    for o in outcomes:
        c = counts.setdefault((o.target, o.signal), [0, 0])
        c[0] += o.clean
        c[1] += 1
    return '\n'.join(f'{t:22s} {s:8s} clean {c[0]}/{c[1]}' for (t, s), c in sorted(counts.items()))


def _run_all(repeats: int, managed_repeats: int) -> list[Outcome]:
    outcomes: list[Outcome] = []
    for k, seed in enumerate(_seeds(2 * repeats, salt=1)):
        outcomes += trio_trial(seed, SIGNALS[k % 2])
    for k, seed in enumerate(_seeds(2 * repeats, salt=2)):
        outcomes.append(run_trial(seed, SIGNALS[k % 2]))
    for k, seed in enumerate(_seeds(2 * managed_repeats, salt=3)):
        outcomes.append(run_trial(seed, SIGNALS[k % 2], managed=True))
    return outcomes


def test_every_node_and_dobhsmic_run_stop_cleanly_at_random_moments() -> None:
    outcomes = _run_all(REPEATS, MANAGED_REPEATS)
    targets = {(o.target, o.signal) for o in outcomes}
    assert len(targets) == 2 * (len(NODES) + 2)  # every target got both signals
    dirty = [str(o) for o in outcomes if not o.clean]
    assert not dirty, '\n'.join(dirty) + '\n' + _summary(outcomes)


def test_dobhsmic_run_takes_its_nodes_with_it_when_killed() -> None:
    proc = _start_run('--duration', '0')
    deadline = time.monotonic() + 60.0
    while len(_children_of(proc.pid)) < len(NODES) and time.monotonic() < deadline:
        time.sleep(0.1)
    children = _children_of(proc.pid)
    assert len(children) == len(NODES)
    proc.kill()  # SIGKILL: no chance to stop them itself
    proc.communicate(timeout=30)
    deadline = time.monotonic() + EXIT_TIMEOUT_S
    while _children_of(proc.pid) and time.monotonic() < deadline:
        time.sleep(0.1)
    left = _children_of(proc.pid)
    for pid in left:
        os.kill(pid, signal.SIGKILL)
    assert not left, f'{len(left)} of {len(children)} nodes outlived a killed dobhsmic run'


def test_dobhsmic_run_reports_a_dead_node_by_name_and_stops_the_others() -> None:
    proc = _start_run('--duration', '0')
    deadline = time.monotonic() + 60.0
    pids: list[int] = []
    while time.monotonic() < deadline:
        pids = [p for p in _children_of(proc.pid)
                if b'hsmic_controller' in Path(f'/proc/{p}/cmdline').read_bytes()]
        if pids:
            break
        time.sleep(0.1)
    assert pids, 'the controller did not start'
    time.sleep(3.0)  # running (or still starting: either way it dies)
    os.kill(pids[0], signal.SIGKILL)
    out = proc.communicate(timeout=60)[0]
    assert proc.returncode == 1, out[-2000:]
    assert "node 'hsmic_controller' died: it was killed by SIGKILL" in out
    assert not _bad_lines(out.splitlines()), _bad_lines(out.splitlines())
    assert not _children_of(proc.pid)


@pytest.mark.stress
def test_stress_shutdown_at_random_moments() -> None:
    repeats = int(os.environ.get('DOBHSMIC_STRESS', '0'))
    if repeats <= 0:
        pytest.skip('stress run: set DOBHSMIC_STRESS=N (trials per target and signal)')
    outcomes = _run_all(repeats, repeats)
    print('\n' + _summary(outcomes))
    dirty = [str(o) for o in outcomes if not o.clean]
    assert not dirty, '\n'.join(dirty)
