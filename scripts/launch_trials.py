"""Stop ``ros2 launch dobhsmic sim.launch.py`` at random moments and classify every miss.

Needs the real ``ros2`` (not in CI: ``launch`` is not on PyPI) and a colcon workspace with
dobhsmic sourced (``COLCON_PREFIX_PATH``)::

    python3 scripts/launch_trials.py --mode default -n 20 --out trials.jsonl

Signals: ``ctrl-c`` (SIGINT to the process group, as a terminal does), ``sigint`` and
``sigterm`` (to the ``ros2`` pid), each at a seeded uniform moment in [0, ``--latest-s``]
after the start. A trial is clean when ``ros2 launch`` exits 0 (SIGTERM: ``ros2 launch``
exits by the signal by design upstream; its code is recorded), no output line is a
traceback, FATAL or error line, and no node process is alive 10 s after the exit. Each trial
also records when launch's own handlers were in place (``handlers_s``: the SIGTERM bit of
``SigCgt`` in ``/proc/PID/status``; before it ``ros2`` is still loading its plugins, an
upstream window) and the class of a miss. One JSON line per trial; the log of a miss is
kept in ``--log-dir``.
"""

from __future__ import annotations

import argparse
import json
import os
from pathlib import Path
import random
import re
import signal
import subprocess
import sys
import threading
import time
from typing import Any

BAD = re.compile(r'Traceback|FATAL|KeyboardInterrupt|terminate called|Segmentation fault|'
                 r'context is invalid|Failed to publish|RCLError|Exception ignored|'
                 r'Unable to convert|process has died')
ERROR = re.compile(r'\[ERROR\]')
MODES = {'default': [], 'managed': ['managed:=true'], 'composed': ['composed:=true']}
SIGNALS = ('ctrl-c', 'sigint', 'sigterm')
LEFT_WAIT_S = 10.0
SIGTERM_BIT = 1 << (signal.SIGTERM - 1)


def node_marks() -> list[str]:
    """Command-line marks of this workspace's node processes (and the lifecycle manager)."""
    prefixes = [p for p in os.environ.get('COLCON_PREFIX_PATH', '').split(':') if p]
    if not prefixes:
        sys.exit('launch_trials: expected a sourced colcon workspace (COLCON_PREFIX_PATH)')
    return [os.path.join(prefixes[0], 'dobhsmic', 'lib', 'dobhsmic') + '/',
            'dobhsmic.tools.lifecycle_manager']


def alive(marks: list[str]) -> list[int]:
    """Pids of processes whose command line contains one of ``marks``."""
    pids: list[int] = []
    for mark in marks:
        out = subprocess.run(['pgrep', '-f', mark], capture_output=True, text=True).stdout
        pids += [int(p) for p in out.split()]
    return [p for p in pids if p != os.getpid()]


def caught_sigterm(pid: int) -> bool:
    """True when ``pid`` has a handler for SIGTERM (launch's, once ``ros2`` runs it)."""
    try:
        status = Path(f'/proc/{pid}/status').read_text()
    except OSError:
        return False
    line = next((ln for ln in status.splitlines() if ln.startswith('SigCgt:')), 'SigCgt: 0')
    return bool(int(line.split()[1], 16) & SIGTERM_BIT)


def watch_handlers(pid: int, t0: float, until: threading.Event, out: dict[str, float]) -> None:
    """Record in ``out['handlers_s']`` when ``pid`` first catches SIGTERM (polled, 2 ms)."""
    while not until.is_set():
        if caught_sigterm(pid):
            out['handlers_s'] = time.monotonic() - t0
            return
        time.sleep(0.002)


def where(text: str) -> str:
    """The first frames of the first traceback below the entry script (where it was hit)."""
    lines = text.splitlines()
    if 'Traceback (most recent call last):' not in lines:
        return ''
    start = lines.index('Traceback (most recent call last):')
    frames = [ln.strip() for ln in lines[start + 1:] if ln.strip().startswith('File ')]
    return ' > '.join(f.split('site-packages/')[-1] for f in frames[1:3])


def classify(code: int | None, how: str, bad: list[str], left: int, text: str) -> str:
    """The class of a trial ('' when clean)."""
    if 'ros2cli' in text and 'Traceback' in text and '[launch]' not in text:
        return 'ros2cli-plugins'  # KeyboardInterrupt while ros2 loads its plugins
    if code == -signal.SIGINT and not text.strip():
        return 'ros2cli-interpreter'  # before Python's own handler: the default action
    if any('process has died' in ln for ln in bad):
        return 'node-died'
    if bad:
        return 'output'
    if code is None:
        return 'hang'
    if code != 0 and how != 'sigterm':
        return f'exit-{code}'
    if left:
        return 'left-alive'
    return ''


def trial(seed: int, how: str, mode: str, latest_s: float, marks: list[str],
          log_dir: Path) -> dict[str, Any]:
    """One launch stopped by ``how`` at a seeded moment; the outcome as a JSON-able dict."""
    at_s = random.Random(seed).uniform(0.0, latest_s)
    cmd = ['ros2', 'launch', 'dobhsmic', 'sim.launch.py', *MODES[mode]]
    t0 = time.monotonic()
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                            start_new_session=True)
    stop_watch = threading.Event()
    seen: dict[str, float] = {}
    watcher = threading.Thread(target=watch_handlers, args=(proc.pid, t0, stop_watch, seen))
    watcher.start()
    time.sleep(max(0.0, at_s - (time.monotonic() - t0)))
    sent_s = time.monotonic() - t0
    if how == 'ctrl-c':
        os.killpg(proc.pid, signal.SIGINT)
    else:
        proc.send_signal(signal.SIGINT if how == 'sigint' else signal.SIGTERM)
    t_sig = time.monotonic()
    stop_watch.set()
    watcher.join()
    try:
        text, _ = proc.communicate(timeout=30)
        code: int | None = proc.returncode
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)
        text, _ = proc.communicate()
        code = None
    exit_s = time.monotonic() - t_sig
    deadline = time.monotonic() + LEFT_WAIT_S
    while alive(marks) and time.monotonic() < deadline:
        time.sleep(0.2)
    left = alive(marks)
    for pid in left:
        os.kill(pid, signal.SIGKILL)
    bad = [ln for ln in text.splitlines() if BAD.search(ln)]
    errors = [ln for ln in text.splitlines() if ERROR.search(ln) and ln not in bad]
    miss = classify(code, how, bad, len(left), text)
    if miss:
        log_dir.mkdir(parents=True, exist_ok=True)
        (log_dir / f'{mode}_{how}_{seed}.log').write_text(text)
    return {'mode': mode, 'how': how, 'seed': seed, 'at_s': round(sent_s, 3),
            'handlers_s': round(seen['handlers_s'], 3) if 'handlers_s' in seen else None,
            'code': code, 'exit_s': round(exit_s, 2), 'left': len(left), 'bad': bad[:4],
            'errors': errors[:2], 'where': where(text),
            'miss': miss, 'clean': not miss}


def main(argv: list[str] | None = None) -> int:
    """Run the trials; one JSON line each on stdout (and ``--out``)."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--mode', choices=sorted(MODES), default='default')
    parser.add_argument('--signals', default=','.join(SIGNALS))
    parser.add_argument('-n', type=int, default=20, help='trials per signal')
    parser.add_argument('--seed', type=int, default=31000)
    parser.add_argument('--latest-s', type=float, default=8.0)
    parser.add_argument('--budget-s', type=float, default=float('inf'),
                        help='start no trial after this many seconds')
    parser.add_argument('--out', type=Path)
    parser.add_argument('--log-dir', type=Path, default=Path('launch_trial_logs'))
    args = parser.parse_args(argv)
    marks = node_marks()
    t_end = time.monotonic() + args.budget_s
    for k, how in enumerate(SIGNALS):
        if how not in args.signals.split(','):
            continue
        for i in range(args.n):
            if time.monotonic() > t_end:
                return 0
            row = trial(args.seed + 100 * k + i, how, args.mode, args.latest_s, marks,
                        args.log_dir)
            line = json.dumps(row)
            print(line, flush=True)
            if args.out is not None:
                with args.out.open('a', encoding='utf-8') as f:
                    f.write(line + '\n')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
