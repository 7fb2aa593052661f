"""What a run leaves behind: metrics.json, series.npz, run.mcap, plots; the metrics table."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
import json
from typing import Any

import numpy as np

from dobhsmic.core.description import JOINT_NAMES
from sim_experiments.bag import write_bag
from sim_experiments.plots import plot_run
from sim_experiments.result import RunResult


def write_outputs(result: RunResult, *, plots: bool = True, bag: bool = True,
                  joint_names: Sequence[str] = ()) -> None:
    """Write metrics.json, series.npz, run.mcap and the plots of a run into its out_dir."""
    out = result.out_dir
    if out is None:
        return
    out.mkdir(parents=True, exist_ok=True)
    path = out / 'metrics.json'
    path.write_text(json.dumps(result.metrics, indent=2, allow_nan=True) + '\n',
                    encoding='utf-8')
    result.files['metrics'] = path
    series_path = out / 'series.npz'
    np.savez_compressed(series_path, **result.series)  # type: ignore[arg-type]
    result.files['series'] = series_path
    if bag:
        result.files['bag'] = write_bag(out / 'run.mcap', result.series,
                                        list(joint_names) or list(JOINT_NAMES))
    if plots:
        result.files.update(plot_run(result, out))


def format_metrics(metrics: Mapping[str, Any]) -> str:
    """A short human-readable table of a metrics dictionary (tool0 Fz pairs and axes)."""
    lines = [f'{metrics.get("scenario")}  controller={metrics.get("controller")}  '
             f'source={metrics.get("force_source")}  F_d={metrics.get("desired_force_n")}  '
             f'gain_set={metrics.get("gain_set")}  profile={metrics.get("profile")}  '
             f'seed={metrics.get("seed")}  window={metrics.get("window_s")}']
    lines.append(f'{"pair (tool0 Fz)":32s} {"max dev (N)":>12s} {"RMSE (N)":>10s}')
    for name, pair in (metrics.get('pairs') or {}).items():
        if pair is None:
            lines.append(f'{name:32s} {"-":>12s} {"-":>10s}')
        else:
            lines.append(f'{name:32s} {pair["max_dev_n"]:12.3f} {pair["rmse_n"]:10.3f}')
    axes = metrics.get('axes')
    if axes:
        lines.append('observer vs filtered sensor: ' + ', '.join(
            f'{k} {v["max_dev"]:.2f}/{v["rmse"]:.2f}' for k, v in axes.items())
            + '  (max dev / RMSE)')
    settle = metrics.get('observer_settle_time_s')
    lines.append(f'observer settle time (fz, 3 N band): '
                 f'{"never" if settle is None else f"{settle:.3f} s"}   sim '
                 f'{metrics.get("sim_time_s", 0):.1f} s in {metrics.get("wall_time_s") or 0:.1f} '
                 f's (realtime x{metrics.get("realtime_factor") or 0:.2f})')
    return '\n'.join(lines)
