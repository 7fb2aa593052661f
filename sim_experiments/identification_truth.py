"""What the simulator knows: the true parameters an identification should recover.

Evaluation only (the procedure never reads any of this): the true friction law of the
profile, the true ripple of a simulated robot (its seed's phases), and the true model's
base parameters, plus the comparison of an :class:`IdentifiedModel` against them.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from dobhsmic.core.dynamics import RobotDynamics
from dobhsmic.core.identification.base_parameters import (
    BaseParameters,
    base_parameters,
    full_parameters,
)
from dobhsmic.core.identification.friction_law import FrictionLaw
from dobhsmic.core.identification.model_file import IdentifiedModel
from dobhsmic.core.identification.ripple import RippleModel
from dobhsmic.core.paths import share_file
from sim_bridge.profile import SimProfile
from sim_bridge.simulator import SimulatedRobot

Array = NDArray[np.float64]

TRUE_URDF = 'description/rb03a1_like.urdf'


def true_friction(profile: SimProfile) -> FrictionLaw:
    """The profile's joint friction as a :class:`FrictionLaw`."""
    fr = profile.friction
    fc = np.asarray(fr.coulomb_nm, dtype=np.float64)
    return FrictionLaw(fc, fr.stribeck_peak_ratio * fc,
                       np.full(fc.size, fr.stribeck_velocity_rad_s),
                       np.asarray(fr.viscous_nm_s_rad, dtype=np.float64),
                       fr.sign_velocity_rad_s)


def true_ripple(sim: SimulatedRobot) -> RippleModel:
    """The ripple ``a sin(h N q + phi)`` of a simulated robot as ``(a cos phi, a sin phi)``."""
    model = sim.signal_model
    amp = np.asarray(model.ripple_amplitude_nm, dtype=np.float64)
    phase = np.asarray(model.ripple_phase_rad, dtype=np.float64)
    w = model.signals.torque_ripple_harmonic * np.asarray(sim.reduction_ratio)
    return RippleModel(np.where(amp > 0.0, w, 0.0), amp * np.cos(phase), amp * np.sin(phase))


def true_dynamics() -> RobotDynamics:
    """The true model (the simulated arm's URDF)."""
    return RobotDynamics.from_urdf(share_file(TRUE_URDF))


@dataclass(frozen=True)
class BaseComparison:
    """Base parameters of the true, nominal and identified models.

    Attributes:
        names: Readable combinations.
        true: True values.
        nominal: Nominal model values.
        identified: Identified values.
        std: Identified standard errors.
    """

    names: tuple[str, ...]
    true: Array
    nominal: Array
    identified: Array
    std: Array

    @property
    def error_in_std(self) -> Array:
        """(identified - true) / std per base parameter."""
        return np.asarray((self.identified - self.true) / np.maximum(self.std, 1e-12))


def compare_base(identified: IdentifiedModel, nominal: RobotDynamics,
                 base: BaseParameters | None = None) -> BaseComparison:
    """Base parameters of the truth, the nominal model and the identification."""
    base = base or base_parameters(nominal)
    truth = true_dynamics()
    return BaseComparison(base.base_names(), base.project(full_parameters(truth)),
                          base.project(full_parameters(nominal)),
                          np.asarray(identified.base_values), np.asarray(identified.base_std))


def gravity_errors(model: RobotDynamics, samples: int = 200, seed: int = 0) -> Array:
    """Largest |G_model - G_true| per joint over random configurations in range, N m."""
    truth = true_dynamics()
    rng = np.random.default_rng(seed)
    worst = np.zeros(model.n)
    for _ in range(samples):
        q = rng.uniform(model.lower_rad, model.upper_rad)
        worst = np.maximum(worst, np.abs(model.gravity(q) - truth.gravity(q)))
    return worst


def scenario_truth(scenario: Any) -> tuple[FrictionLaw, RippleModel]:
    """True friction and ripple of a scenario's simulated robot (its seed's phases)."""
    from sim_bridge.simulator import SimulatedRobot
    from sim_bridge.world import WorldConfig, build_world
    from sim_experiments.world import scenario_profile

    profile = scenario_profile(scenario)
    world = build_world(WorldConfig(workpiece=None, arm=scenario.arm), profile)
    sim = SimulatedRobot(world, profile, seed=scenario.seed,
                         q_initial=np.asarray(world.arm.reference_q_rad))
    return true_friction(profile), true_ripple(sim)


def friction_rows(model: IdentifiedModel, scenario: Any) -> list[str]:
    """Markdown: friction parameters per joint, true / nominal eq. 2 / identified +- std."""
    from sim_experiments.models import nominal_friction
    from sim_experiments.world import scenario_profile

    truth, _ = scenario_truth(scenario)
    nominal = nominal_friction(scenario_profile(scenario))
    law, std = model.friction, model.friction_std
    rows = ['| joint | law | f_c true / nominal / identified (N m) | f_s true / identified (N m) '
            '| v_s true / identified (mrad/s) | f_v true / nominal / identified (N m s/rad) |',
            '|---|---|---|---|---|---|']
    def pm(key: str, j: int, value: float, scale: float = 1.0) -> str:
        s = std.get(key, [0.0] * model.n)[j] * scale
        return f'{value * scale:.3f} +- {s:.3f}' if s > 0.0 else f'{value * scale:.3f}'

    for j, name in enumerate(model.joint_names):
        rows.append(
            f'| {name} | {model.friction_laws[j]} | {truth.coulomb_nm[j]:.3f} / '
            f'{nominal.coulomb[j]:.3f} / {pm("coulomb_nm", j, law.coulomb_nm[j])} | '
            f'{truth.static_nm[j]:.3f} / {pm("static_nm", j, law.static_nm[j])} | '
            f'{truth.stribeck_velocity_rad_s[j] * 1e3:.2f} / '
            f'{pm("stribeck_velocity_rad_s", j, law.stribeck_velocity_rad_s[j], 1e3)} | '
            f'{truth.viscous_nm_s_rad[j]:.3f} / {nominal.viscous[j]:.3f} / '
            f'{pm("viscous_nm_s_rad", j, law.viscous_nm_s_rad[j])} |')
    return rows


def ripple_rows(model: IdentifiedModel, scenario: Any) -> list[str]:
    """Markdown: ripple order, amplitude and phase per joint, true / identified."""
    _, truth = scenario_truth(scenario)
    rows = ['| joint | order true / identified | amplitude true / identified (N m) | phase '
            'error (rad) |', '|---|---|---|---|']
    order_true = np.where(truth.cycles_per_rad > 0.0, 6, 0)
    for j, name in enumerate(model.joint_names):
        err = float(np.angle(np.exp(1j * (
            np.arctan2(model.ripple.cos_nm[j], model.ripple.sin_nm[j])
            - np.arctan2(truth.cos_nm[j], truth.sin_nm[j])))))
        rows.append(f'| {name} | {order_true[j]} / {model.ripple_order[j]} | '
                    f'{truth.amplitude_nm[j]:.3f} / {model.ripple.amplitude_nm[j]:.3f} +- '
                    f'{model.ripple_amplitude_std_nm[j]:.3f} | {err:+.3f} |')
    return rows


def gravity_rows(model: IdentifiedModel, scenario: Any, samples: int = 300) -> list[str]:
    """Markdown: largest gravity-torque error per joint of the nominal and identified models."""
    from sim_experiments.models import model_dynamics

    nominal = model_dynamics(scenario)
    ident = model.dynamics(nominal)
    truth = true_dynamics()
    rng = np.random.default_rng(0)
    from sim_bridge.arm import load_sim_arm

    centre = np.asarray(load_sim_arm(scenario.arm).reference_q_rad, dtype=np.float64)
    worst = {'nominal': np.zeros(model.n), 'identified': np.zeros(model.n)}
    for _ in range(samples):
        q = centre + rng.uniform(-0.5, 0.5, model.n)
        g = truth.gravity(q)
        worst['nominal'] = np.maximum(worst['nominal'], np.abs(nominal.gravity(q) - g))
        worst['identified'] = np.maximum(worst['identified'], np.abs(ident.gravity(q) - g))
    head = ' | '.join(model.joint_names)
    return [f'| gravity torque error, max over +-0.5 rad of the working pose (N m) | {head} |',
            '|---|' + '---|' * model.n,
            '| nominal | ' + ' | '.join(f'{v:.3f}' for v in worst['nominal']) + ' |',
            '| identified | ' + ' | '.join(f'{v:.3f}' for v in worst['identified']) + ' |']
