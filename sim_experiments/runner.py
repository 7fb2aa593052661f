"""In-process scenario runner: the paper's experiments without ROS (``dobhsmic experiment``).

:func:`run_experiment` runs a :class:`sim_experiments.scenario.Scenario`. Every 1 ms
control cycle ``k`` does exactly what the lockstep ROS run does across its three nodes, in
the same order, so both agree sample by sample:

1. ``signals_k``: the simulator's signals after cycle ``k`` (``k = 0``: the initial state);
2. ``observer.update(q, dq, tau)`` (the momentum observer on the nominal model);
3. ``wrench_k``: the observer's estimate, or the F/T sensor through ``FtSensorAdapter``;
4. ``ForceControlPipeline.step(t, q, dq, wrench_k)`` -> ``command_k``;
5. ``sim.step(command_k)`` -> ``signals_{k+1}``.

Time ``t = 0`` is the start of the motion (and of the observer); the controller engages
``timing.engage_delay_s`` later, its adjustment is ramped for ``timing.ramp_s`` and the
metrics window runs from ``timing.window_start_s`` to the end of the motion.

Outputs in ``out_dir`` (:mod:`sim_experiments.outputs`): ``metrics.json`` (DESIGN.md
section 9), ``run.mcap`` (rosbag2 MCAP with the topics of the ROS run), ``series.npz``
(every recorded signal) and PNG plots.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
import time
from typing import Any

import numpy as np
from numpy.typing import NDArray

from dobhsmic.core.builder import (
    ControllerSettings,
    build_dynamics,
    build_observer,
    build_pipeline,
    build_trajectory,
)
from dobhsmic.core.config import CONTROL_DT_S
from dobhsmic.core.errors import ConfigError, require
from dobhsmic.core.supervisor import PHASE_CODES, REASON_CODES
from sim_bridge.scene import build_sim_world, start_configuration
from sim_experiments.models import (
    COMPENSATION_KINDS,
    controller_settings,
    load_compensation,
    observer_gain_label,
    observer_gains,
    observer_settings,
    observer_variant,
)
from sim_experiments.outputs import write_outputs
from sim_experiments.planned_path import PlannedPath, record_planning_path
from sim_experiments.plots import AXIS_NAMES
from sim_experiments.progress import Progress
from sim_experiments.result import RunResult
from sim_experiments.scenario import Scenario
from sim_experiments.world import scenario_profile

Array = NDArray[np.float64]

SERIES_JOINTS = ('q', 'dq', 'tau', 'q_true', 'observer_r', 'tau_compensation', 'command')
"""The recorded series with one column per joint (one row per cycle)."""
SERIES_6 = ('observer_wrench', 'naive_wrench', 'ft_raw', 'sensor_tool0', 'contact_tool0', 's',
            'z')
"""The recorded series with 6 columns (wrenches, twists; one row per cycle)."""


@dataclass
class _Compensation:
    """The observer's torque compensation of a run and how the labels name it."""

    table: Any
    kind: str
    iterations: int | None
    calibration_info: dict[str, Any] | None = None


def _reseed_noise(sim: Any, noise_seed: int) -> None:
    """Restart the simulator's noise streams from ``noise_seed``, keeping its ripple phases.

    The ripple phase is a property of the robot's motors (drawn from the scenario's seed);
    the calibration run must see the same robot but independent noise.
    """
    sim.signal_model.reset(int(noise_seed), keep_ripple_phase=True)


def _start_simulator(scenario: Scenario, profile: Any, lift_m: float,
                     noise_seed: int | None) -> tuple[Any, Array]:
    """The simulated robot at the scenario's start pose (``lift_m`` higher) and ``q0``."""
    from sim_bridge.simulator import SimulatedRobot

    _, sim_world = build_sim_world(scenario.workpiece, profile, scenario.arm)
    q0 = start_configuration(sim_world, scenario.start, lift_m)
    sim = SimulatedRobot(sim_world, profile, seed=scenario.seed, q_initial=q0)
    if noise_seed is not None and noise_seed != scenario.seed:
        _reseed_noise(sim, noise_seed)
    return sim, q0


def _reference_trajectory(scenario: Scenario, settings: ControllerSettings, start_pose: Array,
                          out: Path | None, progress: bool, planned: PlannedPath | None,
                          trajectory: Any, lift_m: float) -> tuple[Any, PlannedPath | None]:
    """The run's reference: explicit, the planned path (recorded first if asked) or a line."""
    if trajectory is not None:
        require(lift_m == 0.0, ConfigError, 'run_experiment: expected lift_m = 0 with an '
                f'explicit trajectory, got {lift_m}')
        return trajectory, planned
    if planned is None and scenario.planning.enabled and out is not None:
        planned = record_planning_path(scenario, out / 'planning', progress=progress)
    if planned is not None and lift_m != 0.0:
        planned = planned.lifted(lift_m)
    trajectory = (planned.trajectory(scenario.motion.blend_s) if planned is not None
                  else build_trajectory(settings.trajectory, start_pose))
    return trajectory, planned


def _observer_compensation(scenario: Scenario, out: Path | None, progress: bool,
                           planned: PlannedPath | None, table: Any, kind: str | None,
                           iterations: int | None, lift_m: float) -> _Compensation:
    """The given table, the free-space calibration, the scenario's file, or none."""
    if table is not None:
        comp = _Compensation(table, kind or 'given', iterations)
    elif scenario.observer.free_space_calibration:
        from sim_experiments.calibration_run import free_space_calibration

        require(lift_m == 0.0, ConfigError, 'run_experiment: expected a contact run for '
                'observer.free_space_calibration, got a lifted run')
        table, info = free_space_calibration(
            scenario, planned=planned, out_dir=None if out is None else out / 'calibration',
            progress=progress)
        comp = _Compensation(table, 'free_space_calibration', iterations, info)
    else:
        table = load_compensation(scenario)
        if iterations is None and table is not None:
            iterations = 1
        comp = _Compensation(table, 'none' if table is None else 'file', iterations)
    require(comp.kind in COMPENSATION_KINDS, ConfigError,
            f'compensation_kind: expected one of {", ".join(COMPENSATION_KINDS)}, got '
            f'{comp.kind!r}')
    return comp


def _ft_sensor_frame(scenario: Scenario) -> str:
    """The F/T sensor frame of the scenario's arm (``ft_sensor`` for the shipped arms)."""
    from sim_bridge.arm import load_sim_arm

    return load_sim_arm(scenario.arm).config.ft_sensor_frame or 'ft_sensor'


def _allocate_series(n: int, n_joints: int) -> dict[str, NDArray[Any]]:
    """Zeroed arrays of every recorded series for ``n`` cycles (``run_experiment``)."""
    rec: dict[str, NDArray[Any]] = {name: np.zeros((n, 6)) for name in SERIES_6}
    rec.update({name: np.zeros((n, n_joints)) for name in SERIES_JOINTS})
    rec['t_s'] = np.zeros(n)
    rec['force_error_n'] = np.zeros(n)
    rec['phase'] = np.zeros(n)
    rec['reason'] = np.zeros(n)
    rec['tau_s'] = np.zeros(n)
    rec['flags'] = np.zeros(n)
    rec['tool_position_m'] = np.zeros((n, 3))
    rec['reference_position_m'] = np.zeros((n, 3))
    rec['tool_rotation'] = np.zeros((n, 3, 3))
    return rec


def _record_controller(rec: dict[str, NDArray[Any]], k: int, output: Any,
                       kind: str) -> None:
    """Cycle ``k``'s controller state (force error, s, z, phase code) and flag count."""
    if output.reference is not None:
        rec['reference_position_m'][k] = output.reference.pose[:3, 3]
    step = output.controller_step
    if step is not None and kind != 'none':
        rec['force_error_n'][k] = step.force_error_n[2]
        rec['s'][k] = step.s
        rec['z'][k] = step.z
    rec['phase'][k] = PHASE_CODES.get(output.mode, -1)
    rec['reason'][k] = REASON_CODES.get(output.reason, 0)
    rec['tau_s'][k] = output.tau_s
    rec['flags'][k] = len(output.flags)


MODEL_FIELDS = ('model_file', 'tool_frame', 'joint_names', 'arm', 'robot_description')
"""The settings fields :func:`dobhsmic.core.builder.build_dynamics` builds the model from."""


def same_model(obs_settings: Any, ctrl_settings: Any) -> bool:
    """True when the observer and the controller settings build the same model."""
    return all(getattr(obs_settings, f) == getattr(ctrl_settings, f) for f in MODEL_FIELDS)


def _run_cycles(scenario: Scenario, settings: ControllerSettings, sim: Any, observer: Any,
                pipeline: Any, n: int, bar: Progress, sensor_frame: str,
                ) -> dict[str, NDArray[Any]]:
    """The closed loop, cycle by cycle (module docstring); every signal recorded.

    When the observer and the controller run on the same model (the usual case), one
    Pinocchio pass per cycle serves both and the F/T sensor frame
    (:meth:`RobotDynamics.terms_and_poses`; the results are those of separate passes).
    """
    adapter = settings.ft_sensor
    fk = observer.dynamics
    shared = fk is pipeline.dynamics
    rec = _allocate_series(n, fk.n)
    frames = (None, sensor_frame)
    use_sensor = settings.ft_adapter() is not None
    kind = scenario.controller.type
    signals = sim.signals()
    for k in range(n):
        t = k * CONTROL_DT_S
        q, dq, tau = signals.q_rad, signals.dq_rad_s, signals.tau_nm
        if shared:
            q_ok, dq_ok, tau_ok = observer.check_inputs(q, dq, tau)
            terms, (tool_pose, sensor_pose) = fk.terms_and_poses(q_ok, dq_ok, frames)
            est = observer.update_from_terms(terms, tau_ok)
        else:
            terms = None
            est = observer.update(q, dq, tau)
            tool_pose, sensor_pose = fk.frame_poses(q, frames)
        sensor_tool0 = adapter.to_tool0(signals.ft_wrench_sensor, sensor_pose[:3, :3])
        output = pipeline.step(t, q, dq, sensor_tool0 if use_sensor else est.wrench_tool0,
                               terms=terms)
        rec['t_s'][k] = t
        rec['q'][k] = q
        rec['dq'][k] = dq
        rec['tau'][k] = tau
        rec['q_true'][k] = signals.q_true
        rec['observer_wrench'][k] = est.wrench_tool0
        # The naive estimate J^-T (tau_model - tau): the wrench ON the robot (DESIGN.md
        # section 4), quasi-static (no M ddq).
        rec['naive_wrench'][k] = est.naive_wrench_tool0
        rec['observer_r'][k] = est.r_nm
        rec['tau_compensation'][k] = est.tau_compensation_nm
        rec['ft_raw'][k] = signals.ft_wrench_sensor
        rec['sensor_tool0'][k] = sensor_tool0
        rec['contact_tool0'][k] = signals.contact_wrench_tool0
        rec['command'][k] = output.q_command
        rec['tool_position_m'][k] = tool_pose[:3, 3]
        rec['tool_rotation'][k] = tool_pose[:3, :3]
        _record_controller(rec, k, output, kind)
        if k + 1 < n:
            signals = sim.step(output.q_command)
        bar.update(t)
    return rec


def _window_metrics(scenario: Scenario, rec: dict[str, NDArray[Any]],
                    motion_end: float) -> dict[str, Any]:
    """The naive estimate per axis, the window mean of the contact Fz and the sensor range."""
    naive_axes: dict[str, dict[str, float]] = {}
    mask = (rec['t_s'] >= scenario.timing.window_start_s) & (rec['t_s'] <= motion_end)
    for i, axis in enumerate(AXIS_NAMES):
        diff = rec['naive_wrench'][mask, i] - rec['sensor_filtered_tool0'][mask, i]
        naive_axes[axis] = {'max_dev': float(np.max(np.abs(diff))),
                            'rmse': float(np.sqrt(np.mean(diff * diff)))}
    # Noise the observer passes: RMS of its estimate above the metric's 10 Hz (what the
    # filtered sensor would not show), per axis over the window.
    from dobhsmic.core.metrics import lowpass_zero_phase

    wrench = rec['observer_wrench']
    high = wrench - lowpass_zero_phase(rec['t_s'], wrench, 10.0)
    noise = np.sqrt(np.mean(np.square(high[mask]), axis=0))
    return {'naive_axes': naive_axes,
            'observer_noise_above_10hz': {a: float(v) for a, v in zip(AXIS_NAMES, noise)},
            'contact_fz_window_mean_n': float(np.mean(rec['contact_tool0'][mask, 2])),
            'sensor_filtered_fz_window_range_n': [
                float(np.min(rec['sensor_filtered_tool0'][mask, 2])),
                float(np.max(rec['sensor_filtered_tool0'][mask, 2]))]}


def _run_metrics(scenario: Scenario, profile: Any, rec: dict[str, NDArray[Any]],
                 motion_end: float, t_end: float, wall_s: float, comp: _Compensation,
                 urdf: Path, lift_m: float, noise_seed: int | None) -> dict[str, Any]:
    """The metrics.json dictionary of a run (DESIGN.md section 9, plus the run's labels)."""
    from dobhsmic.core.metrics import compute_metrics

    kind = scenario.controller.type
    has_controller = kind != 'none'
    iterations = comp.iterations or 0
    metrics = compute_metrics(
        rec['t_s'], observer_wrench_tool0=rec['observer_wrench'],
        sensor_wrench_tool0=rec['sensor_tool0'], truth_wrench_tool0=rec['contact_tool0'],
        naive_wrench_tool0=rec['naive_wrench'],
        desired_force_n=scenario.controller.desired_force_n if has_controller else None,
        window_s=(scenario.timing.window_start_s, motion_end), scenario=scenario.name,
        profile=profile.name, gain_set=scenario.controller.gain_set if has_controller else None,
        controller=kind, force_source=scenario.controller.force_source if has_controller
        else None, seed=scenario.seed, compensation_iterations=iterations,
        sim_time_s=t_end, wall_time_s=wall_s)
    metrics.update(_window_metrics(scenario, rec, motion_end))
    metrics['observer_gain_set'] = observer_gain_label(scenario)
    metrics['observer_k_i_per_s'] = observer_gains(scenario).tolist()
    metrics['observer_variant'] = observer_variant(scenario, comp.kind, iterations)
    metrics['observer_compensation'] = comp.kind
    if comp.calibration_info is not None:
        metrics['calibration'] = comp.calibration_info
    if lift_m != 0.0:
        metrics['lift_m'] = lift_m
    if noise_seed is not None:
        metrics['noise_seed'] = noise_seed
    metrics['observer_model'] = str(urdf.name)
    metrics['motion_end_s'] = motion_end
    metrics['pipeline_flag_cycles'] = int(np.count_nonzero(rec['flags']))
    metrics['initial_contact_force_n'] = float(rec['contact_tool0'][0, 2])
    metrics['contact_stiffness_n_m'] = float(profile.contact.normal_stiffness_n_m)
    metrics['contact_friction_coefficient'] = float(profile.contact.friction_coefficient)
    metrics['scenario_settings'] = scenario.to_dict()
    return metrics


def run_experiment(scenario: Scenario, out_dir: str | Path | None, progress: bool = True, *,
                   plots: bool = True, bag: bool = True, planned: PlannedPath | None = None,
                   trajectory: Any = None, compensation: Any = None,
                   compensation_iterations: int | None = None,
                   label: str | None = None, compensation_kind: str | None = None,
                   lift_m: float = 0.0, noise_seed: int | None = None) -> RunResult:
    """Run one scenario in-process, cycle by cycle as the lockstep ROS run does.

    Per 1 ms cycle ``k`` (module docstring): ``signals_k`` -> ``observer.update(q, dq,
    tau)`` -> ``wrench_k`` (observer, or the sensor through ``FtSensorAdapter``) ->
    ``ForceControlPipeline.step(t_k, q, dq, wrench_k)`` -> ``command_k`` ->
    ``sim.step(command_k)``.

    Recorded series (N samples, ``t_s`` since motion start): ``q``, ``dq``, ``tau``,
    ``q_true``, ``observer_wrench``, ``naive_wrench``, ``observer_r``, ``tau_compensation``,
    ``ft_raw`` (sensor frame), ``sensor_tool0`` (eq. 12, payload removed),
    ``sensor_filtered_tool0``, ``contact_tool0`` (exact), ``command``, ``force_error_n``,
    ``s``, ``z``, ``phase`` (codes of :data:`dobhsmic.core.supervisor.PHASE_CODES`),
    ``reason`` (:data:`dobhsmic.core.supervisor.REASON_CODES`), ``tau_s``, ``flags``
    (count), ``tool_position_m``, ``tool_rotation``, ``reference_position_m``.

    Args:
        scenario: The scenario.
        out_dir: Output directory (None: write nothing).
        progress: Show a progress line on a terminal.
        plots: Write the PNG plots.
        bag: Write ``run.mcap``.
        planned: Planned path (experiment 4); recorded first when the scenario asks for one
            and neither this nor ``trajectory`` is given.
        trajectory: Explicit reference trajectory (overrides ``planned``).
        compensation: Observer torque compensation (default: ``observer.compensation_file``).
        compensation_iterations: Recorded in the metrics (default: 0, or 1 with a file).
        label: Progress-line label.
        compensation_kind: What ``compensation`` is, for the labels (one of
            :data:`sim_experiments.models.COMPENSATION_KINDS`; default ``'given'``,
            ``'file'`` for ``observer.compensation_file``, ``'free_space_calibration'`` when
            the scenario asks for it, else ``'none'``).
        lift_m: Run everything this far above the scenario's start pose and planned path
            (the free-space calibration run; 0 for the contact runs), m.
        noise_seed: Seed of the noise streams when it differs from ``scenario.seed`` (the
            robot, including its ripple phases, stays that of ``scenario.seed``).

    Returns:
        The :class:`RunResult`.
    """
    from dobhsmic.core.metrics import filtered_sensor

    out = None if out_dir is None else Path(out_dir)
    wall0 = time.perf_counter()
    profile = scenario_profile(scenario)
    sim, q0 = _start_simulator(scenario, profile, lift_m, noise_seed)
    obs_settings = observer_settings(scenario, profile)
    ctrl_settings = controller_settings(scenario)
    ctrl_dyn = build_dynamics(ctrl_settings)
    obs_dyn = ctrl_dyn if same_model(obs_settings, ctrl_settings) else build_dynamics(
        obs_settings)
    trajectory, planned = _reference_trajectory(scenario, ctrl_settings,
                                                ctrl_dyn.frame_pose(q0), out, progress,
                                                planned, trajectory, lift_m)
    comp = _observer_compensation(scenario, out, progress, planned, compensation,
                                  compensation_kind, compensation_iterations, lift_m)
    observer = build_observer(obs_settings, obs_dyn, comp.table)
    pipeline = build_pipeline(ctrl_settings, ctrl_dyn, q0, trajectory=trajectory)

    motion_end = float(trajectory.duration_s)
    t_end = motion_end + scenario.motion.hold_after_s
    n = int(round(t_end / CONTROL_DT_S)) + 1
    bar = Progress(label or f'{scenario.name} seed {scenario.seed}', motion_end,
                   enabled=progress)
    rec = _run_cycles(scenario, ctrl_settings, sim, observer, pipeline, n, bar,
                      _ft_sensor_frame(scenario))
    bar.close(t_end)
    rec['sensor_filtered_tool0'] = filtered_sensor(rec['t_s'], rec['sensor_tool0'])
    wall = time.perf_counter() - wall0
    metrics = _run_metrics(scenario, profile, rec, motion_end, t_end, wall, comp,
                           Path(obs_settings.model_file), lift_m, noise_seed)
    result = RunResult(scenario, metrics, rec, motion_end, out)
    if out is not None:
        write_outputs(result, plots=plots, bag=bag, joint_names=obs_dyn.joint_names)
    return result
