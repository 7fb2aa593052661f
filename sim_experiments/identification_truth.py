"""What the simulator knows: the true parameters an identification should recover.

Evaluation only (the procedure never reads any of this): the true friction law of the
profile, the true ripple of a simulated robot (its seed's phases), and the true model's
base parameters, plus the comparison of an :class:`IdentifiedModel` against them.
"""

from __future__ import annotations

from dataclasses import dataclass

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
