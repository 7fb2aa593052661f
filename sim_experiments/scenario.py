"""The scenario schema: what one simulated experiment run is (``config/scenarios/*.yaml``).

A *scenario* names everything a run needs: the scene (profile, seed, workpiece, start pose:
:mod:`sim_bridge.scene`), the motion, the start-up timing (DESIGN.md section 5), the observer
and the controller, and for experiment 4 the planning run and the iterative compensation;
``report`` says what ``dobhsmic report`` sweeps. Every section is a frozen dataclass that
validates its values; :mod:`sim_experiments.loading` reads a file with ``--set`` overrides
into a :class:`Scenario`.
"""

from __future__ import annotations

from collections.abc import Mapping
import dataclasses
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from dobhsmic.core.config import CONTROL_DT_S, DEFAULT_DESIRED_FORCE_N, StartupConfig
from dobhsmic.core.errors import ConfigError, describe, require
from dobhsmic.core.gain_sets import DEFAULT_GAIN_SET
from dobhsmic.core.trajectory import TrajectorySettings
from sim_bridge.scene import DEFAULT_ARM, DEFAULT_PROFILE, DEFAULT_SEED, StartSpec, WorkpieceSpec

Array = NDArray[np.float64]

CONTROLLER_TYPES = ('none', 'hsmic', 'impedance', 'proportional')
FORCE_SOURCES = ('observer', 'sensor')
OBSERVER_MODELS = ('nominal', 'true')

__all__ = ['CONTROL_DT_S', 'CONTROLLER_TYPES', 'FORCE_SOURCES', 'OBSERVER_MODELS',
           'CompensationSpec', 'ControllerSpec', 'MotionSpec', 'ObserverSpec', 'PlanningSpec',
           'ReportSpec', 'Scenario', 'StartSpec', 'TimingSpec', 'WorkpieceSpec']


@dataclass(frozen=True)
class MotionSpec:
    """The planned linear tool motion (base frame), at constant orientation.

    Attributes:
        direction: Direction of motion in ``base_link`` (normalised here; z ignored for the
            curved workpiece, whose height follows the recorded planning path).
        length_m: Path length.
        speed_m_s: Cruise speed (the paper: 10 mm/s).
        hold_after_s: Time the reference holds the end pose after the motion (recorded,
            outside the metrics window).
        blend_s: Duration of the planned trajectory's smooth start and stop (the trapezoid
            blends of :class:`dobhsmic.core.trajectory.TimeScaling`, speed
            ``v_c (3 tau^2 - 2 tau^3)``); the motion lasts ``length / speed + blend_s`` and the
            metrics window runs to its end, deceleration included.

    The defaults are those of :class:`dobhsmic.core.trajectory.TrajectorySettings`.
    """

    direction: tuple[float, ...] = TrajectorySettings.direction
    length_m: float = TrajectorySettings.length_m
    speed_m_s: float = TrajectorySettings.speed_m_s
    hold_after_s: float = 0.0
    blend_s: float = TrajectorySettings.blend_s

    def __post_init__(self) -> None:
        require(len(self.direction) == 3 and float(np.linalg.norm(self.direction)) > 0.0,
                ConfigError, f'motion.direction: expected 3 numbers, not all zero, '
                f'got {list(self.direction)}')
        require(self.length_m > 0.0, ConfigError,
                f'motion.length_m: expected > 0, got {self.length_m}')
        require(0.0 < self.speed_m_s <= 0.1, ConfigError,
                f'motion.speed_m_s: expected 0 < value <= 0.1, got {self.speed_m_s}')
        require(self.hold_after_s >= 0.0, ConfigError,
                f'motion.hold_after_s: expected >= 0, got {self.hold_after_s}')
        require(0.05 <= self.blend_s <= 5.0, ConfigError,
                f'motion.blend_s: expected 0.05 <= value <= 5 s, got {self.blend_s}')

    @property
    def unit_direction(self) -> Array:
        """The normalised direction of motion."""
        d = np.asarray(self.direction, dtype=float)
        return d / float(np.linalg.norm(d))


@dataclass(frozen=True)
class TimingSpec:
    """Start-up and metrics timing (DESIGN.md section 5), seconds after motion start.

    Attributes:
        engage_delay_s: The controller engages this long after the motion (and observer) start.
        ramp_s: Its adjustment is limited (ramped) during this long after engaging.
        window_start_s: Start of the metrics window; it ends with the motion.
    """

    engage_delay_s: float = StartupConfig.engage_delay_s
    ramp_s: float = StartupConfig.ramp_s
    window_start_s: float = 6.0

    def __post_init__(self) -> None:
        require(self.engage_delay_s >= 0.0, ConfigError,
                f'timing.engage_delay_s: expected >= 0, got {self.engage_delay_s}')
        require(self.ramp_s >= 0.0, ConfigError,
                f'timing.ramp_s: expected >= 0, got {self.ramp_s}')
        require(self.window_start_s >= 0.0, ConfigError,
                f'timing.window_start_s: expected >= 0, got {self.window_start_s}')


@dataclass(frozen=True)
class ObserverSpec:
    """The momentum observer of the run.

    Attributes:
        model: ``'nominal'`` (the profile's nominal URDF and friction) or ``'true'``.
        gain_set: Gain set whose ``observer`` section gives K_I (``null``: the controller's).
        compensation_file: Torque compensation (``.npz``) the observer loads, or ``null``.
        k_i: Explicit K_I diagonal (6 values > 0), 1/s, overriding the gain set's
            (``null``: the gain set's). Results name it ``custom`` and list the values.
        sign_velocity_rad_s: Velocity scale of the smooth ``sgn`` in the nominal eq. 2
            friction, ``tanh(dq / scale)``, rad/s (``null``: the library default 0.001). A
            modelling choice of eq. 2's ``sgn``; f1 and f2 stay the profile's nominal values.
        free_space_calibration: Before the run, run the same planned motion lifted
            ``calibration_lift_m`` above the workpiece (no contact), record the observer
            residual there (pure model error: gravity, friction incl. Stribeck, inertia) and
            load it as the observer's torque compensation (:func:`free_space_calibration`).
            No F/T sensor is involved.
        calibration_lift_m: Height of the calibration motion above the contact path, m.
        calibration_gain_per_s: K_I (all joints) of the calibration run's observer, 1/s (high:
            its residual follows the model error with a lag of ``1 / gain``).
        calibration_smoothing_s: Centred moving average of the calibration residual (removes
            noise and the torque ripple of the fast joints), s.
        calibration_noise_seed_offset: The calibration run draws its noise from
            ``seed + offset`` (the robot, including its ripple phases, is the scenario's).
        calibration_ripple_order: Torque-ripple order of the motors per motor revolution
            (a motor datasheet figure: 6 for the 3-phase AC servos of this arm); the ripple's
            amplitude and phase are identified from the calibration run (:func:`ripple_fit`)
            and the table is corrected for the ripple phase at the contact configuration.
            0 disables the ripple model.
        identified_model: Identified-model file (``dobhsmic identify``) the observer and
            the controller load, ``auto`` to identify the scenario's robot first (cached per
            arm, profile and seed: :mod:`sim_experiments.identification_run`), or ``null``.
        identified_friction_law: ``selected`` (the law the identification chose per joint,
            eq. 2 + Stribeck where the data need it) or ``eq2`` (the eq. 2 fit of the same
            sweeps: the paper's law with identified parameters).
        friction_velocity_window: Velocity the observer's friction is evaluated at: 0 the
            velocity signal, ``m >= 1`` the encoder difference over ``m`` samples.
        contact_point_tool0_m: Estimate the wrench as a force through this tool0 point (the
            tool tip, :mod:`dobhsmic.core.contact_wrench`), weighted by the identified effort
            noise; ``null`` for ``J^-T r`` (eq. 11).
    """

    model: str = 'nominal'
    gain_set: str | None = None
    compensation_file: str | None = None
    k_i: tuple[float, ...] | None = None
    sign_velocity_rad_s: float | None = None
    free_space_calibration: bool = False
    calibration_lift_m: float = 0.02
    calibration_gain_per_s: float = 50.0
    calibration_smoothing_s: float = 0.3
    calibration_noise_seed_offset: int = 1000
    calibration_ripple_order: int = 6
    identified_model: str | None = None
    identified_friction_law: str = 'selected'
    friction_velocity_window: int = 0
    contact_point_tool0_m: tuple[float, ...] | None = None

    def __post_init__(self) -> None:
        require(self.model in OBSERVER_MODELS, ConfigError,
                f'observer.model: expected one of {", ".join(OBSERVER_MODELS)}, '
                f'got {self.model!r}')
        if self.k_i is not None:
            require(all(v > 0.0 for v in self.k_i), ConfigError,
                    f'observer.k_i: expected {len(self.k_i)} values > 0 (one per joint), got '
                    f'{list(self.k_i)}')
        if self.sign_velocity_rad_s is not None:
            require(0.0 < self.sign_velocity_rad_s <= 0.1, ConfigError,
                    'observer.sign_velocity_rad_s: expected 0 < value <= 0.1 rad/s, got '
                    f'{self.sign_velocity_rad_s}')
        require(self.identified_friction_law in ('selected', 'eq2'), ConfigError,
                "observer.identified_friction_law: expected 'selected' or 'eq2', got "
                f'{self.identified_friction_law!r}')
        require(self.contact_point_tool0_m is None or len(self.contact_point_tool0_m) == 3,
                ConfigError, 'observer.contact_point_tool0_m: expected 3 numbers or null, got '
                f'{self.contact_point_tool0_m}')
        require(self.friction_velocity_window >= 0, ConfigError,
                'observer.friction_velocity_window: expected an integer >= 0, got '
                f'{self.friction_velocity_window}')
        require(0.002 <= self.calibration_lift_m <= 0.1, ConfigError,
                'observer.calibration_lift_m: expected 0.002 <= value <= 0.1 m, got '
                f'{self.calibration_lift_m}')
        require(1.0 <= self.calibration_gain_per_s <= 1000.0, ConfigError,
                'observer.calibration_gain_per_s: expected 1 <= value <= 1000, got '
                f'{self.calibration_gain_per_s}')
        require(0.0 <= self.calibration_smoothing_s <= 2.0, ConfigError,
                'observer.calibration_smoothing_s: expected 0 <= value <= 2 s, got '
                f'{self.calibration_smoothing_s}')
        require(self.calibration_noise_seed_offset >= 0, ConfigError,
                'observer.calibration_noise_seed_offset: expected >= 0, got '
                f'{self.calibration_noise_seed_offset}')
        require(0 <= self.calibration_ripple_order <= 100, ConfigError,
                'observer.calibration_ripple_order: expected 0 <= value <= 100, got '
                f'{self.calibration_ripple_order}')
        require(not (self.free_space_calibration and self.compensation_file), ConfigError,
                'observer: expected free_space_calibration or compensation_file, got both')


@dataclass(frozen=True)
class ControllerSpec:
    """The force controller of the run.

    Attributes:
        type: ``'none'`` (follow the planned motion), ``'hsmic'``, ``'impedance'`` or
            ``'proportional'``.
        force_source: ``'observer'`` or ``'sensor'`` (the F/T sensor in tool0, eq. 12).
        desired_force_n: Desired tool0 Fz (negative presses onto the workpiece).
        gain_set: Name of ``config/gain_sets/NAME.yaml`` or a path.
    """

    type: str = 'none'
    force_source: str = 'observer'
    desired_force_n: float = DEFAULT_DESIRED_FORCE_N
    gain_set: str = DEFAULT_GAIN_SET

    def __post_init__(self) -> None:
        require(self.type in CONTROLLER_TYPES, ConfigError,
                f'controller.type: expected one of {", ".join(CONTROLLER_TYPES)}, '
                f'got {self.type!r}')
        require(self.force_source in FORCE_SOURCES, ConfigError,
                f'controller.force_source: expected one of {", ".join(FORCE_SOURCES)}, '
                f'got {self.force_source!r}')
        require(-200.0 <= self.desired_force_n <= 0.0, ConfigError,
                f'controller.desired_force_n: expected -200 <= value <= 0 N, '
                f'got {self.desired_force_n}')


@dataclass(frozen=True)
class PlanningSpec:
    """Experiment 4: how the planned trajectory is recorded before the force-control runs.

    Attributes:
        enabled: Record the planning trajectory first (the recorded tool path becomes the
            planned trajectory of the run).
        controller: The controller of the planning run (the paper: sensor-fed proportional).
        force_source: Its force input.
        desired_force_n: Its desired force (the paper: -15 N).
        gain_set: Its gain set.
        smoothing_s: Moving-average length applied to the recorded path before use.
    """

    enabled: bool = False
    controller: str = 'proportional'
    force_source: str = 'sensor'
    desired_force_n: float = -15.0
    gain_set: str = DEFAULT_GAIN_SET
    smoothing_s: float = 0.2

    def __post_init__(self) -> None:
        require(self.controller in CONTROLLER_TYPES, ConfigError,
                f'planning.controller: expected one of {", ".join(CONTROLLER_TYPES)}, '
                f'got {self.controller!r}')
        require(self.force_source in FORCE_SOURCES, ConfigError,
                f'planning.force_source: expected one of {", ".join(FORCE_SOURCES)}, '
                f'got {self.force_source!r}')
        require(self.smoothing_s >= 0.0, ConfigError,
                f'planning.smoothing_s: expected >= 0, got {self.smoothing_s}')


@dataclass(frozen=True)
class CompensationSpec:
    """Experiment 4: the iterative compensation (paper steps 1-3).

    Attributes:
        iterations: Number of compensation iterations (the paper: 8).
        bins: Number of path bins the compensation is tabulated on.
        gain: Fraction of each iteration's correction that is accumulated (1: all of it).
    """

    iterations: int = 8
    bins: int = 150
    gain: float = 1.0

    def __post_init__(self) -> None:
        require(0 <= self.iterations <= 50, ConfigError,
                f'compensation.iterations: expected 0..50, got {self.iterations}')
        require(self.bins >= 2, ConfigError,
                f'compensation.bins: expected >= 2, got {self.bins}')
        require(0.0 < self.gain <= 1.0, ConfigError,
                f'compensation.gain: expected 0 < value <= 1, got {self.gain}')


@dataclass(frozen=True)
class ReportSpec:
    """What ``dobhsmic report`` runs for this scenario.

    Attributes:
        desired_forces_n: Desired forces of the sweep (experiments 2 and 3).
        compare_impedance: Also run the ordinary impedance controller with the same settings.
        observer_variants: Experiment 1: named observer variants, each a list of
            ``dotted.key=value`` overrides of the scenario (``{paper: []}`` when empty).
    """

    desired_forces_n: tuple[float, ...] = ()
    compare_impedance: bool = False
    observer_variants: Mapping[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        for name, overrides in self.observer_variants.items():
            require(isinstance(overrides, (list, tuple))
                    and all(isinstance(o, str) and '=' in o for o in overrides), ConfigError,
                    f'report.observer_variants.{name}: expected a list of dotted.key=value '
                    f'strings, got {describe(overrides)}')


@dataclass(frozen=True)
class Scenario:
    """A validated scenario (``config/scenarios/*.yaml`` plus overrides).

    Attributes:
        name: Scenario name (``exp1`` .. ``exp4``).
        description: One line for humans.
        arm: The simulated arm (``config/arms/<name>.yaml``; the scenarios are written for
            the RB03A1-like arm and the arm's ``cell_offset_m`` places them in its reach).
        profile: Simulation profile name or path (DESIGN.md section 7).
        seed: The one seed of every random draw.
        workpiece: The workpiece.
        start: Initial pose and penetration.
        motion: The planned motion.
        timing: Start-up timing and metrics window.
        observer: Observer settings.
        controller: Controller settings.
        planning: Experiment 4 planning run.
        compensation: Experiment 4 iterative compensation.
        report: What the report sweeps.
        source_file: The YAML file the scenario came from ('' when built in code).
    """

    name: str
    description: str = ''
    arm: str = DEFAULT_ARM
    profile: str = DEFAULT_PROFILE
    seed: int = DEFAULT_SEED
    workpiece: WorkpieceSpec = field(default_factory=WorkpieceSpec)
    start: StartSpec = field(default_factory=StartSpec)
    motion: MotionSpec = field(default_factory=MotionSpec)
    timing: TimingSpec = field(default_factory=TimingSpec)
    observer: ObserverSpec = field(default_factory=ObserverSpec)
    controller: ControllerSpec = field(default_factory=ControllerSpec)
    planning: PlanningSpec = field(default_factory=PlanningSpec)
    compensation: CompensationSpec = field(default_factory=CompensationSpec)
    report: ReportSpec = field(default_factory=ReportSpec)
    source_file: str = ''

    def __post_init__(self) -> None:
        require(bool(self.name), ConfigError, 'name: expected a non-empty name, got none')
        if self.observer.k_i is not None:
            from sim_bridge.arm import load_sim_arm

            n = load_sim_arm(self.arm).n
            require(len(self.observer.k_i) == n, ConfigError,
                    f'observer.k_i: expected {n} values > 0 (one per joint of {self.arm}), got '
                    f'{list(self.observer.k_i)}')
        require(self.seed >= 0, ConfigError, f'seed: expected >= 0, got {self.seed}')
        require(self.timing.window_start_s < self.motion_duration_s, ConfigError,
                f'timing.window_start_s: expected < the motion duration '
                f'{self.motion_duration_s:.3f} s, got {self.timing.window_start_s}')

    @property
    def motion_duration_s(self) -> float:
        """Duration of the motion at cruise speed (the trajectory's smooth timing aside)."""
        return self.motion.length_m / self.motion.speed_m_s

    def replace(self, **changes: Any) -> Scenario:
        """Return a copy with top-level fields (or nested ``section__field``) changed."""
        nested: dict[str, dict[str, Any]] = {}
        top: dict[str, Any] = {}
        for key, value in changes.items():
            if '__' in key:
                section, name = key.split('__', 1)
                nested.setdefault(section, {})[name] = value
            else:
                top[key] = value
        for section, values in nested.items():
            top[section] = dataclasses.replace(getattr(self, section), **values)
        return dataclasses.replace(self, **top)

    def to_dict(self) -> dict[str, Any]:
        """Plain-data form (for metrics.json and the bag's metadata)."""
        return _plain(dataclasses.asdict(self))


def _plain(value: Any) -> Any:
    if isinstance(value, Mapping):
        return {str(k): _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    return value
