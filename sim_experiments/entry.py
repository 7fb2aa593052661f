"""Console-script entry point of the ``dobhsmic`` command (``setup.py``).

The stop handlers (:func:`dobhsmic.stop.install`) are in place before the imports, so that
``dobhsmic run`` and ``dobhsmic record`` stop cleanly on SIGINT/SIGTERM at any moment (exit
0 during the imports; then their own handlers take over; ignored once they are done). The
other subcommands stop by ``KeyboardInterrupt`` as before: their Python defaults come back
(a signal already received is re-delivered).
"""

from __future__ import annotations

import sys

from dobhsmic import stop

FLAG_COMMANDS = ('run', 'record')
"""Subcommands that stop on the flag (an orderly shutdown of processes or a bag)."""


def main() -> int:
    """The ``dobhsmic`` executable."""
    stop.install(immediate=True)
    argv = sys.argv[1:]
    if not (argv and argv[0] in FLAG_COMMANDS):
        stop.restore_defaults()
        from sim_experiments.cli import main as cli_main
        return cli_main(argv)
    from sim_experiments.cli import main as cli_main
    try:
        return cli_main(argv)
    finally:
        stop.ignore_further()
