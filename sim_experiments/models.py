"""What a scenario's observer and controller are built from: their core settings.

:func:`observer_settings` and :func:`controller_settings` turn a scenario into the
:class:`dobhsmic.core.builder.ObserverSettings` and
:class:`dobhsmic.core.builder.ControllerSettings` the core builder takes: the nominal model
(URDF) of the profile and arm and its eq. 2 friction, K_I, the controller, the start-up
timing and the straight planned motion. The in-process runner builds from them; the ROS run
(:mod:`sim_experiments.ros_run`) hands the same settings to the nodes as their parameters,
so both build the same observer and pipeline. Also here: the model's dynamics of any arm,
the torque compensation file and the labels that name the observer variant of a run in
metrics.json.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from dobhsmic.core.builder import ControllerSettings, ObserverSettings, TrajectorySettings
from dobhsmic.core.config import CONTROL_DT_S, StartupConfig
from dobhsmic.core.errors import ConfigError, require
from dobhsmic.core.friction import FrictionModel
from dobhsmic.core.paths import share_file
from sim_bridge.scene import DEFAULT_ARM
from sim_experiments.scenario import Scenario
from sim_experiments.world import scenario_profile

Array = NDArray[np.float64]

COMPENSATION_KINDS = ('none', 'free_space_calibration', 'iterative_ft',
                      'calibrated_iterative_ft', 'file', 'given')


def nominal_urdf(profile_name: str, model: str = 'nominal', arm: str = DEFAULT_ARM) -> Path:
    """URDF of the observer/controller model for a profile (and arm).

    RB03A1-like arm: ``'true'`` (or a profile whose nominal model equals the true one, such as
    ``ideal``) gives ``description/rb03a1_like.urdf``; otherwise
    ``description/rb03a1_like_nominal_<name>.urdf`` (shipped for ``paper_like``), generated
    into ``results/description/`` when missing. A URDF arm (``config/arms/<arm>.yaml``):
    its URDF with the tool, perturbed by the arm-scaled profile
    (:func:`sim_bridge.urdf_nominal.nominal_urdf`), written to
    ``results/description/<arm>_<nominal_name|true>.urdf``.

    Args:
        profile_name: Profile name or YAML path.
        model: ``'nominal'`` or ``'true'``.
        arm: The arm.

    Returns:
        The URDF path.
    """
    from dobhsmic.core import description

    if arm != DEFAULT_ARM:
        return _arm_urdf(profile_name, model, arm)
    if model == 'true':
        return share_file('description/rb03a1_like.urdf')
    pert = description.load_profile_perturbation(profile_name)
    if pert.link_mass_scale == (1.0,) * 6 and pert.com_shift_m == 0.0 and (
            pert.tool_mass_kg is None
            or abs(pert.tool_mass_kg - description.load_spec().tool.mass_kg) < 1e-12):
        return share_file('description/rb03a1_like.urdf')
    stem = Path(profile_name).stem
    try:
        return share_file(f'description/rb03a1_like_nominal_{stem}.urdf')
    except ConfigError:
        out = Path('results/description') / f'rb03a1_like_nominal_{stem}.urdf'
        out.parent.mkdir(parents=True, exist_ok=True)
        spec = description.nominal_spec(description.load_spec(), pert)
        out.write_text(description.generate_urdf(spec), encoding='utf-8')
        return out


def _arm_urdf(profile_name: str, model: str, arm: str) -> Path:
    """The nominal (or true) URDF of a URDF arm, written under ``results/description``."""
    from sim_bridge.arm import load_sim_arm
    from sim_bridge.profile import SimProfile
    from sim_bridge.urdf_nominal import nominal_urdf as perturbed_urdf

    sim_arm = load_sim_arm(arm)
    require(sim_arm.urdf_true is not None, ConfigError,
            f'arm {arm!r}: expected a URDF arm (simulation.builder: urdf), got builder '
            f'{sim_arm.builder!r}')
    if model == 'true':
        text, stem = str(sim_arm.urdf_true), 'true'
    else:
        profile = sim_arm.scale_profile(SimProfile.load(profile_name))
        text, stem = perturbed_urdf(sim_arm, profile.nominal_model), Path(profile_name).stem
    out = Path('results/description') / f'{sim_arm.name}_nominal_{stem}.urdf'
    out.parent.mkdir(parents=True, exist_ok=True)
    if not out.exists() or out.read_text(encoding='utf-8') != text:
        out.write_text(text, encoding='utf-8')
    return out


def model_dynamics(scenario: Scenario) -> Any:
    """A fresh :class:`RobotDynamics` of the scenario's observer/controller model.

    :func:`dobhsmic.core.builder.build_dynamics` of the settings' model (the nodes build the
    same): the nominal URDF, with the arm YAML off the RB03A1-like arm.
    """
    from dobhsmic.core.builder import build_dynamics

    return build_dynamics(ObserverSettings(**_model(scenario)))


def nominal_friction(profile: Any, model: str = 'nominal') -> Any:
    """Eq. 2 friction of the observer: f2 = coulomb_scale f_c, f1 = viscous_scale f_v.

    For ``paper_like`` that is f2 = 0.8 f_c and f1 = 1.2 f_v (DESIGN.md section 7); with
    ``model='true'`` the scales are 1 (no Stribeck, which eq. 2 cannot express).

    Args:
        profile: A loaded ``SimProfile``.
        model: ``'nominal'`` or ``'true'``.

    Returns:
        A :class:`dobhsmic.core.friction.FrictionModel`.
    """
    nom = profile.nominal_model
    cs, vs = (1.0, 1.0) if model == 'true' else (nom.coulomb_scale, nom.viscous_scale)
    return FrictionModel(viscous_nm_s_rad=vs * np.asarray(profile.friction.viscous_nm_s_rad),
                         coulomb_nm=cs * np.asarray(profile.friction.coulomb_nm))


def observer_friction(scenario: Scenario, profile: Any) -> Any:
    """The observer's eq. 2 friction: :func:`nominal_friction` with the scenario's sign scale.

    Args:
        scenario: The scenario (``observer.model``, ``observer.sign_velocity_rad_s``).
        profile: A loaded ``SimProfile``.

    Returns:
        A :class:`dobhsmic.core.friction.FrictionModel` (f1, f2 unchanged).
    """
    base = nominal_friction(profile, scenario.observer.model)
    scale = scenario.observer.sign_velocity_rad_s
    if scale is None:
        return base
    return FrictionModel(viscous_nm_s_rad=base.viscous, coulomb_nm=base.coulomb,
                         sign_velocity_rad_s=scale)


def observer_gain_label(scenario: Scenario) -> str:
    """Name of the observer's K_I: the gain set's name, or ``custom`` for ``observer.k_i``."""
    if scenario.observer.k_i is not None:
        return 'custom'
    return scenario.observer.gain_set or scenario.controller.gain_set


def observer_variant(scenario: Scenario, compensation_kind: str,
                     compensation_iterations: int = 0) -> dict[str, Any]:
    """The label of the observer variant of a run (recorded in metrics.json).

    Args:
        scenario: The scenario.
        compensation_kind: One of :data:`COMPENSATION_KINDS`.
        compensation_iterations: Iterations of an ``iterative_ft`` compensation.

    Returns:
        ``{label, gain_set, k_i_per_s, sign_velocity_rad_s, compensation}``; ``label`` reads
        e.g. ``'K_I paper, sgn scale 0.001 rad/s, free-space calibration'``.
    """
    gains = observer_gains(scenario)
    scale = (scenario.observer.sign_velocity_rad_s
             if scenario.observer.sign_velocity_rad_s is not None
             else FrictionModel().sign_velocity_rad_s)
    gain_label = observer_gain_label(scenario)
    if gain_label == 'custom':
        gain_label = 'custom [' + ', '.join(f'{g:g}' for g in gains) + ']'
    comp_text = {'none': 'no compensation',
                 'free_space_calibration': 'free-space calibration',
                 'iterative_ft': f'iterative F/T compensation ({compensation_iterations} it.)',
                 'calibrated_iterative_ft': 'free-space calibration + iterative F/T '
                 f'compensation ({compensation_iterations} it.)',
                 'file': 'compensation file', 'given': 'compensation table'}[compensation_kind]
    model_text = ''
    obs = scenario.observer
    if obs.identified_model is not None:
        law = 'eq. 2 fit' if obs.identified_friction_law == 'eq2' else 'selected law'
        model_text = f'identified model ({obs.identified_model}, friction {law}), '
    if obs.friction_velocity_window:
        model_text += f'friction at the {obs.friction_velocity_window}-sample encoder velocity, '
    if obs.contact_point_tool0_m is not None:
        model_text += 'point-contact wrench, '
    return {'label': f'K_I {gain_label}, {model_text}sgn scale {scale:g} rad/s, {comp_text}',
            'gain_set': observer_gain_label(scenario), 'k_i_per_s': gains.tolist(),
            'sign_velocity_rad_s': float(scale), 'compensation': compensation_kind,
            'identified_model': obs.identified_model,
            'friction_velocity_window': obs.friction_velocity_window,
            'contact_point_tool0_m': (None if obs.contact_point_tool0_m is None
                                      else list(obs.contact_point_tool0_m))}


def observer_gains(scenario: Scenario) -> Array:
    """K_I of the observer (n,), 1/s.

    ``observer.k_i`` (one per joint of the arm), else ``observer.gain_set`` (default: the
    controller's gain set; a set without an observer section falls back to ``paper``). A gain
    set's six values are the RB03A1-like arm's; another arm's joint ``j`` takes that of RB03A1
    joint ``reference_joint[j]`` (``simulation.profile_scaling`` of the arm YAML).
    """
    from sim_bridge.arm import load_sim_arm

    if scenario.observer.k_i is not None:
        return np.asarray(scenario.observer.k_i, dtype=np.float64)
    return np.asarray(_gain_set_k_i(scenario)[list(load_sim_arm(scenario.arm).reference_joint)],
                      dtype=np.float64)


def _gain_set_k_i(scenario: Scenario) -> Array:
    """The six K_I of the scenario's gain set (the RB03A1-like arm's joints)."""
    gain_set = scenario.observer.gain_set or scenario.controller.gain_set
    return np.asarray(ObserverSettings(gain_set=gain_set).gains(), dtype=np.float64)


def _model(scenario: Scenario) -> dict[str, Any]:
    """The settings naming the scenario's model: nominal URDF, arm YAML off the RB03A1 arm.

    An arm YAML gives the joints, frames and drive data of its URDF.
    """
    urdf = str(nominal_urdf(scenario.profile, scenario.observer.model, scenario.arm).resolve())
    return {'model_file': urdf, **({} if scenario.arm == DEFAULT_ARM else {'arm': scenario.arm})}


def observer_settings(scenario: Scenario, profile: Any = None) -> ObserverSettings:
    """The observer's core settings for ``scenario`` (what the observer node is given too).

    Args:
        scenario: The scenario (``observer.*``, ``controller.gain_set``, ``arm``).
        profile: Its loaded ``SimProfile`` (None: loaded here).

    Returns:
        Nominal URDF and friction of the profile, K_I (:func:`observer_gains`), the control
        period and the compensation file.
    """
    profile = scenario_profile(scenario) if profile is None else profile
    obs = scenario.observer
    return ObserverSettings(
        gain_set=obs.gain_set or scenario.controller.gain_set,
        gains_per_s=tuple(float(v) for v in observer_gains(scenario)), dt_s=CONTROL_DT_S,
        friction=observer_friction(scenario, profile),
        compensation_file=obs.compensation_file or '',
        identified_model_file=identified_model_file(scenario),
        identified_friction_law=obs.identified_friction_law,
        friction_velocity_window=obs.friction_velocity_window,
        contact_point_tool0_m=tuple(float(v) for v in obs.contact_point_tool0_m or ()),
        **_model(scenario))


def identified_model_file(scenario: Scenario) -> str:
    """The identified-model file of ``observer.identified_model`` ('' for none).

    ``auto`` identifies the scenario's robot first (cached per arm, profile and seed,
    :mod:`sim_experiments.identification_run`); a path is used as given (resolved).
    """
    name = scenario.observer.identified_model
    if name is None:
        return ''
    if name == 'auto':
        from sim_experiments.identification_run import identify_scenario_robot

        return str(identify_scenario_robot(scenario)[1].resolve())
    return str(Path(name).resolve())


def controller_settings(scenario: Scenario, q_start: Any = ()) -> ControllerSettings:
    """The controller's core settings for ``scenario`` (what the controller node is given).

    Args:
        scenario: The scenario (``controller.*``, ``timing``, ``motion``, ``arm``).
        q_start: The start joints (rad) for a node, which takes them from its parameters;
            the in-process runner passes them to the builder instead.

    Returns:
        Nominal URDF, controller type, gain set, desired force, start-up timing, force input
        and the straight planned motion.
    """
    ctrl, motion = scenario.controller, scenario.motion
    direction = (float(motion.direction[0]), float(motion.direction[1]),
                 float(motion.direction[2]))
    return ControllerSettings(
        controller_type=ctrl.type, q_start=tuple(float(v) for v in q_start),
        gain_set=ctrl.gain_set, desired_force_n=ctrl.desired_force_n, dt_s=CONTROL_DT_S,
        trajectory=TrajectorySettings(direction=direction, length_m=motion.length_m,
                                      speed_m_s=motion.speed_m_s, blend_s=motion.blend_s),
        startup=StartupConfig(engage_delay_s=scenario.timing.engage_delay_s,
                              ramp_s=scenario.timing.ramp_s),
        wrench_source=ctrl.force_source, identified_model_file=identified_model_file(scenario),
        **_model(scenario))


def load_compensation(scenario: Scenario) -> Any:
    """The scenario's ``observer.compensation_file`` as a TorqueCompensation (or None)."""
    from dobhsmic.core.observer import TorqueCompensation

    if not scenario.observer.compensation_file:
        return None
    path = Path(scenario.observer.compensation_file)
    if not path.exists():
        raise ConfigError(f'observer.compensation_file: expected an existing file, got '
                          f'{str(path)!r}')
    return TorqueCompensation.load(path)
