"""``dobhsmic run``: alias of :mod:`dobhsmic.tools.bringup` (the CLI dispatches by name)."""

from __future__ import annotations

import sys

from dobhsmic.tools.bringup import main

__all__ = ['main']

if __name__ == '__main__':
    sys.exit(main())
