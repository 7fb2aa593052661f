"""``dobhsmic bag repair|info BAG``: recover or inspect a rosbag2 MCAP bag.

- ``repair``: the ``ros2 bag reindex`` equivalent for a bag whose writer died (SIGKILL, power
  loss, a crash): keeps every whole chunk, rebuilds the MCAP summary and ``metadata.yaml``
  (:mod:`dobhsmic.tools.bag_repair`). A complete bag is left as it is.
- ``info``: messages per topic, duration and whether the file is complete, read from the MCAP
  records themselves (works on an unrepaired bag too, without changing it).
"""

from __future__ import annotations

import argparse
import sys

from dobhsmic.tools.bag_repair import RepairReport, find_mcap_file, repair_bag, scan_mcap
from dobhsmic.tools.bag_writer import BagError


def format_counts(messages: dict[str, int], duration_s: float) -> list[str]:
    """Lines ``TOPIC: N messages`` and the total, as the recorder prints them."""
    lines = [f'{topic}: {n} messages' for topic, n in messages.items()]
    lines.append(f'total: {sum(messages.values())} messages over {duration_s:.3f} s')
    return lines


def describe_repair(report: RepairReport) -> list[str]:
    """Human-readable lines of a repair."""
    if report.was_complete:
        head = f'{report.file}: complete, nothing to repair'
    else:
        head = (f'{report.file}: repaired (summary and footer rebuilt, {report.chunks} chunks '
                f'kept, {report.cut_bytes} bytes of an unfinished record removed)')
    lines = [head]
    lines += [f'  stopped at: {p}' for p in report.problems]
    if report.wrote_metadata:
        lines.append(f'  wrote {report.file.parent / "metadata.yaml"}')
    return lines + format_counts(report.messages, report.duration_s)


def main(argv: list[str] | None = None) -> int:
    """Entry point of ``dobhsmic bag``."""
    parser = argparse.ArgumentParser(prog='dobhsmic bag',
                                     description='Recover or inspect a rosbag2 MCAP bag.')
    sub = parser.add_subparsers(dest='command', required=True)
    rep = sub.add_parser('repair', help='rebuild the summary and metadata.yaml of a bag whose '
                         'writer died (like `ros2 bag reindex`)')
    rep.add_argument('bag', help='bag directory (or its .mcap file)')
    rep.add_argument('--rewrite-metadata', action='store_true',
                     help='rebuild metadata.yaml even when the bag is complete')
    info = sub.add_parser('info', help='messages per topic, read from the MCAP records')
    info.add_argument('bag', help='bag directory (or its .mcap file)')
    args = parser.parse_args(sys.argv[1:] if argv is None else argv)
    try:
        if args.command == 'repair':
            lines = describe_repair(repair_bag(args.bag,
                                               rewrite_metadata=args.rewrite_metadata))
        else:
            path = find_mcap_file(args.bag)
            scan = scan_mcap(path)
            state = 'complete' if scan.complete else 'INCOMPLETE (run `dobhsmic bag repair`)'
            duration = max(0, scan.end_ns - scan.start_ns) * 1e-9 if scan.chunks else 0.0
            lines = [f'{path}: {state}, {len(scan.chunks)} chunks']
            lines += [f'  stopped at: {p}' for p in scan.problems]
            lines += format_counts(scan.topic_counts(), duration)
    except (BagError, OSError) as exc:
        print(f'dobhsmic bag {args.command}: {exc}', file=sys.stderr)
        return 1
    print('\n'.join(lines))
    return 0


if __name__ == '__main__':
    sys.exit(main())
