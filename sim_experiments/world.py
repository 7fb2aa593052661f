"""The simulated cell of a scenario: its profile and world (:mod:`sim_bridge.scene`)."""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from sim_bridge.scene import initial_world, scene_profile
from sim_experiments.scenario import Scenario

Array = NDArray[np.float64]


def scenario_profile(scenario: Scenario, name: str | None = None) -> Any:
    """The simulation profile of a scenario, with its workpiece's contact overrides.

    Args:
        scenario: The scenario.
        name: Profile name or file to load instead of ``scenario.profile``.

    Returns:
        A ``SimProfile``; ``workpiece.stiffness_n_m`` / ``workpiece.friction_coefficient``
        replace the profile's contact values when set.
    """
    return scene_profile(name or scenario.profile, scenario.workpiece, scenario.arm)


def build_world(scenario: Scenario, profile: Any = None) -> tuple[Any, Array]:
    """World configuration and initial joint configuration of a scenario.

    The tool points straight down (tool0 Z = -base Z, X = base X) at ``start.tool_xy_m``,
    ``start.penetration_m`` below the workpiece surface there
    (:func:`sim_bridge.scene.start_configuration`). Cheap: one MuJoCo compile, no simulation.

    Args:
        scenario: The scenario.
        profile: A loaded ``SimProfile`` (default: ``scenario.profile`` loaded here).

    Returns:
        ``(WorldConfig, q_initial_rad)``.
    """
    prof = scenario_profile(scenario) if profile is None else profile
    return initial_world(scenario.workpiece, scenario.start, prof, scenario.arm)
