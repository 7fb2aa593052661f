"""``dobhsmic identify``: the sensor-free identification of the simulated arm.

    dobhsmic identify [SCENARIO] [--profile NAME] [--seed N] [--set key=value ...]
                      [--short] [--truth] --out FILE.yaml

Runs the procedure of :mod:`dobhsmic.core.identification.procedure` in-process against the
scenario's simulated robot (arm, profile, seed; :mod:`sim_experiments.identification_run`)
and writes the identified-model file the observer and controller load
(``observer.identified_model`` of a scenario, ``identified_model_file`` of the nodes).
``--set`` overrides procedure settings by dotted key (``sweep.speeds_rad_s=[0.002, 0.01]``),
``--short`` runs the short test procedure, ``--truth`` prints the identified parameters
against the simulator's (evaluation only). ``--ros`` (against a real driver) needs the ROS
adapter of the robot interface, which does not exist yet: it is refused with that reason.
"""

from __future__ import annotations

import argparse
from typing import Any

import numpy as np
import yaml

from dobhsmic.core.errors import ConfigError, DobhsmicError, require
from dobhsmic.core.identification.model_file import IdentifiedModel
from dobhsmic.core.identification.settings import IdentificationSettings

SHORT = {'sweep': {'speeds_rad_s': [0.002, 0.005, 0.01, 0.02, 0.035, 0.06, 0.12],
                   'min_steady_s': 1.0, 'max_steady_s': 1.0},
         'excitation': {'periods': 1, 'ramp_s': 2.0, 'candidates': 10}}
"""The short procedure of the tests (about 190 s of simulated time instead of 630 s)."""


def add_parser(sub: Any) -> None:
    """Register the ``identify`` subcommand on an ``add_subparsers`` object."""
    ident = sub.add_parser(
        'identify', help='sensor-free identification of the arm (friction, inertia, ripple)',
        description='Run the friction sweeps and the inertial excitation in free space on the '
        "scenario's simulated robot (no F/T sensor) and write the identified-model file.")
    ident.add_argument('scenario', nargs='?', default='exp1',
                       help='scenario naming the arm, profile and seed (default exp1)')
    ident.add_argument('--profile', help='simulation profile name or YAML path')
    ident.add_argument('--seed', type=int, help="robot seed (its motors' ripple phases)")
    ident.add_argument('--set', dest='overrides', action='append', default=[],
                       metavar='KEY=VALUE', help='override a procedure setting, e.g. '
                       'sweep.speeds_rad_s=[0.002,0.01,0.05] (repeatable, YAML values)')
    ident.add_argument('--short', action='store_true',
                       help='the short test procedure (fewer speeds, one excitation period)')
    ident.add_argument('--truth', action='store_true',
                       help="print the identified parameters against the simulator's")
    ident.add_argument('--ros', action='store_true',
                       help='run against a ROS driver (not available yet)')
    ident.add_argument('--out', required=True, metavar='FILE', help='identified model (.yaml)')


def _nested(overrides: list[str], base: dict[str, Any]) -> dict[str, Any]:
    raw: dict[str, Any] = {k: dict(v) for k, v in base.items()}
    for item in overrides:
        require('=' in item, ConfigError, f'--set: expected KEY=VALUE, got {item!r}')
        key, text = item.split('=', 1)
        node = raw
        parts = key.strip().split('.')
        for part in parts[:-1]:
            node = node.setdefault(part, {})
        node[parts[-1]] = yaml.safe_load(text)
    return raw


def procedure_settings(overrides: list[str], short: bool) -> IdentificationSettings:
    """The procedure settings of the command line."""
    raw = _nested(overrides, SHORT if short else {})
    return IdentificationSettings.from_mapping(raw) if raw else IdentificationSettings()


def run(args: argparse.Namespace) -> int:
    """The ``identify`` command."""
    from sim_experiments.identification_run import identify_scenario_robot
    from sim_experiments.loading import load_scenario

    if args.ros:
        raise DobhsmicError('identify --ros: expected the ROS adapter of the JointRobot '
                            'interface (joint commands out, /joint_states in), got none yet; '
                            'run in-process without --ros')
    overrides = []
    if args.profile:
        overrides.append(f'profile={args.profile}')
    if args.seed is not None:
        overrides.append(f'seed={args.seed}')
    scenario = load_scenario(args.scenario, overrides)
    settings = procedure_settings(args.overrides, args.short)
    model, path = identify_scenario_robot(scenario, settings, out=args.out,
                                          log=lambda line: print(line, flush=True),
                                          use_cache=False)
    print(summary(model))
    if args.truth:
        print(truth_table(model, scenario))
    print(f'wrote {path}')
    return 0


def summary(model: IdentifiedModel) -> str:
    """One line per joint: friction law, ripple order and amplitude, residuals."""
    lines = []
    info = model.info
    for j, name in enumerate(model.joint_names):
        law = model.friction
        lines.append(
            f'{name}: {model.friction_laws[j]} f_c {law.coulomb_nm[j]:.3f} f_s '
            f'{law.static_nm[j]:.3f} v_s {law.stribeck_velocity_rad_s[j]:.4f} f_v '
            f'{law.viscous_nm_s_rad[j]:.3f} | ripple order {model.ripple_order[j]} amplitude '
            f'{model.ripple.amplitude_nm[j]:.3f} N m | fit rms '
            f'{info.get("friction_rms_residual_nm", [0.0] * model.n)[j]:.4f} N m')
    lines.append(f'inertial: {len(model.base_names)} base parameters, residual std '
                 f'{np.round(info.get("inertial_residual_std_nm", []), 4).tolist()} N m')
    return '\n'.join(lines)


def truth_table(model: IdentifiedModel, scenario: Any) -> str:
    """Markdown tables of the identified parameters against the simulator's truth."""
    from sim_experiments.identification_truth import friction_rows, gravity_rows, ripple_rows

    return '\n'.join(friction_rows(model, scenario) + [''] + ripple_rows(model, scenario)
                     + [''] + gravity_rows(model, scenario))

