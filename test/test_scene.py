"""The scene of a run: workpiece, start pose and contact overrides (sim_bridge.scene)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import numpy.testing as npt
import pytest

from dobhsmic.core.errors import ConfigError
from sim_bridge.scene import load_scene
from sim_experiments.loading import load_scenario
from sim_experiments.world import build_world, scenario_profile


def test_workpiece_params_are_checked_against_the_simulator_class() -> None:
    scn = load_scenario('exp1', ['workpiece.params.centre_xy_m=[0.4, 0.0]'])
    config, _ = build_world(scn)
    assert config.workpiece.centre_xy_m == (0.4, 0.0)
    bad = load_scenario('exp1', ['workpiece.params.radius_m=1.0'])
    with pytest.raises(ConfigError, match='expected one of centre_xy_m'):
        build_world(bad)


@pytest.mark.parametrize('name', ('exp1', 'exp4'))
def test_initial_pose_is_tool_down_in_contact(name: str) -> None:
    from dobhsmic.core.dynamics import RobotDynamics

    scn = load_scenario(name)
    config, q0 = build_world(scn)
    dyn = RobotDynamics.from_urdf('description/rb03a1_like.urdf')
    pose = dyn.frame_pose(q0)
    npt.assert_allclose(pose[:3, 2], [0.0, 0.0, -1.0], atol=1e-9)   # tool0 Z = -base Z
    npt.assert_allclose(pose[:2, 3], scn.start.tool_xy_m, atol=1e-9)
    surface = config.workpiece.surface_height(*scn.start.tool_xy_m)
    npt.assert_allclose(surface - pose[2, 3], scn.start.penetration_m, atol=1e-9)
    assert dyn.cartesian(q0, np.zeros(6)).condition_number < 20.0   # far from singular


def test_workpiece_stiffness_override_changes_the_simulated_contact() -> None:
    from sim_bridge.simulator import SimulatedRobot

    forces = {}
    for k in (None, 10000.0):
        overrides = [] if k is None else [f'workpiece.stiffness_n_m={k}']
        scenario = load_scenario('exp1', overrides)
        profile = scenario_profile(scenario)
        assert profile.contact.normal_stiffness_n_m == (20000.0 if k is None else k)
        world, q0 = build_world(scenario, profile)
        sim = SimulatedRobot(world, profile, seed=0, q_initial=q0)
        forces[k] = float(sim.signals().contact_wrench_tool0[2])
    # 1.5 mm initial penetration: about -30 N at 20 kN/m, half of it at 10 kN/m.
    assert forces[None] == pytest.approx(-30.0, abs=1.5)
    assert forces[10000.0] == pytest.approx(0.5 * forces[None], rel=0.05)
    with pytest.raises(ConfigError, match='workpiece.stiffness_n_m: expected a positive'):
        load_scenario('exp1', ['workpiece.stiffness_n_m=-5'])




def test_the_bridge_reads_the_scene_sections_of_a_scenario(tmp_path: Path) -> None:
    for name in ('exp1', 'exp4'):
        scenario = load_scenario(name)
        scene = load_scene(name)
        assert (scene.profile, scene.seed) == (scenario.profile, scenario.seed)
        assert (scene.workpiece, scene.start) == (scenario.workpiece, scenario.start)
    # Only the scene sections are the bridge's: the harness sections are not read there.
    file = tmp_path / 'scn.yaml'
    file.write_text('name: x\nseed: 4\ncontroller: {type: not-read-here}\n'
                    'start: {penetration_m: 0.002}\n')
    scene = load_scene(file)
    assert scene.seed == 4 and scene.start.penetration_m == 0.002
    file.write_text('start: {penetration_m: 0.5}\n')
    with pytest.raises(ConfigError, match='start.penetration_m: expected 0 <= value <= 0.01'):
        load_scene(file)
