"""The simulation run of the sensor-free free-space calibration (``dobhsmic calibrate``).

:func:`free_space_calibration` runs the core procedure
(:func:`dobhsmic.core.calibration_procedure.run_free_space_calibration`, the same code a
robot over ROS runs, :mod:`dobhsmic.tools.calibrate`) on the simulated arm as a
``JointRobot``: from the scenario's contact start the tool is lifted by
``observer.calibration_lift_m``, the planned motion is run in the air with a fast observer,
and the residual is mapped onto the contact path with the nominal model's IK. No F/T sensor
value is used. The simulator's exact contact force checks that the lifted pass never
touched the workpiece. Tables are cached per process, so one calibration serves several
contact runs (the report's exp1 variants).
"""

from __future__ import annotations

import json
from pathlib import Path
import time
from typing import Any

import numpy as np
from numpy.typing import NDArray

from dobhsmic.core.errors import ConfigError, require
from sim_experiments.models import model_dynamics
from sim_experiments.planned_path import PlannedPath
from sim_experiments.scenario import Scenario
from sim_experiments.world import build_world, scenario_profile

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


def _run_procedure(scenario: Scenario, planned: PlannedPath | None,
                   noise_seed: int) -> tuple[Any, float]:
    """The core procedure on the simulated arm from the scenario's contact start.

    Returns:
        ``(CalibrationResult, largest exact contact force during the lifted pass, N)``.
    """
    from dobhsmic.core.calibration_procedure import (
        CalibrationSettings,
        converged_ik,
        run_free_space_calibration,
    )
    from dobhsmic.core.ik import IKConfig, IKSolver
    from sim_bridge.simulator import SimulatedRobot
    from sim_experiments.models import observer_friction
    from sim_experiments.procedure_feed import ContactProbeRobot
    from sim_experiments.procedure_setup import scenario_path

    obs = scenario.observer
    profile = scenario_profile(scenario)
    world, q0 = build_world(scenario, profile)
    sim = SimulatedRobot(world, profile, seed=scenario.seed, q_initial=q0)
    if noise_seed != scenario.seed:
        # The robot (its ripple phases) is that of the scenario's seed, the noise independent.
        sim.signal_model.reset(int(noise_seed), keep_ripple_phase=True)
    dyn = model_dynamics(scenario)
    robot = ContactProbeRobot(sim, dyn.joint_names)
    settings = CalibrationSettings(
        lift_m=obs.calibration_lift_m, gain_per_s=obs.calibration_gain_per_s,
        smoothing_s=obs.calibration_smoothing_s, ripple_order=obs.calibration_ripple_order)
    solve = converged_ik(IKSolver(model_dynamics(scenario), IKConfig(max_iterations=20)))
    result = run_free_space_calibration(robot, dyn, scenario_path(scenario, planned, q0), q0,
                                        solve, observer_friction(scenario, profile), settings)
    first, last = result.info['pass_rows']
    forces = np.asarray(robot.contact_forces_n[first:last])
    return result, float(forces.max()) if forces.size else 0.0


def _calibration_info(scenario: Scenario, result: Any, max_contact_n: float, noise_seed: int,
                      wall_s: float) -> dict[str, Any]:
    """What metrics.json records under ``calibration`` (and the no-contact check)."""
    obs = scenario.observer
    info = dict(result.info)
    info.update({'ripple_order': obs.calibration_ripple_order,
                 'smoothing_s': obs.calibration_smoothing_s, 'noise_seed': noise_seed,
                 'max_contact_force_n': max_contact_n, 'wall_time_s': wall_s,
                 'procedure': 'dobhsmic.core.calibration_procedure'})
    require(max_contact_n < 1e-6, ConfigError,
            'free-space calibration: expected no contact in the lifted run, got '
            f'{max_contact_n:.3g} N (raise observer.calibration_lift_m)')
    return info


def free_space_calibration(scenario: Scenario, planned: PlannedPath | None = None,
                           out_dir: Path | None = None, progress: bool = False,
                           ) -> tuple[Any, dict[str, Any]]:
    """Sensor-free low-speed model-error compensation (the paper's remedy, section 6.2.1).

    Runs the scenario's planned motion ``observer.calibration_lift_m`` above the workpiece
    (same path and timing, no contact, no force controller) with a fast observer
    (``observer.calibration_gain_per_s`` on every joint, the scenario's nominal model and
    friction), so its residual is the model error along the motion
    (:mod:`dobhsmic.core.calibration`); the contact run loads the table as
    :class:`TorqueCompensation`. The noise of the calibration run is independent (seed
    ``seed + calibration_noise_seed_offset``); no F/T sensor value is used.

    Args:
        scenario: The contact scenario (its ``observer`` section configures the calibration).
        planned: Its planned path (experiment 4), or None for the straight motion.
        out_dir: Where the table and ``calibration.json`` go (None: nowhere).
        progress: Unused (the procedure shows no progress line); kept for the callers.

    Returns:
        ``(TorqueCompensation, info)``, ``info`` recorded under ``calibration`` in metrics.
    """
    from dobhsmic.core.observer import TorqueCompensation

    del progress
    obs = scenario.observer
    key = _calibration_key(scenario, planned)
    cached = _CALIBRATION_CACHE.get(key)
    if cached is None:
        wall0 = time.perf_counter()
        noise_seed = scenario.seed + obs.calibration_noise_seed_offset
        result, max_contact = _run_procedure(scenario, planned, noise_seed)
        table = result.compensation
        info = _calibration_info(scenario, result, max_contact, noise_seed,
                                 time.perf_counter() - wall0)
        cached = (table.q_samples_rad, table.tau_nm, info)
        _CALIBRATION_CACHE[key] = cached
        if out_dir is not None:
            out = Path(out_dir)
            out.mkdir(parents=True, exist_ok=True)
            table.save(out / 'calibration_table.npz')
            (out / 'calibration.json').write_text(json.dumps(info, indent=2) + '\n')
    q_c, tau, info = cached
    return TorqueCompensation(q_c.copy(), tau.copy()), dict(info)
