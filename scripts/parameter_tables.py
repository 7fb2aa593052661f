"""Write the README's parameter tables from the node schemas (``<node>_parameters.yaml``).

Usage::

    python scripts/parameter_tables.py            # rewrite the marked block of README.md
    python scripts/parameter_tables.py --check    # exit 1 when README.md differs

The block between :data:`BEGIN` and :data:`END` in README.md is generated; everything else
in the README is left alone. ``test/test_parameter_tables.py`` fails when it drifts.
"""

from __future__ import annotations

import argparse
from pathlib import Path
import sys

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from dobhsmic.core.builder import ControllerSettings, ObserverSettings  # noqa: E402
from dobhsmic.core.settings import defaults  # noqa: E402
from dobhsmic.nodes.parameters import load_schema, markdown_table  # noqa: E402

BEGIN = ('<!-- BEGIN parameter tables: generated from the *_parameters.yaml schemas by '
         'scripts/parameter_tables.py, do not edit -->')
END = '<!-- END parameter tables -->'
NODES = (
    ('hsmic_controller', ROOT / 'dobhsmic' / 'nodes' / 'hsmic_controller_parameters.yaml',
     ControllerSettings),
    ('disturbance_observer',
     ROOT / 'dobhsmic' / 'nodes' / 'disturbance_observer_parameters.yaml', ObserverSettings),
    ('servo_bridge', ROOT / 'sim_bridge' / 'servo_bridge_parameters.yaml', None),
)


def render() -> str:
    """The generated block, markers included."""
    parts = [BEGIN]
    for node, path, settings in NODES:
        schema = load_schema(path, defaults(settings) if settings is not None else None)
        name = f'dobhsmic.core.builder.{settings.__name__}' if settings is not None else ''
        parts += ['', f'### `{node}` ({path.relative_to(ROOT)})', '',
                  markdown_table(schema, name)]
    parts += ['', END]
    return '\n'.join(parts)


def updated(readme: str) -> str:
    """``readme`` with its marked block replaced by :func:`render`.

    Raises:
        ValueError: When the markers are missing.
    """
    start, end = readme.find(BEGIN), readme.find(END)
    if start < 0 or end < start:
        raise ValueError(f'README.md: expected the markers {BEGIN!r} ... {END!r}, got none')
    return readme[:start] + render() + readme[end + len(END):]


def main(argv: list[str] | None = None) -> int:
    """Rewrite README.md (or check it with ``--check``); returns the exit code."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--check', action='store_true', help='only report a difference')
    parser.add_argument('--readme', type=Path, default=ROOT / 'README.md')
    args = parser.parse_args(argv)
    text = args.readme.read_text(encoding='utf-8')
    new = updated(text)
    if args.check:
        if new != text:
            print(f'{args.readme}: parameter tables out of date; run '
                  'python scripts/parameter_tables.py', file=sys.stderr)
            return 1
        return 0
    if new != text:
        args.readme.write_text(new, encoding='utf-8')
    return 0


if __name__ == '__main__':
    sys.exit(main())
