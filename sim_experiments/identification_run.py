"""The sensor-free identification of a scenario's simulated robot, run in-process.

One identification per robot (arm, profile, seed), independent of any path: the arm's
reference tool-down pose lifted :data:`IDENTIFICATION_LIFT_M` is the base configuration of the
sweeps and the excitation, the workspace box keeps the tool :data:`WORKSPACE_MARGIN_M` above
the working height (where a workpiece would be) and the free-space world has no workpiece.
The robot is the scenario's (its seed draws the motors' ripple phases); its noise is drawn
from ``seed + NOISE_SEED_OFFSET``, independent of the experiment's. Results are cached in
``results/identified/`` and reused by every experiment of the same robot.
"""

from __future__ import annotations

from dataclasses import replace
import hashlib
from pathlib import Path
from typing import Any

import numpy as np

from dobhsmic.core.identification.limits import WorkspaceBox
from dobhsmic.core.identification.model_file import IdentifiedModel
from dobhsmic.core.identification.procedure import identify, run_identification
from dobhsmic.core.identification.settings import IdentificationSettings
from sim_experiments.identification_robot import SimJointRobot
from sim_experiments.models import model_dynamics
from sim_experiments.scenario import Scenario
from sim_experiments.world import scenario_profile

IDENTIFICATION_LIFT_M = 0.15
"""Height of the base configuration above the arm's reference working pose, m."""
WORKSPACE_MARGIN_M = 0.02
"""Least height of the tool above the reference working height during the procedure, m."""
WORKSPACE_HALF_WIDTH_M = 1.0
"""Half width of the workspace box around the base in x and y, m."""
NOISE_SEED_OFFSET = 2000
"""The identification run's noise seed is the scenario's seed plus this."""
CACHE_DIR = Path('results/identified')


def base_configuration(world: Any) -> tuple[Any, float]:
    """The identification's base configuration of a world's arm, and the work height.

    The arm's reference tool-down pose lifted :data:`IDENTIFICATION_LIFT_M` (rad), and the
    reference working height (m, base frame).
    """
    reference = np.asarray(world.arm.reference_q_rad, dtype=np.float64)
    x, y, z = (float(v) for v in world.tool_pose(reference)[:3, 3])
    q_base = np.asarray(world.tool_down_pose(x, y, z + IDENTIFICATION_LIFT_M, reference))
    return q_base, z


def _free_space_robot(scenario: Scenario, profile: Any) -> tuple[SimJointRobot, float]:
    """The scenario's robot in free space at the lifted reference pose, and the work height."""
    from sim_bridge.simulator import SimulatedRobot
    from sim_bridge.world import WorldConfig, build_world

    world = build_world(WorldConfig(workpiece=None, arm=scenario.arm), profile)
    q_base, z = base_configuration(world)
    sim = SimulatedRobot(world, profile, seed=scenario.seed, q_initial=q_base)
    sim.signal_model.reset(scenario.seed + NOISE_SEED_OFFSET, keep_ripple_phase=True)
    sim.settle(500)
    return SimJointRobot(sim, world.arm.joint_names), z


def identification_settings(work_height_m: float, base_xy_m: tuple[float, float],
                            settings: IdentificationSettings | None = None,
                            ) -> IdentificationSettings:
    """``settings`` (default: the full procedure) with the harness's workspace box."""
    settings = settings or IdentificationSettings()
    x, y = base_xy_m
    box = WorkspaceBox((x - WORKSPACE_HALF_WIDTH_M, y - WORKSPACE_HALF_WIDTH_M,
                        work_height_m + WORKSPACE_MARGIN_M),
                       (x + WORKSPACE_HALF_WIDTH_M, y + WORKSPACE_HALF_WIDTH_M,
                        work_height_m + 1.5))
    return replace(settings, limits=replace(settings.limits, workspace=box))


def cache_path(scenario: Scenario, settings: IdentificationSettings | None) -> Path:
    """``results/identified/<arm>_<profile>_s<seed>[_<settings hash>].yaml``."""
    tag = '' if settings is None else '_' + hashlib.sha1(
        repr(settings).encode()).hexdigest()[:8]
    profile = Path(scenario.profile).stem
    return CACHE_DIR / f'{scenario.arm}_{profile}_s{scenario.seed}{tag}.yaml'


def identify_scenario_robot(scenario: Scenario,
                            settings: IdentificationSettings | None = None,
                            out: str | Path | None = None, log: Any = None,
                            use_cache: bool = True) -> tuple[IdentifiedModel, Path]:
    """Identify the scenario's simulated robot (module docstring), or load the cached file.

    Args:
        scenario: Arm, profile and seed of the robot.
        settings: Procedure settings (default: the full procedure); the workspace box is the
            harness's.
        out: Where the identified-model file goes (default: the cache path).
        log: Receives one line per procedure step.
        use_cache: Reuse a cached file of the same robot and settings.

    Returns:
        ``(model, path of its file)``.
    """
    path = Path(out) if out is not None else cache_path(scenario, settings)
    if use_cache and path.exists():
        return IdentifiedModel.load(path), path
    profile = scenario_profile(scenario)
    robot, work_height = _free_space_robot(scenario, profile)
    nominal = model_dynamics(scenario)
    base_xy = tuple(float(v) for v in nominal.frame_pose(robot.read().q_rad)[:2, 3])
    full = identification_settings(work_height, (base_xy[0], base_xy[1]), settings)
    run = run_identification(robot, nominal, full, log=log)
    model = identify(nominal, run, full)
    info = dict(model.info)
    info.update(profile=scenario.profile, arm=scenario.arm, seed=scenario.seed,
                noise_seed=scenario.seed + NOISE_SEED_OFFSET)
    model = replace(model, info=info)
    model.save(path)
    return model, path
