"""Experiment 4 through the ROS nodes with its planned path sent as a ``nav_msgs/Path``.

A short exp4 (20 mm of the curved workpiece): the planning run records the planned path in
process, a ``send_path --gate`` process sends it to the controller over ``~/path`` before the
lockstep bridge starts, the controller checks it and follows it from its first cycle
(:func:`sim_experiments.ros_run.run_through_ros`). The same reference in process
(:func:`sim_experiments.ros_path.equivalent_reference`) gives the same commands sample by
sample, and the run presses the workpiece as the experiment does.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest

pytestmark = pytest.mark.ros

SHORT = ['motion.length_m=0.02', 'timing.engage_delay_s=0.3', 'timing.ramp_s=0.6',
         'timing.window_start_s=1.5', 'motion.hold_after_s=0.2']


@pytest.fixture(scope='module')
def runs(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Any]:
    from dobhsmic.core.builder import build_dynamics
    from sim_experiments.loading import load_scenario
    from sim_experiments.models import controller_settings
    from sim_experiments.ros_path import equivalent_reference
    from sim_experiments.ros_run import run_through_ros
    from sim_experiments.runner import run_experiment
    from sim_experiments.world import build_world, scenario_profile

    scenario = load_scenario('exp4', SHORT)
    out = tmp_path_factory.mktemp('exp4_ros')
    with open(out.parent / 'exp4_ros_nodes.log', 'w', encoding='utf-8') as log:
        metrics = run_through_ros(scenario, out, plots=False, output=log)
    _, q0 = build_world(scenario, scenario_profile(scenario))
    settings = controller_settings(scenario, q0)
    reference = equivalent_reference(settings, build_dynamics(settings).frame_pose(q0),
                                     Path(metrics['path_file']), scenario.motion.blend_s)
    inproc = run_experiment(scenario, None, progress=False, trajectory=reference)
    return {'metrics': metrics, 'inproc': inproc, 'out': out}


def test_the_controller_accepted_the_planned_path_before_the_start(runs: dict[str, Any]) -> None:
    verdicts = runs['metrics']['path_verdicts']
    assert verdicts[0].startswith('path queued')
    assert verdicts[1].startswith('path accepted') and 'starts in 0.000 s' in verdicts[1]
    assert Path(runs['metrics']['path_file']).name == 'planned_path.npz'


def _bag_commands(bag: Path) -> np.ndarray:
    from rosbags.rosbag2 import Reader
    from rosbags.typesys import Stores, get_typestore

    store = get_typestore(Stores.ROS2_JAZZY)
    with Reader(bag) as reader:
        conns = [c for c in reader.connections
                 if c.topic == '/forward_position_controller/commands']
        return np.array([list(store.deserialize_cdr(raw, c.msgtype).data)
                         for c, _, raw in reader.messages(connections=conns)])


def test_commands_match_the_same_reference_in_process(runs: dict[str, Any]) -> None:
    commands = _bag_commands(runs['out'] / 'run.mcap')
    expected = runs['inproc'].series['command']
    assert commands.shape == expected.shape
    np.testing.assert_allclose(commands, expected, rtol=0.0, atol=1e-9)


def test_the_run_follows_the_path_in_contact(runs: dict[str, Any]) -> None:
    m, local = runs['metrics'], runs['inproc'].metrics
    pair = m['pairs']['sensor_filtered_vs_desired']
    assert pair['rmse_n'] == pytest.approx(local['pairs']['sensor_filtered_vs_desired']['rmse_n'],
                                           abs=1e-6)
    # It presses along the path (-10 N desired; uncompensated, as exp4's first run) and the
    # tool travels the 20 mm of the planned path.
    series = runs['inproc'].series
    t = series['t_s']
    window = (t >= 1.5) & (t <= local['motion_end_s'])
    assert float(np.max(series['contact_tool0'][window, 2])) < -1.0   # contact throughout
    travel = np.linalg.norm(series['tool_position_m'][-1, :2] - series['tool_position_m'][0, :2])
    assert travel == pytest.approx(0.02, abs=0.002)
