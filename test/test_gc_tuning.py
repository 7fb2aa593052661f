"""The collector settings of the node processes (dobhsmic.nodes.gc_tuning)."""

from __future__ import annotations

from collections.abc import Iterator
import gc
import re

import pytest

from dobhsmic.nodes.gc_tuning import GC_THRESHOLDS, GcPauses, settle_gc


class _Clock:
    def __init__(self) -> None:
        self.now_s = 0.0

    def __call__(self) -> float:
        return self.now_s


@pytest.fixture
def restored_gc() -> Iterator[None]:
    thresholds = gc.get_threshold()
    callbacks = list(gc.callbacks)
    yield
    gc.callbacks[:] = callbacks
    gc.unfreeze()
    gc.set_threshold(*thresholds)


def test_pauses_counted_per_generation_and_a_long_one_reported() -> None:
    clock, lines = _Clock(), list[str]()
    pauses = GcPauses(lines.append, warn_s=0.005, clock=clock)
    for gen, pause_s in [(0, 0.0002), (0, 0.001), (2, 0.030)]:
        pauses('start', {'generation': gen})
        clock.now_s += pause_s
        pauses('stop', {'generation': gen})
    assert pauses.collections == [2, 0, 1]
    assert pauses.max_pause_s[0] == pytest.approx(0.001, abs=1e-12)
    assert pauses.max_pause_s[2] == pytest.approx(0.030, abs=1e-12)
    assert pauses.slow == 1 and len(lines) == 1
    assert 'generation-2' in lines[0] and '30.0 ms' in lines[0]
    assert 'gen0 2 (max 1.0 ms)' in pauses.summary()


def test_settle_freezes_the_start_up_heap_and_release_undoes_it(restored_gc: None) -> None:
    previous = gc.get_threshold()
    keep = [[k] for k in range(1000)]  # start-up objects that stay alive
    lines: list[str] = []
    pauses = settle_gc(lines.append)
    assert gc.get_freeze_count() >= len(keep)
    assert gc.get_threshold() == GC_THRESHOLDS
    assert pauses in gc.callbacks
    assert len(lines) == 1
    frozen = re.match(r'gc: (\d+) start-up objects frozen', lines[0])
    assert frozen is not None and int(frozen.group(1)) >= len(keep)
    # A full collection no longer traverses the frozen objects, and is seen by the monitor.
    gc.collect()
    assert pauses.collections[2] == 1
    pauses.release()
    assert gc.get_freeze_count() == 0
    assert gc.get_threshold() == previous
    assert pauses not in gc.callbacks
