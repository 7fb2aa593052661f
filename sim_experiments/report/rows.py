"""What the report compares: gain sets, the rows of experiments 2-4, the exp1 variants."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from dobhsmic.core.gain_sets import load_gain_set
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
IDENTIFIED_SUFFIX = '_identified'
IDENTIFIED_OVERRIDES = ('observer.identified_model=auto', 'observer.friction_velocity_window=10')
"""The identified model of the scenario's robot (issue 14), friction at the encoder velocity."""
FAST_SUFFIX = '_identified_fast'
FAST_OVERRIDES = IDENTIFIED_OVERRIDES + ('observer.contact_point_tool0_m=[0, 0, 0]',
                                         'observer.k_i=[10, 10, 10, 10, 10, 10]')
"""The stop-transient remedy: identified model, point-contact wrench, K_I = 10."""
NO_ITERATIONS = 'compensation.iterations=0'
"""Identified exp4 rows run without the iterative compensation (the issue's question)."""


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
        if gs != 'paper':
            rows.update(identified_rows(gs, experiment))
    return rows


def identified_rows(gs: str, experiment: str) -> dict[str, dict[str, Any]]:
    """``<set>_identified`` and ``<set>_identified_fast`` of one gain set (issue 14)."""
    extra = [NO_ITERATIONS] if experiment == 'exp4' else []
    note = ' (no iterative compensation)' if experiment == 'exp4' else ''
    return {
        gs + IDENTIFIED_SUFFIX: {
            'gain_set': gs, 'overrides': [f'controller.gain_set={gs}', *IDENTIFIED_OVERRIDES,
                                          *extra],
            'label': f'gain set `{gs}`, observer and controller with the identified model '
            '(sensor-free, once per robot), friction at the encoder velocity' + note},
        gs + FAST_SUFFIX: {
            'gain_set': gs, 'overrides': [f'controller.gain_set={gs}', *FAST_OVERRIDES,
                                          *extra],
            'label': f'gain set `{gs}`, identified model, point-contact wrench estimate, '
            'observer K_I = 10 on every joint (the stop-transient remedy)' + note}}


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
