"""A single updating terminal line for long runs: sim time, percent and realtime factor."""

from __future__ import annotations

import sys
import time
from typing import Any


class Progress:
    """A single updating terminal line: sim time, percent and realtime factor.

    Quiet when the stream is not a terminal (or ``enabled`` is false).

    Args:
        label: Prefix of the line.
        total_s: Simulated time of the whole run.
        enabled: Show anything at all.
        stream: Where to write (default ``sys.stderr``).
    """

    def __init__(self, label: str, total_s: float, enabled: bool = True,
                 stream: Any = None) -> None:
        self._time = time.perf_counter
        self._stream = sys.stderr if stream is None else stream
        isatty = getattr(self._stream, 'isatty', None)
        self.enabled = bool(enabled and isatty is not None and isatty())
        self.label = label
        self.total_s = max(total_s, 1e-9)
        self._start = self._time()
        self._last = -1.0

    def update(self, t_s: float, *, force: bool = False) -> None:
        """Redraw the line (at most 5 times a second unless ``force``)."""
        if not self.enabled:
            return
        now = self._time()
        if not force and now - self._last < 0.2:
            return
        self._last = now
        wall = max(now - self._start, 1e-9)
        pct = 100.0 * min(max(t_s / self.total_s, 0.0), 1.0)
        self._stream.write(f'\r{self.label}: t = {t_s:6.2f} / {self.total_s:.2f} s '
                           f'{pct:5.1f} %  realtime x{t_s / wall:5.2f}   ')
        self._stream.flush()

    def close(self, t_s: float) -> None:
        """Draw the final state and end the line."""
        if self.enabled:
            self.update(t_s, force=True)
            self._stream.write('\n')
            self._stream.flush()
