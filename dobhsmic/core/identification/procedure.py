"""The sensor-free identification procedure: plan, run on any robot, identify.

1. :func:`plan_identification` plans, from where the robot stands, a move to the base
   configuration, one friction sweep per joint and the inertial excitation, and checks every
   trajectory against the limits *before anything moves* (a refused plan raises
   :class:`PlanningError`).
2. :func:`run_identification` runs them one after the other on a
   :class:`JointRobot` with the run-time safety checks (a stop raises
   :class:`ProcedureAbortedError` carrying every recording).
3. :func:`identify` turns the recordings into an :class:`IdentifiedModel`: friction law per
   joint from the sweeps, ripple per joint from the same sweeps, base inertial parameters
   from the excitation (effort minus identified ripple and friction), mapped back to full
   parameters as the smallest change of the nominal model.

No F/T sensor value is used anywhere: only joint positions, velocities and efforts.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
import time

import numpy as np
from numpy.typing import ArrayLike, NDArray

from dobhsmic.core.dynamics import RobotDynamics
from dobhsmic.core.errors import require
from dobhsmic.core.identification.base_parameters import (
    BaseParameters,
    base_parameters,
    full_parameters,
    pseudo_inertia_eigenvalues,
)
from dobhsmic.core.identification.errors import IdentificationError, PlanningError
from dobhsmic.core.identification.excitation import plan_excitation
from dobhsmic.core.identification.execution import run_trajectory
from dobhsmic.core.identification.friction_fit import (
    JointFrictionFit,
    fit_friction_law,
    level_points,
    steady_windows,
)
from dobhsmic.core.identification.friction_law import FrictionLaw
from dobhsmic.core.identification.friction_sweeps import plan_joint_sweep
from dobhsmic.core.identification.inertial_fit import excitation_signals, fit_base_parameters
from dobhsmic.core.identification.limits import check_trajectory
from dobhsmic.core.identification.model_file import IdentifiedModel
from dobhsmic.core.identification.ripple import JointRippleFit, fit_joint_ripple, ripple_model
from dobhsmic.core.identification.robot_interface import JointRobot, Recording
from dobhsmic.core.identification.settings import IdentificationSettings
from dobhsmic.core.identification.trajectory import (
    JointTrajectory,
    move_duration,
    quintic_move,
)

Array = NDArray[np.float64]
Log = Callable[[str], None]

PARAMETER_SCALE_FLOOR = {'m': 0.05, 'mc': 0.005, 'I': 1e-4, 'armature': 1e-4}
"""Smallest expected change per parameter type of the full-parameter correction."""


@dataclass
class IdentificationRun:
    """The planned trajectories and what the robot did.

    Attributes:
        trajectories: The plan, in execution order.
        recordings: One recording per executed trajectory.
        condition: Condition number of the planned excitation's base regressor.
        wall_time_s: Wall time of the run, s.
    """

    trajectories: list[JointTrajectory]
    recordings: list[Recording] = field(default_factory=list)
    condition: float = 0.0
    wall_time_s: float = 0.0

    def pairs(self, prefix: str) -> list[tuple[JointTrajectory, Recording]]:
        """(trajectory, recording) pairs whose label starts with ``prefix``."""
        return [(t, r) for t, r in zip(self.trajectories, self.recordings)
                if t.label.startswith(prefix)]


def plan_identification(dynamics: RobotDynamics, q_start_rad: ArrayLike,
                        settings: IdentificationSettings, base: BaseParameters | None = None,
                        friction: Callable[[Array], Array] | None = None,
                        dt_s: float = 1e-3) -> tuple[list[JointTrajectory], float]:
    """Plan and check every motion of the procedure (module docstring, step 1).

    Args:
        dynamics: Nominal model.
        q_start_rad: Where the robot is (n,), rad.
        settings: The procedure's settings.
        base: Base-parameter structure (computed when omitted).
        friction: Nominal friction for the torque check.
        dt_s: Control period, s.

    Returns:
        ``(trajectories, excitation condition number)``.

    Raises:
        PlanningError: When any planned motion would leave a limit.
    """
    n = dynamics.n
    q_start = np.asarray(q_start_rad, dtype=np.float64)
    require(q_start.shape == (n,), PlanningError,
            f'q_start_rad: expected {n} joint positions, got shape {q_start.shape}')
    q_base = (np.asarray(settings.base_configuration_rad, dtype=np.float64)
              if settings.base_configuration_rad else q_start.copy())
    require(q_base.shape == (n,), PlanningError,
            f'base_configuration_rad: expected {n} values, got {q_base.size}')
    limits = settings.limits
    speed, accel = limits.speed(dynamics), limits.accel(n)
    plan: list[JointTrajectory] = []
    if float(np.max(np.abs(q_base - q_start))) > 1e-9:
        duration = move_duration(q_start, q_base, 0.5 * speed, 0.5 * accel, dt_s)
        plan.append(quintic_move(q_start, q_base, duration, dt_s).with_label('move_to_base'))
    for j in settings.swept_joints(n):
        plan.append(plan_joint_sweep(q_base, j, settings.sweep, speed, accel, dt_s))
    base = base or base_parameters(dynamics, settings.base_samples)
    excitation, cond = plan_excitation(dynamics, base, q_base, settings.excitation, limits,
                                       dt_s)
    plan.append(excitation)
    for trajectory in plan:
        check_trajectory(dynamics, trajectory, limits, friction)
    return plan, cond


def run_identification(robot: JointRobot, dynamics: RobotDynamics,
                       settings: IdentificationSettings,
                       friction: Callable[[Array], Array] | None = None,
                       log: Log | None = None) -> IdentificationRun:
    """Plan from the robot's position, check everything, then run it (steps 1 and 2).

    Args:
        robot: The robot.
        dynamics: Nominal model.
        settings: The procedure's settings.
        friction: Nominal friction for the torque check.
        log: Receives one line per trajectory.

    Returns:
        The plan and its recordings.

    Raises:
        PlanningError: Before any motion, when the plan leaves a limit.
        ProcedureAbortedError: When a run-time check stopped the robot.
    """
    plan, cond = plan_identification(dynamics, robot.read().q_rad, settings, friction=friction,
                                     dt_s=robot.period_s)
    run = IdentificationRun(plan, condition=cond)
    start = time.monotonic()
    for trajectory in plan:
        if log is not None:
            log(f'running {trajectory.label} ({trajectory.duration_s:.1f} s)')
        run.recordings.append(run_trajectory(robot, trajectory, dynamics, settings.limits,
                                             settings.safety))
    run.wall_time_s = time.monotonic() - start
    return run


def _friction(run: IdentificationRun, n: int, settings: IdentificationSettings,
              prior: FrictionLaw | None) -> tuple[list[JointFrictionFit], FrictionLaw,
                                                   FrictionLaw]:
    fits = []
    for trajectory, recording in run.pairs('friction_sweep'):
        points = level_points(recording, trajectory, settings.sweep.settle_s)
        fits.append(fit_friction_law(points, settings.sign_velocity_rad_s,
                                     settings.friction_p_value))
    swept = {f.joint for f in fits}
    if len(swept) < n and prior is None:
        raise IdentificationError(f'friction: expected sweeps of all {n} joints or a prior '
                                  f'law for the others, got sweeps of {sorted(swept)}')
    src = prior or FrictionLaw.eq2(np.zeros(n), np.zeros(n), settings.sign_velocity_rad_s)
    law = [src.coulomb_nm.copy(), src.static_nm.copy(), src.stribeck_velocity_rad_s.copy(),
           src.viscous_nm_s_rad.copy()]
    eq2 = [src.viscous_nm_s_rad.copy(), src.coulomb_nm.copy()]
    for f in fits:
        j = f.joint
        law[0][j], law[1][j] = f.coulomb_nm, f.static_nm
        law[2][j], law[3][j] = f.stribeck_velocity_rad_s, f.viscous_nm_s_rad
        eq2[0][j], eq2[1][j] = f.eq2_viscous_nm_s_rad, f.eq2_coulomb_nm
    return (fits, FrictionLaw(law[0], law[1], law[2], law[3], settings.sign_velocity_rad_s),
            FrictionLaw.eq2(eq2[0], eq2[1], settings.sign_velocity_rad_s))


def _ripple(run: IdentificationRun, dynamics: RobotDynamics,
            settings: IdentificationSettings) -> list[JointRippleFit]:
    fits = []
    for trajectory, recording in run.pairs('friction_sweep'):
        joint = next(s.joint for s in trajectory.segments if s.kind == 'sweep')
        windows = steady_windows(recording, trajectory, joint, settings.sweep.settle_s)
        fits.append(fit_joint_ripple(joint, windows, float(dynamics.reduction_ratio[joint]),
                                     settings.ripple_max_order, settings.ripple_order or None,
                                     significance=settings.ripple_significance))
    return fits


def parameter_scale(base: BaseParameters, prior: Array) -> Array:
    """Expected change size per full parameter: its prior magnitude, floored by type."""
    floors = []
    for name in base.names:
        kind = name.rsplit('.', 1)[1]
        key = ('m' if kind == 'm' else 'mc' if kind.startswith('mc')
               else 'armature' if kind == 'armature' else 'I')
        floors.append(PARAMETER_SCALE_FLOOR[key])
    return np.maximum(np.abs(prior), np.asarray(floors))


def identify(dynamics: RobotDynamics, run: IdentificationRun,
             settings: IdentificationSettings, prior_friction: FrictionLaw | None = None,
             ) -> IdentifiedModel:
    """Identify friction, ripple and inertial parameters from a run (step 3).

    Args:
        dynamics: Nominal model (prior of the inertial correction).
        run: The recordings of :func:`run_identification`.
        settings: The procedure's settings.
        prior_friction: Friction of joints that were not swept.

    Returns:
        The identified model.

    Raises:
        IdentificationError: When the data cannot identify the model.
    """
    n = dynamics.n
    fits, law, eq2 = _friction(run, n, settings, prior_friction)
    ripple_fits = _ripple(run, dynamics, settings)
    ripple = ripple_model(ripple_fits, n)
    base = base_parameters(dynamics, settings.base_samples)
    signals = [excitation_signals(r, settings.inertial, law.torque, ripple.torque)
               for _, r in run.pairs('excitation')]
    require(bool(signals), IdentificationError,
            'inertial fit: expected an excitation recording, got none')
    inertial = fit_base_parameters(dynamics, base, signals)
    prior = full_parameters(dynamics)
    theta = base.full_from_base(inertial.beta, prior, parameter_scale(base, prior))
    consistent = [bool(pseudo_inertia_eigenvalues(theta[10 * b:10 * b + 10]).min() > 0.0)
                  for b in range(n)]
    std = {k: [0.0] * n for k in ('coulomb_nm', 'static_nm', 'stribeck_velocity_rad_s',
                                  'viscous_nm_s_rad')}
    laws = ['prior'] * n
    for f in fits:
        laws[f.joint] = f.law
        for k, v in f.std.items():
            std[k][f.joint] = v
    order, amp_std, noise = [0] * n, [0.0] * n, [0.0] * n
    for rf in ripple_fits:
        order[rf.joint], amp_std[rf.joint] = rf.order, rf.amplitude_std_nm
        noise[rf.joint] = rf.noise_std_nm
    info = {'excitation_condition_planned': run.condition,
            'excitation_condition_fit': inertial.condition,
            'inertial_residual_std_nm': inertial.residual_std_nm.tolist(),
            'inertial_samples': inertial.samples,
            'inertial_correlation_time': inertial.correlation_time,
            'friction_rms_residual_nm': _per_joint(fits, n, 'rms_residual_nm'),
            'friction_eq2_rms_residual_nm': _per_joint(fits, n, 'eq2_rms_residual_nm'),
            'friction_p_value': _per_joint(fits, n, 'p_value'),
            'physically_consistent_bodies': consistent,
            'recorded_s': float(sum(r.size for r in run.recordings)) * run.trajectories[0].dt_s,
            'run_wall_time_s': run.wall_time_s}
    return IdentifiedModel(dynamics.model_name, tuple(dynamics.joint_names), law,
                           tuple(laws), std, eq2, ripple, tuple(order), tuple(amp_std),
                           base.base_names(), inertial.beta, inertial.std, theta, info,
                           tuple(noise) if all(x > 0.0 for x in noise) else ())


def _per_joint(fits: Sequence[JointFrictionFit], n: int, name: str) -> list[float]:
    out = [0.0] * n
    for f in fits:
        out[f.joint] = float(getattr(f, name))
    return out
