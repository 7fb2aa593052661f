"""The outcome of one in-process run (:func:`sim_experiments.runner.run_experiment`)."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from numpy.typing import NDArray

from sim_experiments.scenario import Scenario


@dataclass
class RunResult:
    """Outcome of :func:`sim_experiments.runner.run_experiment`.

    Attributes:
        scenario: The scenario that ran.
        metrics: The ``metrics.json`` dictionary (DESIGN.md section 9).
        series: Every recorded signal, one row per 1 ms cycle (see
            :func:`sim_experiments.runner.run_experiment`).
        motion_end_s: End of the motion (= end of the metrics window).
        out_dir: Output directory (None when nothing was written).
        files: Written files by role (``metrics``, ``bag``, ``series``, plots).
    """

    scenario: Scenario
    metrics: dict[str, Any]
    series: dict[str, NDArray[Any]]
    motion_end_s: float
    out_dir: Path | None = None
    files: dict[str, Path] = field(default_factory=dict)
