"""The contact pass on a JointRobot (dobhsmic.core.contact_pass) on the in-process simulator.

* the pass is the in-process runner's loop: the same scenario gives bit-identical joint
  positions, observer wrenches, sensor wrenches and tool positions;
* the plan check refuses a path outside the workspace box before anything moves;
* a force above the procedure's limit stops the pass, decelerates, lifts the tool off the
  workpiece and hands back the partial recording.
"""

from __future__ import annotations

import numpy as np
import pytest

from dobhsmic.core.contact_safety import ContactSafety
from dobhsmic.core.identification.errors import PlanningError, ProcedureAbortedError
from dobhsmic.core.identification.limits import WorkspaceBox
from sim_experiments.loading import load_scenario
from sim_experiments.procedure_setup import contact_runner

SHORT = ('motion.length_m=0.03', 'timing.engage_delay_s=0.5', 'timing.ramp_s=1.0',
         'timing.window_start_s=2.0')


def test_the_pass_is_the_in_process_runners_loop() -> None:
    from sim_experiments.runner import run_experiment

    scn = load_scenario('exp3', SHORT)
    run = run_experiment(scn, None, progress=False, plots=False, bag=False)
    rec = contact_runner(scn).runner.run_pass(0, None)
    series = run.series
    np.testing.assert_array_equal(rec.t_s, series['t_s'])
    np.testing.assert_array_equal(rec.q_rad, series['q'])
    np.testing.assert_array_equal(rec.wrench_observer_tool0, series['observer_wrench'])
    np.testing.assert_array_equal(rec.wrench_sensor_tool0, series['sensor_tool0'])
    np.testing.assert_array_equal(rec.tool_position_m, series['tool_position_m'])
    expected = run.metrics['pairs']['sensor_filtered_vs_desired']
    assert rec.metrics['pairs']['sensor_filtered_vs_desired'] == pytest.approx(expected,
                                                                               rel=1e-12)


def test_a_path_outside_the_workspace_is_refused_before_moving() -> None:
    scn = load_scenario('exp3', SHORT)
    # The exp3 line runs along +x from x = 0.3 m; the box ends 1 cm after the start.
    box = WorkspaceBox((0.0, -0.5, 0.05), (0.31, 0.5, 0.6))
    with pytest.raises(PlanningError, match='workspace'):
        contact_runner(scn, safety=ContactSafety(workspace=box))


def test_force_limit_stops_the_pass_and_lifts_the_tool() -> None:
    scn = load_scenario('exp3', SHORT + ('controller.desired_force_n=-60',))
    proc = contact_runner(scn, safety=ContactSafety(force_limit_n=45.0))
    sim = proc.robot.sim
    with pytest.raises(ProcedureAbortedError) as info:
        proc.runner.run_pass(0, None)
    reason = info.value.reason
    assert 'force: expected |F| <= 45 N' in reason
    partial = info.value.recording
    stopped = partial.metrics['stopped_at_s']
    assert 0.5 < stopped < scn.motion_duration_s
    assert len(partial.t_s) == int(round(stopped / 1e-3)) + 1
    # The pass starts near -30 N (the start pose presses 1.5 mm) and stops on the way to
    # -60 N, as soon as one |F| passes 45 N.
    last = max(float(np.linalg.norm(partial.wrench_sensor_tool0[-1, :3])),
               float(np.linalg.norm(partial.wrench_observer_tool0[-1, :3])))
    assert 45.0 < last < 47.0
    # Afterwards the tool is off the workpiece, ~lift_m above where it stopped.
    final = sim.signals()
    assert float(np.max(np.abs(final.contact_wrench_tool0[:3]))) == 0.0
    z_stop = partial.tool_position_m[-1, 2]
    z_now = proc.runner.dynamics.frame_pose(final.q_rad)[2, 3]
    assert z_now - z_stop == pytest.approx(proc.runner.settings.lift_m, abs=2e-3)
    assert any('retreated' in line for line in proc.runner.log)
