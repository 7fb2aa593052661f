"""A scenario's procedures on the in-process simulator, through the core procedure code.

:func:`contact_runner` builds what :mod:`dobhsmic.core.contact_pass` needs for a scenario:
the simulated arm at the scenario's start as a ``JointRobot``, the scenario's observer fed
by it (:class:`sim_experiments.procedure_feed.SimForceFeed`), the controller pipeline of the
scenario along its path, the nominal IK. The ROS tool (:mod:`dobhsmic.tools.compensate`)
builds the same objects from node parameters and topics; tests compare the two.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from dobhsmic.core.builder import (
    build_dynamics,
    build_observer,
    build_pipeline,
    build_trajectory,
)
from dobhsmic.core.calibration_procedure import converged_ik
from dobhsmic.core.contact_pass import ContactPassSettings, RobotContactRunner
from dobhsmic.core.contact_safety import ContactSafety
from dobhsmic.core.ik import IKConfig, IKSolver
from dobhsmic.core.observer import TorqueCompensation
from sim_bridge.simulator import SimulatedRobot
from sim_experiments.identification_robot import SimJointRobot
from sim_experiments.models import controller_settings, observer_friction, observer_settings
from sim_experiments.procedure_feed import SimForceFeed
from sim_experiments.scenario import Scenario
from sim_experiments.world import build_world, scenario_profile

Array = NDArray[np.float64]


@dataclass
class InProcessProcedure:
    """The pieces of a scenario's in-process procedure.

    Attributes:
        runner: The contact runner (passes and the moves between them).
        feed: The observer feed.
        robot: The simulated arm.
        q_start: The scenario's start configuration, rad.
    """

    runner: RobotContactRunner
    feed: SimForceFeed
    robot: SimJointRobot
    q_start: Array


def scenario_path(scenario: Scenario, planned: Any, q_start: Array) -> Any:
    """The scenario's reference: the planned path (exp4) or its straight line."""
    if planned is not None:
        return planned.trajectory(scenario.motion.blend_s)
    settings = controller_settings(scenario)
    return build_trajectory(settings.trajectory,
                            build_dynamics(settings).frame_pose(q_start))


def contact_runner(scenario: Scenario, *, planned: Any = None,
                   table: TorqueCompensation | None = None,
                   safety: ContactSafety | None = None,
                   settings: ContactPassSettings | None = None,
                   robot_class: type[SimJointRobot] = SimJointRobot) -> InProcessProcedure:
    """The scenario's contact runner on the in-process simulator (module docstring).

    Observer and pipeline are built as the in-process runner builds them
    (:mod:`dobhsmic.core.builder` of :func:`observer_settings` and
    :func:`controller_settings`), so a pass equals its run sample by sample.

    Args:
        scenario: The scenario (its controller must be observer-fed).
        planned: Its planned path (experiment 4), or None for the straight line.
        table: Initial observer table, or None.
        safety: Run-time checks (default :class:`ContactSafety`).
        settings: Pass timing (default: the scenario's force, hold and window).
        robot_class: The adapter class (e.g. one that probes the contact force).

    Returns:
        The runner and its parts.
    """
    from sim_experiments.runner import _ft_sensor_frame

    profile = scenario_profile(scenario)
    world, q0 = build_world(scenario, profile)
    sim = SimulatedRobot(world, profile, seed=scenario.seed, q_initial=q0)
    obs_settings = observer_settings(scenario, profile)
    ctrl_settings = controller_settings(scenario)
    obs_dyn = build_dynamics(obs_settings)
    ctrl_dyn = build_dynamics(ctrl_settings)
    robot = robot_class(sim, ctrl_dyn.joint_names)
    feed = SimForceFeed(robot, build_observer(obs_settings, obs_dyn, table))
    path = scenario_path(scenario, planned, q0)

    def factory(q_start: Array) -> Any:
        return build_pipeline(ctrl_settings, ctrl_dyn, q_start, trajectory=path)

    if settings is None:
        settings = ContactPassSettings(
            desired_force_n=scenario.controller.desired_force_n,
            hold_after_s=scenario.motion.hold_after_s,
            window_start_s=scenario.timing.window_start_s)
    solve = converged_ik(IKSolver(build_dynamics(ctrl_settings), IKConfig(max_iterations=20)))
    runner = RobotContactRunner(robot, feed, obs_dyn, path, factory, solve, settings, safety,
                                friction=observer_friction(scenario, profile),
                                ft=ctrl_settings.ft_sensor,
                                ft_frame=_ft_sensor_frame(scenario), q_start=q0)
    return InProcessProcedure(runner, feed, robot, q0)
