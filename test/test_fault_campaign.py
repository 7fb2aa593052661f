"""How a fault case is judged (sim_experiments.fault_campaign), on synthetic force traces.

No nodes: the band criterion, its robustness to spikes of a few cycles, the second-excursion
figure and the /diagnostics counter changes are checked on traces with known answers.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from sim_experiments.fault_campaign import back_in_band, counter_changes, slice_medians
from sim_experiments.fault_session import Recording

DT_S = 0.001
SLICE_S = 0.25
BAND_N = 3.0


def _trace(duration_s: float, dev_of_t: object) -> tuple[np.ndarray, np.ndarray]:
    t = np.arange(0.0, duration_s, DT_S)
    return t, np.abs(np.vectorize(dev_of_t)(t))  # type: ignore[call-overload]


def test_back_is_the_first_slice_in_the_band() -> None:
    # 10 N off for the first 0.6 s after the fault, then 1 N: back with the slice at 0.5 s
    # (40 % of it is off, its median is in the band).
    t, dev = _trace(3.0, lambda s: 10.0 if s < 0.6 else 1.0)
    back, drift = back_in_band(slice_medians(t, dev, 0.0, 3.0, SLICE_S), 0.0, BAND_N)
    assert back == pytest.approx(0.5)
    assert drift == pytest.approx(1.0)


def test_spikes_of_a_few_cycles_do_not_count_a_second_excursion_does() -> None:
    spikes = lambda s: 30.0 if (s % 0.5) < 0.02 else 1.0  # noqa: E731 - 20 ms every 0.5 s
    t, dev = _trace(3.0, spikes)
    back, drift = back_in_band(slice_medians(t, dev, 0.0, 3.0, SLICE_S), 0.0, BAND_N)
    assert back == pytest.approx(0.0) and drift == pytest.approx(1.0)
    # Back at once, then lost contact for 0.4 s (40 N off): the drift says so.
    lost = lambda s: 40.0 if 1.5 <= s < 1.9 else 1.0  # noqa: E731
    t, dev = _trace(3.0, lost)
    back, drift = back_in_band(slice_medians(t, dev, 0.0, 3.0, SLICE_S), 0.0, BAND_N)
    assert back == pytest.approx(0.0) and drift == pytest.approx(40.0)


def test_never_back() -> None:
    t, dev = _trace(2.0, lambda s: 5.0)
    back, drift = back_in_band(slice_medians(t, dev, 0.0, 2.0, SLICE_S), 0.0, BAND_N)
    assert back is None and math.isnan(drift)


def test_slices_cover_the_window_and_drop_a_short_tail() -> None:
    t, dev = _trace(2.0, lambda s: s)
    starts = [s for s, _ in slice_medians(t, dev, 0.5, 1.6, SLICE_S)]
    # 0.5, 0.75, 1.0, 1.25 full; 1.5-1.6 is 0.1 s < half a slice: left out.
    assert starts == pytest.approx([0.5, 0.75, 1.0, 1.25])


def test_counter_changes_from_the_last_status_before_the_window() -> None:
    rec = Recording()
    for wall, value in ((0.5, 1.0), (1.5, 4.0), (2.5, 9.0), (3.5, 20.0)):
        rec.diagnostics.append((wall, 'node: loop', 0, 'ok',
                                {'drops': str(value), 'label': 'active'}))
    changes = counter_changes(rec, 1.6, 3.0)
    assert changes == {'node: loop/drops': pytest.approx(9.0 - 4.0)}  # text values skipped
