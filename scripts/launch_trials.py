"""Stop ``ros2 launch dobhsmic sim.launch.py`` at random moments and classify every miss.

Needs the real ``ros2`` (not in CI: ``launch`` is not on PyPI) and a colcon workspace with
dobhsmic sourced (``COLCON_PREFIX_PATH``)::

    python3 scripts/launch_trials.py --mode default -n 20 --out trials.jsonl

Signals: ``ctrl-c`` (SIGINT to the process group, as a terminal does), ``sigint`` and
``sigterm`` (to the ``ros2`` pid), each at a seeded uniform moment in [0, ``--latest-s``]
after the start. A trial is clean when ``ros2 launch`` exits 0 (SIGTERM: ``ros2 launch``
exits by the signal by design upstream; its code is recorded), no output line is a
traceback, FATAL or error line, and no node process is alive 10 s after the exit. Each trial
also records when ``ros2 launch`` printed its first ``[launch]`` line (``launch_s``: its
LaunchService exists, its SIGINT handling follows within milliseconds; before it ``ros2`` is
still importing and loading its plugins, an upstream window), where a traceback was hit
(``where``) and the class of a miss. One JSON line per trial; the log of a miss is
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


def describe(pid: int) -> str:
    """A left-over process: its executable, state, parent, signal masks and stack top."""
    try:
        cmd = Path(f'/proc/{pid}/cmdline').read_bytes().split(b'\0')
        status = dict(ln.split(':', 1) for ln in Path(f'/proc/{pid}/status').read_text()
                      .splitlines() if ':' in ln)
        wchan = Path(f'/proc/{pid}/wchan').read_text()
        tasks = sorted(Path(f'/proc/{pid}/task').iterdir())
        stacks = {Path(t / 'stack').read_text().split('\n')[0].split(' ')[-1] for t in tasks}
    except OSError:
        return f'{pid} gone'
    name = ' '.join(os.path.basename(c.decode()) for c in cmd[:3])
    fields = ' '.join(f'{k}={status.get(k, "").strip()}'
                      for k in ('State', 'PPid', 'SigBlk', 'SigCgt', 'SigPnd', 'ShdPnd'))
    return f'{pid} {name} {fields} wchan={wchan} threads={len(tasks)} stacks={sorted(stacks)}'


def read_lines(stream: Any, t0: float, out: list[tuple[float, str]]) -> None:
    """Collect ``(seconds since t0, line)`` from ``stream`` until it closes."""
    for line in stream:
        out.append((time.monotonic() - t0, line.rstrip('\n')))


def where(text: str) -> str:
    """The first frames of the first traceback below the entry script (where it was hit)."""
    lines = text.splitlines()
    if 'Traceback (most recent call last):' not in lines:
        return ''
    start = lines.index('Traceback (most recent call last):')
    frames = [ln.strip() for ln in lines[start + 1:] if ln.strip().startswith('File ')]
    return ' > '.join(f.split('site-packages/')[-1] for f in frames[1:3])


def classify(code: int | None, how: str, bad: list[str], left: int, text: str) -> str:
    """The class of a trial ('' when clean).

    ``ros2-*``: the signal came before ``ros2 launch`` printed its first ``[launch]`` line
    (the upstream window: ``-interpreter`` the interpreter's start-up and site hooks,
    ``-imports`` the ``ros2`` script's imports and ros2cli's plugin loading (a
    ``KeyboardInterrupt`` traceback), ``-main`` inside ros2launch's main (ros2cli catches the
    ``KeyboardInterrupt``: exit 2)).
    """
    before_launch = '[launch]' not in text
    if before_launch and code != 0 and how != 'sigterm':
        if 'init_import_site' in text or not text.strip():
            return 'ros2-interpreter'
        if 'Traceback' in text:
            return 'ros2-imports'
        return 'ros2-main' if code == signal.SIGINT else f'ros2-exit-{code}'
    if any('exit code 255' in ln for ln in bad) and 'Unknown child process pid' in text:
        return 'launch-reaper-race'  # asyncio's watcher lost the exit status to a poll()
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
    lines: list[tuple[float, str]] = []
    reader = threading.Thread(target=read_lines, args=(proc.stdout, t0, lines), daemon=True)
    reader.start()
    time.sleep(max(0.0, at_s - (time.monotonic() - t0)))
    sent_s = time.monotonic() - t0
    if how == 'ctrl-c':
        os.killpg(proc.pid, signal.SIGINT)
    else:
        proc.send_signal(signal.SIGINT if how == 'sigint' else signal.SIGTERM)
    t_sig = time.monotonic()
    try:
        code: int | None = proc.wait(timeout=30)
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)
        code = None
        proc.wait()
    reader.join(5.0)
    text = '\n'.join(line for _, line in lines)
    launch_s = next((t for t, line in lines if '[launch]' in line), None)
    exit_s = time.monotonic() - t_sig
    deadline = time.monotonic() + LEFT_WAIT_S
    while alive(marks) and time.monotonic() < deadline:
        time.sleep(0.2)
    left = alive(marks)
    left_info = [describe(pid) for pid in left]
    for pid in left:
        os.kill(pid, signal.SIGKILL)
    bad = [ln for ln in text.splitlines() if BAD.search(ln)]
    errors = [ln for ln in text.splitlines() if ERROR.search(ln) and ln not in bad]
    miss = classify(code, how, bad, len(left), text)
    if miss:
        log_dir.mkdir(parents=True, exist_ok=True)
        (log_dir / f'{mode}_{how}_{seed}.log').write_text(text)
    return {'mode': mode, 'how': how, 'seed': seed, 'at_s': round(sent_s, 3),
            'launch_s': None if launch_s is None else round(launch_s, 3),
            'code': code, 'exit_s': round(exit_s, 2), 'left': len(left),
            'left_info': left_info, 'bad': bad[:4],
            'errors': errors[:2], 'where': where(text),
            'miss': miss, 'clean': not miss}


def reclassify(row: dict[str, Any], log_dir: Path) -> str:
    """The class of a stored trial by the current :func:`classify` (its log, if kept)."""
    if not row['miss']:
        return ''
    log = log_dir / f'{row["mode"]}_{row["how"]}_{row["seed"]}.log'
    text = log.read_text() if log.exists() else ''
    return classify(row['code'], row['how'], row['bad'], row['left'], text)


def summary(rows: list[dict[str, Any]], log_dir: Path) -> str:
    """Clean/N per mode and signal with the miss classes, and the upstream window."""
    for row in rows:
        row['miss'] = reclassify(row, log_dir)
    out = []
    for mode in MODES:
        for how in SIGNALS:
            sel = [r for r in rows if r['mode'] == mode and r['how'] == how]
            if not sel:
                continue
            misses: dict[str, int] = {}
            for r in sel:
                if r['miss']:
                    misses[r['miss']] = misses.get(r['miss'], 0) + 1
            out.append(f'{mode} {how}: {sum(r["clean"] for r in sel)}/{len(sel)} clean '
                       f'{misses or ""}')
    window = sorted(r['launch_s'] for r in rows if r.get('launch_s') is not None)
    if window:
        out.append(f'first [launch] line at {window[0]:.2f}-{window[-1]:.2f} s '
                   f'(median {window[len(window) // 2]:.2f} s, {len(window)} runs)')
    return '\n'.join(out)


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
    parser.add_argument('--out', type=Path, help='JSON lines, appended; trials already in it '
                        'are skipped (a series in chunks)')
    parser.add_argument('--log-dir', type=Path, default=Path('launch_trial_logs'))
    parser.add_argument('--summary', action='store_true', help='print the table of --out')
    args = parser.parse_args(argv)
    if args.summary:
        print(summary([json.loads(ln) for ln in args.out.read_text().splitlines() if ln],
                      args.log_dir))
        return 0
    marks = node_marks()
    done = set()
    if args.out is not None and args.out.exists():
        rows = [json.loads(ln) for ln in args.out.read_text().splitlines() if ln.strip()]
        done = {(r['mode'], r['how'], r['seed']) for r in rows}
    t_end = time.monotonic() + args.budget_s
    for k, how in enumerate(SIGNALS):
        if how not in args.signals.split(','):
            continue
        for i in range(args.n):
            seed = args.seed + 100 * k + i
            if (args.mode, how, seed) in done:
                continue
            if time.monotonic() > t_end:
                return 0
            row = trial(seed, how, args.mode, args.latest_s, marks,
                        args.log_dir)
            line = json.dumps(row)
            print(line, flush=True)
            if args.out is not None:
                with args.out.open('a', encoding='utf-8') as f:
                    f.write(line + '\n')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
