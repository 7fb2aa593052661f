"""``dobhsmic analyze BAG --out DIR [--desired-force N] [--window T0 T1]``: bag -> metrics.

Reads a rosbag2 bag (MCAP or SQLite) with ``rosbags`` (no ROS needed) and aligns, by header
stamp, ``/joint_states``, the observer wrench (``/disturbance_observer/wrench``), its naive
estimate (``/disturbance_observer/naive_wrench``), the raw F/T reading
(``/ft_sensor/wrench``: converted to tool0 with :class:`FtSensorAdapter` and the
``ft_sensor`` orientation from forward kinematics of the URDF), the exact contact wrench
(``/servo_bridge/contact_wrench``) and the controller state (``/hsmic_controller/state``).
Metrics come from :func:`dobhsmic.core.metrics.compute_metrics`, the function the in-process
runner uses, so both agree. Writes ``DIR/metrics.json``, ``DIR/series.npz`` and the plots
``DIR/force_z.png`` (raw sensor, filtered sensor, observer; desired +/- band) and
``DIR/wrench_axes.png``.

Run information (scenario, profile, seed, desired force, window, controller) is taken from
``BAG/run_info.json`` when present (``run_scenario`` writes it); options override it.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
import sys
from typing import Any

import numpy as np
from numpy.typing import NDArray

from dobhsmic.core.errors import ConfigError

Array = NDArray[np.float64]
TOPICS = {
    'joint_states': '/joint_states',
    'observer': '/disturbance_observer/wrench',
    'naive': '/disturbance_observer/naive_wrench',
    'sensor': '/ft_sensor/wrench',
    'contact': '/servo_bridge/contact_wrench',
    'state': '/hsmic_controller/state',
    'command': '/forward_position_controller/commands',
}
RUN_INFO = 'run_info.json'
DEFAULT_URDF = 'description/rb03a1_like.urdf'


def _stamp(msg: Any) -> int:
    return int(msg.header.stamp.sec) * 1_000_000_000 + int(msg.header.stamp.nanosec)


def _wrench(msg: Any) -> list[float]:
    f, m = msg.wrench.force, msg.wrench.torque
    return [f.x, f.y, f.z, m.x, m.y, m.z]


def read_bag(bag: str | Path) -> dict[str, dict[str, Any]]:
    """Read the known topics of a bag.

    Returns:
        ``{key: {'stamp_ns': (N,) int array, 'data': (N, k) array, 'msgtype': str}}`` for
        each key of :data:`TOPICS` present (commands and state keyed by bag time, as
        Float64MultiArray has no header).
    """
    from rosbags.rosbag2 import Reader
    from rosbags.typesys import Stores, get_typestore

    store = get_typestore(Stores.ROS2_JAZZY)
    wanted = {v: k for k, v in TOPICS.items()}
    out: dict[str, dict[str, list[Any]]] = {}
    with Reader(bag) as reader:
        conns = [c for c in reader.connections if c.topic in wanted]
        for conn, timestamp, raw in reader.messages(connections=conns):
            key = wanted[conn.topic]
            msg: Any = store.deserialize_cdr(raw, conn.msgtype)
            entry = out.setdefault(key, {'stamp_ns': [], 'data': [], 'msgtype': [conn.msgtype]})
            if key == 'joint_states':
                entry['stamp_ns'].append(_stamp(msg))
                entry['data'].append(np.concatenate([msg.position, msg.velocity, msg.effort]))
                entry.setdefault('names', [list(msg.name)])
            elif conn.msgtype == 'geometry_msgs/msg/WrenchStamped':
                entry['stamp_ns'].append(_stamp(msg))
                entry['data'].append(_wrench(msg))
            else:
                entry['stamp_ns'].append(int(timestamp))
                entry['data'].append(np.asarray(msg.data, dtype=float))
    result: dict[str, dict[str, Any]] = {}
    for key, entry in out.items():
        result[key] = {'stamp_ns': np.asarray(entry['stamp_ns'], dtype=np.int64),
                       'data': np.asarray(entry['data'], dtype=float),
                       'msgtype': entry['msgtype'][0]}
        if 'names' in entry:
            result[key]['names'] = entry['names'][0]
    return result


def _align(stamps: Array, series: dict[str, Any] | None) -> Array | None:
    """Rows of ``series`` at ``stamps`` (exact stamp match; the last sample per stamp)."""
    if series is None:
        return None
    index = {int(s): i for i, s in enumerate(series['stamp_ns'])}
    rows = [index.get(int(s)) for s in stamps]
    if any(r is None for r in rows):
        return None
    return np.asarray(series['data'][rows], dtype=float)


def _model(urdf: str, arm: str) -> Any:
    """The nominal model of a run: its URDF, with the arm YAML for a non-default arm."""
    from dobhsmic.core.dynamics import RobotDynamics

    if not arm:
        return RobotDynamics.from_urdf(urdf)
    from dobhsmic.core.arm_config import ArmConfig
    from dobhsmic.core.robot_model import build_robot_model

    return build_robot_model(urdf, ArmConfig.load(arm)).dynamics()


def analyze(bag: str | Path, out_dir: str | Path | None, *, desired_force_n: float | None = None,
            window_s: tuple[float, float] | None = None, urdf: str | None = None,
            plots: bool = True, info: dict[str, Any] | None = None) -> dict[str, Any]:
    """Compute the metrics of a recorded run (and write them with the plots).

    Args:
        bag: Bag directory.
        out_dir: Output directory (None: write nothing).
        desired_force_n: Desired tool0 fz (default: run_info, else none).
        window_s: Metrics window in seconds of stamp time (default: run_info, else the
            metrics default of 6 s after the start to the end).
        urdf: Robot model for the sensor orientation (default: the true URDF; the nominal
            models share its kinematics).
        plots: Write the PNG plots.
        info: Extra run information (overrides ``run_info.json``).

    Returns:
        The metrics dictionary.

    Raises:
        ConfigError: When the bag lacks ``/joint_states`` or the observer wrench.
    """
    from dobhsmic.core.ft_sensor import FtSensorAdapter
    from dobhsmic.core.metrics import compute_metrics, filtered_sensor

    bag = Path(bag)
    run_info = _run_info(bag, info)
    if desired_force_n is None:
        desired_force_n = run_info.get('desired_force_n')
    if window_s is None and run_info.get('window_s'):
        window_s = (float(run_info['window_s'][0]), float(run_info['window_s'][1]))
    data = read_bag(bag)
    stamps, rows = _joint_rows(bag, data)
    js = data['joint_states']
    t0_ns = int(run_info.get('motion_start_ns', 0))
    t_s = (stamps - t0_ns) * 1e-9
    dyn = _model(urdf or run_info.get('urdf') or DEFAULT_URDF, str(run_info.get('arm', '')))
    names = list(js.get('names') or dyn.joint_names)
    q = rows[:, [names.index(n) for n in dyn.joint_names]]      # by name, extras ignored
    observer = _align(stamps, data.get('observer'))
    naive = _align(stamps, data.get('naive'))
    contact = _align(stamps, data.get('contact'))
    raw = _align(stamps, data.get('sensor'))
    sensor_tool0 = None
    if raw is not None:
        rot = np.array([dyn.frame_pose(qk, 'ft_sensor')[:3, :3] for qk in q])
        sensor_tool0 = FtSensorAdapter().to_tool0_series(raw, rot)
    controller = run_info.get('controller', 'hsmic' if desired_force_n is not None else 'none')
    metrics = compute_metrics(
        t_s, observer_wrench_tool0=observer, sensor_wrench_tool0=sensor_tool0,
        truth_wrench_tool0=contact, naive_wrench_tool0=naive,
        desired_force_n=desired_force_n if controller != 'none' else None,
        window_s=window_s, scenario=str(run_info.get('scenario', bag.name)),
        profile=str(run_info.get('profile', '')), gain_set=run_info.get('gain_set'),
        controller=controller, force_source=run_info.get('force_source'),
        seed=run_info.get('seed'), sim_time_s=run_info.get('sim_time_s'),
        wall_time_s=run_info.get('wall_time_s'))
    metrics['bag'] = str(bag)
    metrics['samples'] = int(len(t_s))
    if out_dir is not None:
        series: dict[str, Array] = {'t_s': t_s, 'q': q, 'dq': rows[:, 6:12],
                                    'tau': rows[:, 12:18]}
        for name, value in (('observer_wrench', observer), ('naive_wrench', naive),
                            ('contact_tool0', contact), ('ft_raw', raw),
                            ('sensor_tool0', sensor_tool0)):
            if value is not None:
                series[name] = value
        if sensor_tool0 is not None:
            series['sensor_filtered_tool0'] = filtered_sensor(t_s, sensor_tool0)
        _write_outputs(Path(out_dir), metrics, series, plots)
    return metrics


def _run_info(bag: Path, info: dict[str, Any] | None) -> dict[str, Any]:
    """``BAG/run_info.json`` (when present) updated with ``info``."""
    run_info: dict[str, Any] = {}
    if (bag / RUN_INFO).is_file():
        run_info = json.loads((bag / RUN_INFO).read_text())
    run_info.update(info or {})
    return run_info


def _joint_rows(bag: Path, data: dict[str, dict[str, Any]]) -> tuple[Array, Array]:
    """Joint-state stamps (ns) and rows in stamp order, one row per stamp (the first).

    Raises:
        ConfigError: When the bag has no ``/joint_states``.
    """
    if 'joint_states' not in data:
        raise ConfigError(f'{bag}: expected /joint_states in the bag, got '
                          f'{sorted(TOPICS[k] for k in data)}')
    js = data['joint_states']
    stamps = js['stamp_ns']
    order = np.argsort(stamps, kind='stable')
    stamps = stamps[order]
    keep = np.concatenate([[True], np.diff(stamps) > 0])
    return stamps[keep], js['data'][order][keep]


def _write_outputs(out: Path, metrics: dict[str, Any], series: dict[str, Array],
                   plots: bool) -> None:
    """``metrics.json``, ``series.npz`` and (with ``plots``) the PNG plots in ``out``."""
    out.mkdir(parents=True, exist_ok=True)
    (out / 'metrics.json').write_text(json.dumps(metrics, indent=2, allow_nan=True) + '\n')
    np.savez_compressed(out / 'series.npz', **series)  # type: ignore[arg-type]
    if plots:
        write_plots(out, series, metrics)


def write_plots(out: Path, series: dict[str, Array], metrics: dict[str, Any]) -> list[Path]:
    """Force plot (raw/filtered sensor, observer, desired +/- band) and the six axes."""
    import matplotlib

    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    t = series['t_s']
    files: list[Path] = []
    window = metrics.get('window_s')
    desired = metrics.get('desired_force_n')
    fig, ax = plt.subplots(figsize=(9, 4.5))
    if 'sensor_tool0' in series:
        ax.plot(t, series['sensor_tool0'][:, 2], color='0.75', lw=0.6, label='sensor (raw)')
        ax.plot(t, series['sensor_filtered_tool0'][:, 2], color='C0', lw=1.2,
                label='sensor (filtered 10 Hz)')
    if 'observer_wrench' in series:
        ax.plot(t, series['observer_wrench'][:, 2], color='C3', lw=1.0, label='observer')
    if desired is not None:
        ax.axhline(desired, color='k', lw=0.8, ls='--', label=f'desired {desired:g} N')
        ax.axhspan(desired - 5.0, desired + 5.0, color='k', alpha=0.06, label='+/- 5 N')
    if window:
        ax.axvspan(window[0], window[1], color='C2', alpha=0.05, label='metrics window')
    ax.set_xlabel('t (s)')
    ax.set_ylabel('tool0 Fz (N)')
    ax.set_title(f'{metrics.get("scenario")}: {metrics.get("controller")}')
    ax.legend(loc='best', fontsize=8)
    fig.tight_layout()
    path = out / 'force_z.png'
    fig.savefig(path, dpi=110)
    plt.close(fig)
    files.append(path)
    if 'observer_wrench' in series:
        fig, axes = plt.subplots(3, 2, figsize=(10, 8), sharex=True)
        for i, (name, axis) in enumerate(zip(('Fx (N)', 'Fy (N)', 'Fz (N)', 'Mx (N m)',
                                              'My (N m)', 'Mz (N m)'), axes.T.ravel())):
            if 'sensor_filtered_tool0' in series:
                axis.plot(t, series['sensor_filtered_tool0'][:, i], color='C0', lw=1.0,
                          label='sensor (filtered)')
            axis.plot(t, series['observer_wrench'][:, i], color='C3', lw=0.8,
                      label='observer')
            axis.set_ylabel(name)
        axes[0, 0].legend(fontsize=8)
        fig.tight_layout()
        path = out / 'wrench_axes.png'
        fig.savefig(path, dpi=100)
        plt.close(fig)
        files.append(path)
    return files


def main(argv: list[str] | None = None) -> int:
    """Entry point of ``dobhsmic analyze``."""
    parser = argparse.ArgumentParser(prog='dobhsmic analyze',
                                     description='metrics.json and plots from a bag.')
    parser.add_argument('bag')
    parser.add_argument('--out', required=True, help='output directory')
    parser.add_argument('--desired-force', type=float, default=None, help='desired fz, N')
    parser.add_argument('--window', type=float, nargs=2, default=None, metavar=('T0', 'T1'),
                        help='metrics window, s')
    parser.add_argument('--urdf', default=None, help='robot URDF for the sensor orientation')
    parser.add_argument('--no-plots', action='store_true')
    args = parser.parse_args(sys.argv[1:] if argv is None else argv)
    try:
        metrics = analyze(args.bag, args.out, desired_force_n=args.desired_force,
                          window_s=tuple(args.window) if args.window else None,
                          urdf=args.urdf, plots=not args.no_plots)
    except (ConfigError, FileNotFoundError) as exc:
        print(f'dobhsmic analyze: error: {exc}', file=sys.stderr)
        return 2
    pairs = metrics.get('pairs') or {}
    for name, pair in pairs.items():
        text = '-' if pair is None else f'max dev {pair["max_dev_n"]:.3f} N, ' \
                                        f'RMSE {pair["rmse_n"]:.3f} N'
        print(f'{name:32s} {text}')
    print(f'wrote {Path(args.out) / "metrics.json"}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
