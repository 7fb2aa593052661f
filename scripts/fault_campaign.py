#!/usr/bin/env python3
"""Run the real-time fault campaign of issue 10 and print its table.

Usage::

    python scripts/fault_campaign.py [--hogs 2] [--isolated] [--faults hold_1s,missed_sample]
        [--set hsmic_controller.PARAM:=VALUE ...] [--json out.json] [--logs]

``--isolated`` runs each fault in a fresh bring-up; ``--hogs N`` starts N CPU-bound
processes beside the nodes; ``--logs`` prints the controller's log lines of each window.
The machine is shared: repeat a run and report the spread.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
import signal
import sys

import yaml

from sim_experiments.fault_campaign import FAULTS, CampaignSettings, markdown_table, run_campaign


def _overrides(items: list[str]) -> dict[str, dict[str, object]]:
    out: dict[str, dict[str, object]] = {}
    for item in items:
        key, _, text = item.partition(':=')
        node, _, name = key.partition('.')
        out.setdefault(node, {})[name] = yaml.safe_load(text)
    return out


def main(argv: list[str] | None = None) -> int:
    """Entry point."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n', 1)[0])
    parser.add_argument('--hogs', type=int, default=0)
    parser.add_argument('--isolated', action='store_true')
    parser.add_argument('--rt', type=int, default=0, metavar='PRIORITY',
                        help='run the nodes under SCHED_FIFO at this priority (root)')
    parser.add_argument('--faults', default='', help='comma-separated case names')
    parser.add_argument('--set', dest='sets', action='append', default=[],
                        metavar='NODE.PARAM:=VALUE')
    parser.add_argument('--json', default='')
    parser.add_argument('--npz', default='', help='save the recordings (arrays) here')
    parser.add_argument('--logs', action='store_true')
    parser.add_argument('--verbose', action='store_true', help='forward node logs')
    args = parser.parse_args(argv)
    # SIGTERM (timeout, kill) unwinds like Ctrl-C: the session stops its nodes and hogs.
    signal.signal(signal.SIGTERM, lambda *_: sys.exit(128 + signal.SIGTERM))
    names = [n for n in args.faults.split(',') if n]
    by_name = {f.name: f for f in FAULTS}
    unknown = [n for n in names if n not in by_name]
    if unknown:
        parser.error(f'--faults: expected names among {list(by_name)}, got {unknown}')
    faults = [by_name[n] for n in names] if names else list(FAULTS)
    settings = CampaignSettings(cpu_hogs=args.hogs, rt_priority=args.rt,
                                overrides=_overrides(args.sets))
    result = run_campaign(settings, faults, isolated=args.isolated,
                          output=sys.stderr if args.verbose else None)
    print(markdown_table(result))
    if args.logs:
        for case in result.cases:
            print(f'--- {case.name}')
            for line in case.logs:
                if '[servo_bridge]' not in line or 'inject' in line:
                    print('   ', line[:220])
    if args.npz:
        import numpy as np

        arrays = {f'{k}_{i}': v for i, rec in enumerate(result.recordings)
                  for k, v in rec.arrays().items()}
        np.savez_compressed(args.npz, **arrays)
    if args.json:
        Path(args.json).write_text(json.dumps(result.to_dict(), indent=1) + '\n')
    print(f'exit codes: {result.exit_codes}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
