"""A scenario through the three ROS node processes in lockstep (``dobhsmic experiment --ros``).

:func:`scenario_node_parameters` gives the parameters with which ``servo_bridge``,
``disturbance_observer`` and ``hsmic_controller`` reproduce the in-process run
(:func:`sim_experiments.runner.run_experiment`) of the same scenario; :func:`run_scenario`
starts them (:class:`dobhsmic.tools.bringup.BringUp`) with a ``dobhsmic record`` process
beside them, then analyses the bag (:func:`dobhsmic.tools.analyze.analyze`). A scenario
with a planned path (experiment 4) records it in process first and sends it to the
controller as a ``nav_msgs/Path`` (:mod:`sim_experiments.ros_path`).
"""

from __future__ import annotations

from dataclasses import dataclass, field
import json
import os
from pathlib import Path
import re
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from typing import Any

import numpy as np
import yaml

from dobhsmic.core.builder import build_trajectory
from dobhsmic.core.errors import ConfigError
from dobhsmic.core.settings import flatten
from sim_experiments.models import controller_settings, observer_settings
from sim_experiments.scenario import Scenario
from sim_experiments.world import build_world, scenario_profile

RECORD_TOPICS = {
    '/joint_states': 'sensor_msgs/msg/JointState',
    '/disturbance_observer/wrench': 'geometry_msgs/msg/WrenchStamped',
    '/disturbance_observer/naive_wrench': 'geometry_msgs/msg/WrenchStamped',
    '/ft_sensor/wrench': 'geometry_msgs/msg/WrenchStamped',
    '/servo_bridge/contact_wrench': 'geometry_msgs/msg/WrenchStamped',
    '/forward_position_controller/commands': 'std_msgs/msg/Float64MultiArray',
    '/hsmic_controller/state': 'std_msgs/msg/Float64MultiArray',
    '/clock': 'rosgraph_msgs/msg/Clock',
}
"""What the recorder of a ROS run records, with the message types."""

BAG_POLL_S = 0.25
"""How often the bag is looked at while the run waits for it to hold every message."""


def scenario_node_parameters(scenario: Scenario, path_file: Path | None = None,
                             ) -> dict[str, dict[str, Any]]:
    """Parameters of the three nodes that reproduce ``run_experiment(scenario)`` over ROS.

    The observer and the controller get every field of the settings the in-process runner
    builds from (:func:`sim_experiments.models.observer_settings`,
    :func:`~sim_experiments.models.controller_settings`, flattened to parameter names), plus
    the start joints (``q_start``, the scenario's initial pose): the nodes build the same
    observer and pipeline through :mod:`dobhsmic.core.builder`.

    Args:
        scenario: The scenario.
        path_file: A path the controller gets from ``~/path`` (its line then rests at the
            start pose until the path takes over; the run lasts the path).

    Returns:
        ``{node: {parameter: value}}`` (the bridge's ``scenario`` is set by the caller).
    """
    profile = scenario_profile(scenario)
    _, q0 = build_world(scenario, profile)
    ctrl = controller_settings(scenario, q0)
    if path_file is None:
        motion_s = float(build_trajectory(ctrl.trajectory, np.eye(4)).duration_s)
    else:
        from sim_experiments.ros_path import path_duration_s

        motion_s = path_duration_s(path_file, scenario.motion.blend_s)
    controller = flatten(ctrl)
    if path_file is not None:
        controller['trajectory.length_m'] = 0.0
    return {
        'servo_bridge': {'profile': scenario.profile, 'seed': int(scenario.seed),
                         'duration_s': motion_s + float(scenario.motion.hold_after_s),
                         'on_finish': 'exit'},
        'disturbance_observer': flatten(observer_settings(scenario, profile)),
        'hsmic_controller': controller,
    }


@dataclass
class _Attempt:
    """One lockstep run: bag complete, wall time, exit codes, messages per topic.

    ``exited`` holds the nodes that exited before the run stopped them (a crash), with their
    exit codes; ``recorder_output`` is what the recorder printed (its summary).
    """

    complete: bool = False
    wall_s: float = 0.0
    codes: dict[str, int | None] = field(default_factory=dict)
    counts: dict[str, int] = field(default_factory=dict)
    exited: dict[str, int] = field(default_factory=dict)
    recorder_output: str = ''
    path_verdicts: list[str] = field(default_factory=list)


def _recorder_command(bag: Path) -> list[str]:
    """The ``dobhsmic record`` process of a run (sim time, gated on ``/joint_states``)."""
    cmd = [sys.executable, '-m', 'dobhsmic.tools.record', '-o', str(bag),
           '--use-sim-time', '--gate', '/joint_states']
    for topic, type_name in RECORD_TOPICS.items():
        cmd += ['--type', f'{topic}={type_name}']
    return cmd + list(RECORD_TOPICS)


def _message_counts(recorder_output: str) -> dict[str, int]:
    """Messages per recorded topic, from the recorder's summary lines."""
    counts = {m.group(1): int(m.group(2))
              for m in re.finditer(r'^(/\S+): (\d+) messages$', recorder_output, re.MULTILINE)}
    return {t: counts.get(t, 0) for t in RECORD_TOPICS}


def _bag_counts(bag: Path) -> dict[str, int]:
    """Messages per topic in the whole chunks the recorder has written so far."""
    from dobhsmic.tools.bag_repair import BagError, scan_mcap

    files = sorted(bag.glob('*.mcap')) if bag.is_dir() else []
    if not files:
        return {}
    try:
        return scan_mcap(files[0]).topic_counts()
    except BagError:  # not even the header yet
        return {}


def _wait_for_bag(processes: dict[str, Any], bag: Path, expected: int,
                  timeout_s: float) -> bool:
    """Wait until the bag holds ``expected`` messages of every recorded topic.

    The run ends when the recorder has everything, not after a fixed time: the nodes stay up
    meanwhile (the bridge idles after its last cycle), so their reliable writers still
    deliver to a recorder that lags behind on a loaded machine.

    Args:
        processes: ``{name: object with poll()}``: the nodes' and the recorder's processes;
            any of them exiting ends the wait.
        bag: The recorder's bag directory.
        expected: Messages every topic of :data:`RECORD_TOPICS` must have.
        timeout_s: Longest wait, s.

    Returns:
        True when the bag is complete; False when a process exited or after ``timeout_s``.
    """
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if any(proc.poll() is not None for proc in processes.values()):
            return False
        counts = _bag_counts(bag)
        if all(counts.get(topic, 0) >= expected for topic in RECORD_TOPICS):
            return True
        time.sleep(BAG_POLL_S)
    return False


def _stop_process(proc: subprocess.Popen[str] | None) -> str:
    """SIGINT, wait, kill if needed; the process's output ('' without a process)."""
    if proc is None:
        return ''
    proc.send_signal(signal.SIGINT)
    try:
        text, _ = proc.communicate(timeout=30.0)
    except subprocess.TimeoutExpired:
        proc.kill()
        text, _ = proc.communicate()
    return text or ''


def _run_once(scenario: Scenario, params: dict[str, dict[str, Any]], bag: Path,
              expected: int, timeout_s: float, output: Any,
              sender: list[str] | None = None, composed: bool = False) -> _Attempt:
    """Start the recorder, the nodes (and the path sender), wait for the bag, stop all."""
    from dobhsmic.tools.bringup import BringUp

    if bag.exists():
        shutil.rmtree(bag) if bag.is_dir() else bag.unlink()
    attempt = _Attempt()
    with tempfile.TemporaryDirectory(prefix='dobhsmic_scn_') as tmp:
        scn_file = Path(tmp) / f'{scenario.name}.yaml'
        data = scenario.to_dict()
        data.pop('source_file', None)
        scn_file.write_text(yaml.safe_dump(data, sort_keys=False))
        bridge = dict(params['servo_bridge'], scenario=str(scn_file),
                      # The recorder is a third /joint_states subscriber; it subscribes
                      # /joint_states only once its other subscriptions are matched. The
                      # bridge never starts without it, however long it takes to come up.
                      # The path sender is a fourth once the controller has the path queued.
                      min_subscribers=3 if sender is None else 4,
                      startup_timeout_s=min(timeout_s, 3600.0),
                      on_finish='idle')
        up = BringUp(mode='lockstep', overrides=dict(params, servo_bridge=bridge),
                     output=output, composed=composed)
        env = dict(os.environ, PYTHONUNBUFFERED='1')
        rec = subprocess.Popen(_recorder_command(bag), stdout=subprocess.PIPE,
                               stderr=subprocess.STDOUT, text=True, env=env)
        send = (None if sender is None else subprocess.Popen(
            sender, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, env=env))
        wall0 = time.perf_counter()
        try:
            up.start()
            processes: dict[str, Any] = dict(up.processes, recorder=rec)
            if send is not None:
                processes['path_sender'] = send
            attempt.complete = _wait_for_bag(processes, bag, expected, timeout_s)
            attempt.wall_s = time.perf_counter() - wall0
            attempt.exited = {n: rc for n, p in processes.items() if (rc := p.poll()) is not None}
        finally:
            attempt.codes = up.stop()
            rec_out = _stop_process(rec)
            send_out = _stop_process(send)
    attempt.counts = _message_counts(rec_out)
    attempt.recorder_output = rec_out
    attempt.path_verdicts = [line for line in send_out.splitlines()
                             if line.startswith(('path ', 'stop'))]
    return attempt


def _run_info(scenario: Scenario, params: dict[str, dict[str, Any]],
              attempt: _Attempt) -> dict[str, Any]:
    """``run_info.json`` of the bag: what ``dobhsmic analyze`` needs besides the messages."""
    ctrl = scenario.controller
    motion_end = params['servo_bridge']['duration_s'] - float(
        getattr(scenario.motion, 'hold_after_s', 0.0))
    has_ctrl = ctrl.type != 'none'
    return {'scenario': scenario.name, 'profile': scenario.profile, 'seed': scenario.seed,
            'controller': ctrl.type, 'force_source': ctrl.force_source if has_ctrl else None,
            'gain_set': ctrl.gain_set if has_ctrl else None,
            'desired_force_n': ctrl.desired_force_n if has_ctrl else None,
            'window_s': [scenario.timing.window_start_s, motion_end],
            'sim_time_s': params['servo_bridge']['duration_s'], 'wall_time_s': attempt.wall_s,
            'urdf': params['hsmic_controller']['model_file'],
            'arm': params['hsmic_controller'].get('arm', ''), 'exit_codes': attempt.codes}


def run_scenario(scenario: Scenario, out_dir: str | Path, *, timeout_s: float = 3600.0,
                 output: Any = None, plots: bool = True, attempts: int = 3,
                 path_file: Path | None = None, composed: bool = False) -> dict[str, Any]:
    """Run a scenario through the three node processes in lockstep, record and analyse it.

    Writes ``out_dir/run.mcap`` (bag folder with ``run_info.json``), ``metrics.json``,
    ``series.npz`` and the plots (:mod:`dobhsmic.tools.analyze`). The recorder starts with
    the nodes and the bridge waits for it; the run ends once the bag holds every message
    (the bridge idles after its last cycle so that its writers, like the other nodes',
    still deliver to a recorder that lags behind), or after ``timeout_s``. A bag still
    incomplete then is repeated, up to ``attempts`` times (the lockstep run is
    deterministic, so a repeat gives the same result), with the recorder's summary logged.

    Args:
        scenario: The scenario (overrides included).
        out_dir: Output directory.
        timeout_s: Wall-clock limit of one run.
        output: Where node logs go (default: stderr).
        plots: Write the plots.
        attempts: Runs tried before giving up on an incomplete bag.
        path_file: A path sent to the controller as a ``nav_msgs/Path``
            (:mod:`sim_experiments.ros_path`); the run fails when it is rejected.
        composed: The three nodes in one process on one executor
            (:mod:`dobhsmic.nodes.container`) instead of three processes.

    Returns:
        The metrics dictionary (``wall_time_s`` is the ROS run's; ``path_verdicts`` the
        controller's verdicts on the sent path).

    Raises:
        ConfigError: When a node crashed, the run timed out or every bag was incomplete.
    """
    from dobhsmic.tools.analyze import RUN_INFO, analyze
    from dobhsmic.tools.bringup import ensure_ros_environment

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    bag = out / 'run.mcap'
    log = sys.stderr if output is None else output
    # One ROS domain for the nodes AND the recorder process, chosen before either starts.
    ensure_ros_environment(announce=log)
    params = scenario_node_parameters(scenario, path_file)
    expected = int(round(params['servo_bridge']['duration_s'] * 1000.0)) + 1
    sender = None
    if path_file is not None:
        from dobhsmic.core.path_settings import resolve_base_frame
        from sim_experiments.ros_path import sender_command

        sender = sender_command(path_file, scenario.motion.blend_s,
                                resolve_base_frame('base_link', scenario.arm))
    attempt = _Attempt()
    for number in range(max(1, attempts)):
        attempt = _run_once(scenario, params, bag, expected, timeout_s, log, sender, composed)
        if attempt.exited:
            break
        short = {t: n for t, n in attempt.counts.items() if n < expected}
        if not short:
            break
        print(f'run {number + 1} of {scenario.name}: bag incomplete {short} (expected '
              f'{expected} each, waited {attempt.wall_s:.1f} s); repeating; the recorder '
              f'said:\n{attempt.recorder_output.strip()}', file=sys.stderr)
    if attempt.exited:
        raise ConfigError(f'ROS run of {scenario.name}: expected the nodes to run until the '
                          f'bag was complete, got {attempt.exited} exiting (exit codes)')
    if any(n < expected for n in attempt.counts.values()):
        raise ConfigError(f'ROS run of {scenario.name}: expected {expected} messages per '
                          f'topic in the bag, got {attempt.counts}')
    if sender is not None and not any(v.startswith('path accepted')
                                      for v in attempt.path_verdicts):
        raise ConfigError(f'ROS run of {scenario.name}: expected the controller to accept '
                          f'the planned path, got {attempt.path_verdicts or "no verdict"}')
    (bag / RUN_INFO).write_text(json.dumps(_run_info(scenario, params, attempt), indent=2)
                                + '\n')
    metrics = analyze(bag, out, plots=plots)
    metrics['ros'] = True
    if path_file is not None:
        metrics['path_file'] = str(path_file)
        metrics['path_verdicts'] = attempt.path_verdicts
    (out / 'metrics.json').write_text(json.dumps(metrics, indent=2, allow_nan=True) + '\n')
    return metrics


def run_through_ros(scenario: Scenario, out: Path, *, plots: bool = True,
                    output: Any = None, composed: bool = False) -> dict[str, Any]:
    """Run ``scenario`` through the three node processes in lockstep, record and analyse.

    A scenario with a planned path (experiment 4) records it in process first (the planning
    run, ``out/planning/planned_path.npz``) and sends it to the controller over ``~/path``.
    A free-space calibration (sensor-free, in-process, along the planned path if any) is
    computed when the scenario asks for one and handed to the observer node as its
    compensation file. The run itself is :func:`run_scenario`: bridge, observer and
    controller as separate processes, the bag recorded by a ``dobhsmic record`` process,
    then analysed.

    Args:
        scenario: The scenario (overrides included).
        out: Output directory.
        plots: Write the plots.
        output: Where node logs go (default: stderr).
        composed: The three nodes in one process on one executor
            (:mod:`dobhsmic.nodes.container`) instead of three processes.

    Returns:
        The metrics dictionary.
    """
    from sim_experiments.calibration_run import free_space_calibration
    from sim_experiments.planned_path import record_planning_path

    out.mkdir(parents=True, exist_ok=True)
    planned = None
    if scenario.planning.enabled:
        planned = record_planning_path(scenario, out / 'planning', progress=False)
    if scenario.observer.free_space_calibration:
        table, _ = free_space_calibration(scenario, planned=planned,
                                          out_dir=out / 'calibration')
        table_file = table.save(out / 'calibration' / 'calibration_table.npz')
        scenario = scenario.replace(observer__free_space_calibration=False,
                                    observer__compensation_file=str(table_file.resolve()))
    how = 'composed in one process' if composed else 'separate processes'
    print(f'running {scenario.name} through servo_bridge, disturbance_observer and '
          f'hsmic_controller (lockstep, {how}) ...',
          file=sys.stdout if output is None else output, flush=True)
    return dict(run_scenario(scenario, out, plots=plots, output=output,
                             path_file=None if planned is None else planned.file,
                             composed=composed))
