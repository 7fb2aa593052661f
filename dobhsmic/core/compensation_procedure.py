"""The paper's iterative compensation (section 6.2.4, steps 1-3) on any robot.

One loop, whoever runs the contact pass: the simulation harness (its in-process experiment
runner) or a robot driver over ROS (:mod:`dobhsmic.core.contact_pass` on a
:class:`dobhsmic.core.identification.robot_interface.JointRobot`, the observer node's wrench
and an F/T sensor over topics, :mod:`dobhsmic.tools.compensate`).

1. **run**: the planned contact path with the observer-fed force controller (the paper:
   HSMIC at -10 N) and the current table loaded into the observer (none in the first run);
   the :class:`ContactRunner` records joint positions, the observer's wrench, the F/T
   sensor's wrench (in tool0, eq. 12) and the tool position;
2. **correct** (offline): ``delta_tau(q) = J(q)^T (F_observer - F_sensor_filtered)`` with the
   sensor zero-phase filtered (:func:`dobhsmic.core.metrics.filtered_sensor`, DESIGN.md
   section 9), averaged in ``bins`` bins along the path coordinate (noise), from
   ``settle_s`` after the pass start on (before that the observer has not converged and its
   error says nothing about the model);
3. **accumulate**: ``new(q_i) = old(q_i) + gain * delta_tau_i`` on the bin centres
   (:meth:`TorqueCompensation.accumulate`), handed to ``on_table`` (write the file, load it
   into the observer: the node's ``compensation_file`` parameter is hot-reloadable).

The F/T sensor is used offline only: the controller of every pass is fed by the observer.
Sign: the residual converges to ``tau_ext + model_error - tau_comp``
(:mod:`dobhsmic.core.observer`), so adding ``J^T (F_obs - F_sensor)`` moves the estimate
onto the sensor.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np
from numpy.typing import NDArray

from dobhsmic.core.dynamics import RobotDynamics
from dobhsmic.core.errors import ConfigError, as_float, require
from dobhsmic.core.metrics import filtered_sensor
from dobhsmic.core.observer import TorqueCompensation, compensation_increment

Array = NDArray[np.float64]
TableSink = Callable[[TorqueCompensation, int], None]
"""``on_table(table, iteration)``: called after each accumulation (write, hot-load)."""


@dataclass(frozen=True)
class CompensationSettings:
    """Settings of :func:`run_iterative_compensation` (defaults: the exp4 scenario's).

    Attributes:
        iterations: Corrections N (>= 0); N + 1 passes are run (the last with the final
            table: the "with compensation" result).
        bins: Bins along the path the correction is averaged in (>= 2).
        gain: Fraction of each correction accumulated, (0, 1].
        settle_s: Samples before this time after the pass start are not used, s.
    """

    iterations: int = 8
    bins: int = 150
    gain: float = 1.0
    settle_s: float = 2.0

    def __post_init__(self) -> None:
        require(isinstance(self.iterations, int) and 0 <= self.iterations <= 50, ConfigError,
                f'compensation.iterations: expected an integer 0..50, got {self.iterations!r}')
        require(isinstance(self.bins, int) and self.bins >= 2, ConfigError,
                f'compensation.bins: expected an integer >= 2, got {self.bins!r}')
        gain = as_float('compensation.gain', self.gain, positive=True)
        require(gain <= 1.0, ConfigError,
                f'compensation.gain: expected 0 < value <= 1, got {gain}')
        as_float('compensation.settle_s', self.settle_s, non_negative=True)


@dataclass
class ContactRecording:
    """What one contact pass hands to the correction (N samples, the pass's time base).

    Attributes:
        t_s: Sample times since the pass start (N,), s.
        q_rad: Measured joint positions (N, n), rad.
        wrench_observer_tool0: The observer's wrench (N, 6), N and N m, tool0.
        wrench_sensor_tool0: The F/T sensor's wrench in tool0, unfiltered (N, 6).
        tool_position_m: Tool0 origin in the base frame, nominal FK (N, 3), m.
        metrics: Figures of the pass (the runner's, free form; e.g. force errors).
        result: The runner's own result object (the harness keeps its run), or None.
    """

    t_s: Array
    q_rad: Array
    wrench_observer_tool0: Array
    wrench_sensor_tool0: Array
    tool_position_m: Array
    metrics: dict[str, Any] = field(default_factory=dict)
    result: Any = None


class ContactRunner(Protocol):
    """Runs the planned contact pass once with the observer holding ``table``."""

    def run_pass(self, iteration: int, table: TorqueCompensation | None) -> ContactRecording:
        """Run pass ``iteration`` (0: no table) and return its recording."""
        ...


@dataclass
class CompensationOutcome:
    """What :func:`run_iterative_compensation` hands back.

    Attributes:
        table: The final table (None when no correction was made and none was given).
        passes: The recording of every pass, in order.
        history: One row per pass: ``iteration`` and the pass's ``metrics``.
    """

    table: TorqueCompensation | None
    passes: list[ContactRecording] = field(default_factory=list)
    history: list[dict[str, Any]] = field(default_factory=list)


def path_coordinate(position_m: Array) -> Array:
    """Distance travelled along a sampled tool path (N, 3) -> (N,), m."""
    steps = np.linalg.norm(np.diff(np.asarray(position_m, dtype=np.float64), axis=0), axis=1)
    return np.concatenate([[0.0], np.cumsum(steps)])


def binned_increment(dynamics: RobotDynamics, t_s: Array, q: Array,
                     wrench_observer_tool0: Array, wrench_sensor_filtered_tool0: Array,
                     path_s: Array, bins: int, settle_s: float) -> tuple[Array, Array]:
    """Bin-averaged ``J^T (F_obs - F_sensor)`` along the path (step 2).

    Args:
        dynamics: The observer's (nominal) model.
        t_s: Sample times since the pass start (N,), s.
        q: Joint positions (N, n), rad.
        wrench_observer_tool0: Observer wrenches (N, 6).
        wrench_sensor_filtered_tool0: Filtered sensor wrenches in tool0 (N, 6).
        path_s: Path coordinate of each sample (N,), e.g. the distance travelled, m.
        bins: Number of bins over the used part of the path.
        settle_s: Samples before this time are not used, s.

    Returns:
        ``(q_bins (M, n), delta_tau_bins (M, n))`` for the non-empty bins, in path order.

    Raises:
        ConfigError: When fewer than two samples are left after ``settle_s``.
    """
    use = t_s >= settle_s
    require(int(np.count_nonzero(use)) >= 2, ConfigError,
            f'compensation: expected samples after {settle_s} s, got none')
    s = path_s[use]
    edges = np.linspace(float(s.min()), float(s.max()) + 1e-12, bins + 1)
    idx = np.clip(np.searchsorted(edges, s, side='right') - 1, 0, bins - 1)
    q_use = q[use]
    obs = wrench_observer_tool0[use]
    sen = wrench_sensor_filtered_tool0[use]
    q_bins: list[Array] = []
    w_obs: list[Array] = []
    w_sen: list[Array] = []
    for b in range(bins):
        sel = idx == b
        if not np.any(sel):
            continue
        q_bins.append(q_use[sel].mean(axis=0))
        w_obs.append(obs[sel].mean(axis=0))
        w_sen.append(sen[sel].mean(axis=0))
    qb = np.array(q_bins)
    # Consecutive bins must be distinct joint-space points for the polyline lookup.
    keep = np.concatenate([[True], np.linalg.norm(np.diff(qb, axis=0), axis=1) > 1e-9])
    qb = qb[keep]
    delta = compensation_increment(dynamics, qb, np.array(w_obs)[keep], np.array(w_sen)[keep])
    return qb, np.asarray(delta, dtype=np.float64)


def correction(dynamics: RobotDynamics, recording: ContactRecording,
               settings: CompensationSettings) -> tuple[Array, Array]:
    """Steps 2 of one pass: the bin centres and the gain-scaled torque increments."""
    sensor = filtered_sensor(recording.t_s, recording.wrench_sensor_tool0)
    qb, delta = binned_increment(
        dynamics, recording.t_s, recording.q_rad, recording.wrench_observer_tool0, sensor,
        path_coordinate(recording.tool_position_m), settings.bins, settings.settle_s)
    return qb, settings.gain * delta


def accumulate(table: TorqueCompensation | None, q_bins: Array,
               delta_nm: Array) -> TorqueCompensation:
    """Step 3: the first table, or ``table`` plus the increments on the new bins."""
    return TorqueCompensation(q_bins, delta_nm) if table is None else \
        table.accumulate(q_bins, delta_nm)


def run_iterative_compensation(runner: ContactRunner, dynamics: RobotDynamics,
                               settings: CompensationSettings | None = None, *,
                               initial: TorqueCompensation | None = None,
                               on_table: TableSink | None = None) -> CompensationOutcome:
    """Passes and corrections (module docstring): N corrections, N + 1 passes.

    Args:
        runner: Runs one contact pass with a table.
        dynamics: The observer's nominal model (the Jacobian of step 2).
        settings: Iterations, bins, gain, settle time.
        initial: Table of the first pass (e.g. the free-space calibration), None for none.
        on_table: Called with each new table and its iteration (write it, load it).

    Returns:
        The final table and every pass.
    """
    settings = settings or CompensationSettings()
    outcome = CompensationOutcome(initial)
    table = initial
    for it in range(settings.iterations + 1):
        recording = runner.run_pass(it, table)
        outcome.passes.append(recording)
        outcome.history.append({'iteration': it, 'metrics': dict(recording.metrics)})
        if it == settings.iterations:
            break
        q_bins, delta = correction(dynamics, recording, settings)
        table = accumulate(table, q_bins, delta)
        outcome.table = table
        if on_table is not None:
            on_table(table, it + 1)
    return outcome
