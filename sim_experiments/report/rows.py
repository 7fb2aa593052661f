"""What the report compares: gain sets, the rows of experiments 2-4, the exp1 variants."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from dobhsmic.core.config import load_gain_set
from dobhsmic.core.paths import share_dir
from sim_experiments.loading import load_scenario


def available_gain_sets() -> list[str]:
    """``paper`` and, when it exists, ``sim_tuned``."""
    sets = ['paper']
    if (share_dir() / 'config' / 'gain_sets' / 'sim_tuned.yaml').exists():
        sets.append('sim_tuned')
    return sets


CALIBRATED_SUFFIX = '_calibrated'
CALIBRATION_OVERRIDE = 'observer.free_space_calibration=true'


def report_rows(sets: Sequence[str], experiment: str) -> dict[str, dict[str, Any]]:
    """The labelled rows of experiment 2, 3 or 4 for the reported gain sets.

    Args:
        sets: Reported gain sets (``paper`` is reported as-is, never calibrated).
        experiment: ``'exp2'``, ``'exp3'`` or ``'exp4'``.

    Returns:
        ``{row name: {gain_set, overrides, label}}``: one row per set, and for exp3 and exp4
        ``<set>_calibrated`` (sensor-free free-space calibration of the observer) for every
        set other than ``paper``.
    """
    rows: dict[str, dict[str, Any]] = {}
    for gs in sets:
        rows[gs] = {'gain_set': gs, 'overrides': [f'controller.gain_set={gs}'],
                    'label': f'gain set `{gs}`, observer without compensation'
                    + (' (except the iterative one)' if experiment == 'exp4' else '')}
        if experiment != 'exp2' and gs != 'paper':
            rows[gs + CALIBRATED_SUFFIX] = {
                'gain_set': gs, 'overrides': [f'controller.gain_set={gs}', CALIBRATION_OVERRIDE],
                'label': f'gain set `{gs}`, observer with the sensor-free free-space '
                'calibration' + (' (the iterative compensation starts from it)'
                                 if experiment == 'exp4' else '')}
    return rows


def exp1_variants(sets: Sequence[str]) -> dict[str, list[str]]:
    """Experiment-1 observer variants.

    ``paper`` (the paper's K_I, nothing else), ``report.observer_variants`` of exp1.yaml, and
    the observer K_I of every other reported gain set that has one and differs from the
    paper's (with and without the free-space calibration).

    Args:
        sets: The reported gain sets.

    Returns:
        ``{variant name: [dotted.key=value overrides]}``, ``paper`` first.
    """
    variants: dict[str, list[str]] = {'paper': []}
    for name, overrides in load_scenario('exp1').report.observer_variants.items():
        variants[str(name)] = [str(o) for o in overrides]
    for gs in sets:
        if gs == 'paper':
            continue
        try:
            k_i = load_gain_set(gs).observer_k_i
        except Exception:  # noqa: BLE001 - a broken set is reported by its own jobs
            continue
        if k_i is not None and tuple(k_i) != tuple(load_gain_set('paper').observer_k_i or ()):
            # (A set with the paper's K_I would repeat the `paper` variants exactly.)
            variants[gs] = [f'observer.gain_set={gs}']
            variants[f'{gs}_calibrated'] = [f'observer.gain_set={gs}',
                                            'observer.free_space_calibration=true']
    return variants
