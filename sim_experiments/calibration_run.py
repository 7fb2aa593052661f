"""The simulation run of the sensor-free free-space calibration (``dobhsmic calibrate``).

:func:`free_space_calibration` runs the scenario's planned motion lifted
``observer.calibration_lift_m`` above the workpiece in the simulator and hands the recording
to the core algorithm (:func:`dobhsmic.core.calibration.calibration_table`), which maps it
onto the contact path with the simulator's inverse kinematics of the true robot. No F/T
sensor value is used. Tables are cached per process, so one calibration serves several
contact runs (the report's exp1 variants).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from dobhsmic.core.calibration import calibration_table
from dobhsmic.core.errors import ConfigError, require
from dobhsmic.core.ripple import ripple_cycles_per_rad
from sim_bridge.scene import build_sim_world, start_configuration
from sim_experiments.models import model_dynamics
from sim_experiments.planned_path import PlannedPath
from sim_experiments.result import RunResult
from sim_experiments.scenario import CONTROL_DT_S, Scenario
from sim_experiments.world import scenario_profile

Array = NDArray[np.float64]

_CALIBRATION_CACHE: dict[tuple[Any, ...], tuple[Array, Array, dict[str, Any]]] = {}


def _calibration_key(scenario: Scenario, planned: PlannedPath | None) -> tuple[Any, ...]:
    obs = scenario.observer
    path_key = None if planned is None else (planned.positions_m.shape,
                                             float(np.sum(planned.positions_m)),
                                             float(planned.speed_m_s))
    return (scenario.arm, scenario.profile, scenario.seed, repr(scenario.workpiece),
            repr(scenario.start),
            repr(scenario.motion), obs.model, obs.sign_velocity_rad_s, obs.calibration_lift_m,
            obs.calibration_gain_per_s, obs.calibration_smoothing_s,
            obs.calibration_noise_seed_offset, obs.calibration_ripple_order, path_key)


def scenario_ripple_cycles_per_rad(scenario: Scenario) -> Array | None:
    """Ripple cycles per joint radian of the scenario's observer model.

    The reduction ratios come from the observer's URDF transmissions, the order from
    ``observer.calibration_ripple_order`` (a motor datasheet figure, not read from the
    simulator); amplitude and phase are identified by :func:`dobhsmic.core.ripple.ripple_fit`.

    Returns:
        ``w`` per joint (6,), or None when the order is 0 (no ripple model).
    """
    order = scenario.observer.calibration_ripple_order
    if order <= 0:
        return None
    return ripple_cycles_per_rad(order, model_dynamics(scenario).reduction_ratio)


def lifted_run_table(run: RunResult, lift_m: float, smoothing_s: float, gain_per_s: float,
                     ripple_cycles_per_rad: Array | None = None) -> tuple[Array, Array]:
    """The compensation table of a lifted simulation run, on the contact path.

    The contact configurations are solved on the simulator's true kinematics (MuJoCo DLS,
    :func:`sim_bridge.world.solve_ik`), starting from the scenario's contact start pose.

    Args:
        run: The lifted run.
        lift_m: Its height above the contact path, m.
        smoothing_s: Moving-average length, s.
        gain_per_s: K_I of its observer, 1/s.
        ripple_cycles_per_rad: Ripple harmonic per joint radian (6,), or None.

    Returns:
        ``(q_samples_rad (M, n), tau_nm (M, n))``.
    """
    from sim_bridge.world import solve_ik

    series = run.series
    scn = run.scenario
    _, world = build_sim_world(scn.workpiece, scenario_profile(scn), scn.arm)
    q_seed = start_configuration(world, scn.start, 0.0,
                                 np.asarray(series['q'][0], dtype=np.float64))

    def solve(target: Array, seed: Array) -> Array:
        return np.asarray(solve_ik(world.model, world.tool_site, target,
                                   world.hold_qpos(seed), n=world.n))

    return calibration_table(
        np.asarray(series['q'], dtype=np.float64), np.asarray(series['observer_r']),
        np.asarray(series['tool_position_m']), np.asarray(series['tool_rotation']),
        lift_m=lift_m, smoothing_s=smoothing_s, gain_per_s=gain_per_s, dt_s=CONTROL_DT_S,
        solve_ik=solve, q_seed=q_seed, ripple_cycles_per_rad=ripple_cycles_per_rad)


def _calibration_info(scenario: Scenario, run: RunResult, tau: Array, samples: int,
                      noise_seed: int) -> dict[str, Any]:
    """What metrics.json records under ``calibration`` (and the no-contact check)."""
    obs = scenario.observer
    contact = np.asarray(run.series['contact_tool0'])
    info = {'lift_m': obs.calibration_lift_m, 'observer_gain_per_s': obs.calibration_gain_per_s,
            'ripple_order': obs.calibration_ripple_order,
            'smoothing_s': obs.calibration_smoothing_s, 'noise_seed': noise_seed,
            'samples': samples,
            'max_contact_force_n': float(np.max(np.abs(contact[:, :3]))),
            'table_mean_nm': tau.mean(axis=0).tolist(),
            'table_max_abs_nm': np.abs(tau).max(axis=0).tolist(),
            'wall_time_s': run.metrics.get('wall_time_s')}
    require(info['max_contact_force_n'] < 1e-6, ConfigError,
            'free-space calibration: expected no contact in the lifted run, got '
            f'{info["max_contact_force_n"]:.3g} N (raise observer.calibration_lift_m)')
    return info


def free_space_calibration(scenario: Scenario, planned: PlannedPath | None = None,
                           out_dir: Path | None = None, progress: bool = False,
                           ) -> tuple[Any, dict[str, Any]]:
    """Sensor-free low-speed model-error compensation (the paper's remedy, section 6.2.1).

    Runs the scenario's planned motion ``observer.calibration_lift_m`` above the workpiece
    (same start point, same timing, no contact, no force controller) with a fast observer
    (``observer.calibration_gain_per_s`` on every joint, the scenario's nominal model and
    friction), so its residual is the model error along the motion
    (:mod:`dobhsmic.core.calibration`); the contact run loads the table as
    :class:`TorqueCompensation`. The noise of the calibration run is independent (seed
    ``seed + calibration_noise_seed_offset``); no F/T sensor value is used.

    Args:
        scenario: The contact scenario (its ``observer`` section configures the calibration).
        planned: Its planned path (experiment 4), or None for the straight motion.
        out_dir: Where the calibration run's metrics and table go (None: nowhere).
        progress: Show progress on a terminal.

    Returns:
        ``(TorqueCompensation, info)``, ``info`` recorded under ``calibration`` in metrics.
    """
    from dobhsmic.core.observer import TorqueCompensation
    from sim_experiments.runner import run_experiment

    obs = scenario.observer
    key = _calibration_key(scenario, planned)
    cached = _CALIBRATION_CACHE.get(key)
    if cached is None:
        gain = obs.calibration_gain_per_s
        cal = scenario.replace(controller__type='none', observer__free_space_calibration=False,
                               observer__compensation_file=None,
                               observer__k_i=(gain,) * model_dynamics(scenario).n,
                               planning__enabled=False)
        noise_seed = scenario.seed + obs.calibration_noise_seed_offset
        run = run_experiment(cal, out_dir, progress=progress, plots=False, bag=False,
                             planned=planned, lift_m=obs.calibration_lift_m,
                             noise_seed=noise_seed, compensation_kind='none',
                             label=f'{scenario.name} free-space calibration')
        q_c, tau = lifted_run_table(run, obs.calibration_lift_m, obs.calibration_smoothing_s,
                                    gain, scenario_ripple_cycles_per_rad(cal))
        info = _calibration_info(scenario, run, tau, int(len(q_c)), noise_seed)
        cached = (q_c, tau, info)
        _CALIBRATION_CACHE[key] = cached
        if out_dir is not None:
            TorqueCompensation(q_c, tau).save(Path(out_dir) / 'calibration_table.npz')
    q_c, tau, info = cached
    return TorqueCompensation(q_c.copy(), tau.copy()), dict(info)
