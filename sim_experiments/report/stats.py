"""Statistics over seeds and the number format of the report's tables."""

from __future__ import annotations

from collections.abc import Sequence
import math
from typing import Any

import numpy as np

Results = dict[tuple[Any, ...], dict[str, Any]]
"""Run results by job key ``(experiment, row, ...)``: the report's input."""
Rows = dict[str, dict[str, Any]]
"""Report rows by name (:mod:`sim_experiments.report.rows`)."""

def stat(values: Sequence[float | None]) -> tuple[float, float]:
    """``(mean, worst)`` of the values that are not None or NaN (NaN, NaN if none)."""
    vals = [float(v) for v in values if v is not None and not math.isnan(float(v))]
    if not vals:
        return float('nan'), float('nan')
    return float(np.mean(vals)), float(np.max(vals))


def fmt(x: float | None, digits: int = 2) -> str:
    """``x`` with ``digits`` decimals, ``'-'`` for None or NaN."""
    if x is None or (isinstance(x, float) and math.isnan(x)):
        return '-'
    return f'{x:.{digits}f}'


def pair_values(metrics: Sequence[dict[str, Any]], pair: str, key: str) -> list[float | None]:
    """``metrics[i]['pairs'][pair][key]`` of every run (None where the pair is missing)."""
    out: list[float | None] = []
    for m in metrics:
        p = (m.get('pairs') or {}).get(pair)
        out.append(None if p is None else p[key])
    return out


def settle_worst(m: dict[str, Any], axes: Sequence[str]) -> float | None:
    """The latest observer settle time over ``axes`` (inf when one never settles)."""
    per = m.get('observer_settle_time_per_axis_s') or {}
    vals = [per.get(a) for a in axes]
    if any(v is None for v in vals):
        return math.inf
    return max(float(v) for v in vals if v is not None) if vals else None


def window_mean(m: dict[str, Any]) -> float | None:
    """The exact contact Fz mean over the window of a run, N."""
    value = m.get('contact_fz_window_mean_n')
    return None if value is None else float(value)


def matching(results: dict[tuple[Any, ...], dict[str, Any]], *key: Any) -> list[dict[str, Any]]:
    """The job results whose key starts with ``key`` (in result order)."""
    return [results[k] for k in results if k[:len(key)] == key]
