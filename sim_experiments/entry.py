"""Console-script entry point of the ``dobhsmic`` command (``setup.py``).

The stop handlers (:func:`dobhsmic.stop.install`) are in place before the imports, so that
``dobhsmic run`` and ``dobhsmic record`` stop cleanly on SIGINT/SIGTERM at any moment (their
own handlers take over the request). The other subcommands stop by ``KeyboardInterrupt``
as before: their Python defaults come back (a signal already received is re-delivered).
"""

from __future__ import annotations

import sys

from dobhsmic import stop

FLAG_COMMANDS = ('run', 'record')
"""Subcommands that stop on the flag (an orderly shutdown of processes or a bag)."""


def main() -> int:
    """The ``dobhsmic`` executable."""
    stop.install()
    argv = sys.argv[1:]
    if not (argv and argv[0] in FLAG_COMMANDS):
        stop.restore_defaults()
    from sim_experiments.cli import main as cli_main
    return cli_main(argv)
