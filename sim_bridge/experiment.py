"""In-process scenario runner: the paper's experiments without ROS (``dobhsmic experiment``).

A *scenario* (``config/scenarios/*.yaml``) names everything a run needs: profile, seed,
workpiece, start pose, motion, start-up timing (DESIGN.md section 5), observer model and
controller. :func:`load_scenario` reads one, deep-merges ``--set dotted.key=value`` overrides
and validates the result into a frozen :class:`Scenario`.

:func:`run_experiment` runs it. Every 1 ms control cycle ``k`` does exactly what the lockstep
ROS run does across its three nodes, in the same order, so both agree sample by sample:

1. ``signals_k``: the simulator's signals after cycle ``k`` (``k = 0``: the initial state);
2. ``observer.update(q, dq, tau)`` (the momentum observer on the nominal model);
3. ``wrench_k``: the observer's estimate, or the F/T sensor through ``FtSensorAdapter``;
4. ``ForceControlPipeline.step(t, q, dq, wrench_k)`` -> ``command_k``;
5. ``sim.step(command_k)`` -> ``signals_{k+1}``.

Time ``t = 0`` is the start of the motion (and of the observer); the controller engages
``timing.engage_delay_s`` later, its adjustment is ramped for ``timing.ramp_s`` and the
metrics window runs from ``timing.window_start_s`` to the end of the motion.

Outputs in ``out_dir``: ``metrics.json`` (DESIGN.md section 9), ``run.mcap`` (rosbag2 MCAP
with the topics of the ROS run), ``series.npz`` (every recorded signal) and PNG plots.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
import copy
import dataclasses
from dataclasses import dataclass, field
import math
from pathlib import Path
import types
import typing
from typing import Any, Union

import numpy as np
from numpy.typing import NDArray
import yaml

from dobhsmic.core.errors import ConfigError, describe, require
from dobhsmic.core.paths import share_file

Array = NDArray[np.float64]

CONTROLLER_TYPES = ('none', 'hsmic', 'impedance', 'proportional')
FORCE_SOURCES = ('observer', 'sensor')
OBSERVER_MODELS = ('nominal', 'true')
WORKPIECE_TYPES = ('planar', 'curved')
CONTROL_DT_S = 0.001


# ----------------------------------------------------------------------------- scenario


@dataclass(frozen=True)
class WorkpieceSpec:
    """Which workpiece the world holds and where (``sim_bridge.world``).

    Attributes:
        type: ``'planar'`` (experiments 1-3, ``PlanarWorkpiece``) or ``'curved'``
            (experiment 4, ``CurvedWorkpiece``).
        height_m: Planar: height of the top face; curved: height of the apex (``base_link``).
        params: Further keyword arguments of the workpiece class (``centre_xy_m``,
            ``size_xy_m``, ``thickness_m`` / ``apex_xy_m``, ``radius_m``), checked against its
            fields.
        stiffness_n_m: Normal contact stiffness of this workpiece, N/m (None: the profile's,
            20 kN/m for ``paper_like``). A variant, recorded in metrics.json
            (``contact_stiffness_n_m``); the profile file itself is never changed.
        friction_coefficient: Coulomb coefficient of this workpiece (None: the profile's).
    """

    type: str = 'planar'
    height_m: float = 0.25
    params: Mapping[str, Any] = field(default_factory=dict)
    stiffness_n_m: float | None = None
    friction_coefficient: float | None = None

    def __post_init__(self) -> None:
        require(self.type in WORKPIECE_TYPES, ConfigError,
                f'workpiece.type: expected one of {", ".join(WORKPIECE_TYPES)}, '
                f'got {self.type!r}')
        require(self.stiffness_n_m is None or (math.isfinite(self.stiffness_n_m)
                                               and self.stiffness_n_m > 0.0), ConfigError,
                f'workpiece.stiffness_n_m: expected a positive number or null, got '
                f'{self.stiffness_n_m!r}')
        require(self.friction_coefficient is None or (
            math.isfinite(self.friction_coefficient)
            and 0.0 <= self.friction_coefficient <= 2.0), ConfigError,
            f'workpiece.friction_coefficient: expected a number in [0, 2] or null, got '
            f'{self.friction_coefficient!r}')


@dataclass(frozen=True)
class StartSpec:
    """Initial pose: tool pointing down (tool0 Z = -base Z, tool0 X = base X).

    Attributes:
        tool_xy_m: Start point of the tool0 origin in ``base_link`` (x, y).
        penetration_m: Initial depth of the tool0 origin below the workpiece surface; at the
            ``paper_like`` contact stiffness of 20 kN/m, 1.5 mm gives about -30 N.
    """

    tool_xy_m: tuple[float, ...] = (0.30, -0.05)
    penetration_m: float = 0.0015

    def __post_init__(self) -> None:
        require(len(self.tool_xy_m) == 2, ConfigError,
                f'start.tool_xy_m: expected 2 numbers, got {list(self.tool_xy_m)}')
        require(0.0 <= self.penetration_m <= 0.01, ConfigError,
                f'start.penetration_m: expected 0 <= value <= 0.01 m, got {self.penetration_m}')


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
            metrics window runs to its end, deceleration included. 0.5 s unless a scenario
            says otherwise.
    """

    direction: tuple[float, ...] = (1.0, 0.0, 0.0)
    length_m: float = 0.15
    speed_m_s: float = 0.01
    hold_after_s: float = 0.0
    blend_s: float = 0.5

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

    engage_delay_s: float = 2.0
    ramp_s: float = 4.0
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

    def __post_init__(self) -> None:
        require(self.model in OBSERVER_MODELS, ConfigError,
                f'observer.model: expected one of {", ".join(OBSERVER_MODELS)}, '
                f'got {self.model!r}')
        if self.k_i is not None:
            require(len(self.k_i) == 6 and all(v > 0.0 for v in self.k_i), ConfigError,
                    f'observer.k_i: expected 6 values > 0, got {list(self.k_i)}')
        if self.sign_velocity_rad_s is not None:
            require(0.0 < self.sign_velocity_rad_s <= 0.1, ConfigError,
                    'observer.sign_velocity_rad_s: expected 0 < value <= 0.1 rad/s, got '
                    f'{self.sign_velocity_rad_s}')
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
    desired_force_n: float = -30.0
    gain_set: str = 'paper'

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
    gain_set: str = 'paper'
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
    profile: str = 'paper_like'
    seed: int = 0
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


def parse_override(text: str) -> tuple[list[str], Any]:
    """Split one ``dotted.key=value`` override; the value is parsed as YAML.

    Args:
        text: For example ``'controller.desired_force_n=-60'``.

    Returns:
        The key path and the parsed value.

    Raises:
        ConfigError: When there is no ``=`` or the key is empty.
    """
    key, sep, raw = text.partition('=')
    key = key.strip()
    require(bool(sep) and bool(key) and all(key.split('.')), ConfigError,
            f'--set: expected dotted.key=value, got {text!r}')
    try:
        value = yaml.safe_load(raw) if raw.strip() else None
    except yaml.YAMLError as exc:
        raise ConfigError(f'--set {key}: expected a YAML value, got {raw!r}') from exc
    return key.split('.'), value


def apply_overrides(raw: dict[str, Any], overrides: Sequence[str]) -> dict[str, Any]:
    """Deep-merge ``dotted.key=value`` overrides into a scenario mapping (a copy).

    Args:
        raw: The scenario as read from YAML.
        overrides: ``dotted.key=value`` strings; later ones win.

    Returns:
        The merged mapping (unknown keys are rejected later, by validation).

    Raises:
        ConfigError: When a path runs through a non-mapping value.
    """
    merged = copy.deepcopy(raw)
    for text in overrides:
        path, value = parse_override(text)
        node = merged
        for depth, part in enumerate(path[:-1]):
            child = node.get(part)
            if child is None:
                child = {}
                node[part] = child
            require(isinstance(child, dict), ConfigError,
                    f'--set {".".join(path)}: expected {".".join(path[:depth + 1])} to be a '
                    f'section, got {describe(child)}')
            node = child
        if isinstance(value, dict) and isinstance(node.get(path[-1]), dict):
            node[path[-1]] = _deep_merge(node[path[-1]], value)
        else:
            node[path[-1]] = value
    return merged


def _deep_merge(base: dict[str, Any], extra: Mapping[str, Any]) -> dict[str, Any]:
    out = copy.deepcopy(base)
    for key, value in extra.items():
        if isinstance(value, Mapping) and isinstance(out.get(key), dict):
            out[key] = _deep_merge(out[key], value)
        else:
            out[key] = copy.deepcopy(value)
    return out


def _convert(path: str, value: Any, hint: Any) -> Any:
    """Type-check and convert ``value`` against a dataclass field type ``hint``."""
    origin = typing.get_origin(hint)
    if origin in (Union, types.UnionType):
        options = typing.get_args(hint)
        if value is None and type(None) in options:
            return None
        errors = []
        for option in options:
            if option is type(None):
                continue
            try:
                return _convert(path, value, option)
            except ConfigError as exc:
                errors.append(str(exc))
        raise ConfigError(errors[0] if errors else f'{path}: expected a value, got None')
    if dataclasses.is_dataclass(hint) and isinstance(hint, type):
        require(isinstance(value, Mapping), ConfigError,
                f'{path}: expected a mapping, got {describe(value)}')
        return _build(hint, value, path)
    if hint is bool:
        require(isinstance(value, bool), ConfigError,
                f'{path}: expected true or false, got {describe(value)}')
        return value
    if hint is int:
        require(isinstance(value, int) and not isinstance(value, bool), ConfigError,
                f'{path}: expected an integer, got {describe(value)}')
        return int(value)
    if hint is float:
        ok = isinstance(value, (int, float)) and not isinstance(value, bool)
        require(ok and math.isfinite(float(value)), ConfigError,
                f'{path}: expected a finite number, got {describe(value)}')
        return float(value)
    if hint is str:
        require(isinstance(value, str), ConfigError,
                f'{path}: expected a string, got {describe(value)}')
        return value
    if origin is tuple:
        require(isinstance(value, (list, tuple)), ConfigError,
                f'{path}: expected a list, got {describe(value)}')
        item_hint = typing.get_args(hint)[0]
        return tuple(_convert(f'{path}[{i}]', v, item_hint) for i, v in enumerate(value))
    if origin is not None and issubclass(origin, Mapping):
        require(isinstance(value, Mapping), ConfigError,
                f'{path}: expected a mapping, got {describe(value)}')
        return dict(value)
    raise ConfigError(f'{path}: unsupported field type {hint!r}')  # pragma: no cover


def _build(cls: type, raw: Mapping[str, Any], prefix: str = '') -> Any:
    """Build dataclass ``cls`` from ``raw``, rejecting unknown keys and wrong types."""
    hints = typing.get_type_hints(cls)
    names = [f.name for f in dataclasses.fields(cls) if f.name != 'source_file']
    kwargs: dict[str, Any] = {}
    for key, value in raw.items():
        path = f'{prefix}.{key}' if prefix else str(key)
        if key not in names:
            raise ConfigError(f'{path}: expected one of {", ".join(names)}, got {key!r}')
        kwargs[key] = _convert(path, value, hints[key])
    missing = [f.name for f in dataclasses.fields(cls)
               if f.name not in kwargs and f.name != 'source_file'
               and f.default is dataclasses.MISSING
               and f.default_factory is dataclasses.MISSING]
    require(not missing, ConfigError,
            f'{prefix or "scenario"}: expected keys {", ".join(missing)}, got none')
    return cls(**kwargs)


def scenario_from_dict(raw: Mapping[str, Any], overrides: Sequence[str] = (),
                       source_file: str = '') -> Scenario:
    """Validate a scenario mapping (after deep-merging ``overrides``).

    Args:
        raw: The scenario mapping.
        overrides: ``dotted.key=value`` strings.
        source_file: Recorded in the result.

    Returns:
        The validated scenario.

    Raises:
        ConfigError: On unknown keys ("expected one of ..., got ..."), wrong types or values.
    """
    require(isinstance(raw, Mapping), ConfigError,
            f'scenario: expected a mapping, got {describe(raw)}')
    merged = apply_overrides(dict(raw), overrides)
    scenario = _build(Scenario, merged)
    return dataclasses.replace(scenario, source_file=source_file)


def resolve_scenario_path(path: str | Path) -> Path:
    """Find a scenario file: a path, or a name under ``config/scenarios/``.

    Args:
        path: ``'exp1'``, ``'exp1.yaml'`` or a path to a YAML file.

    Returns:
        The existing file.

    Raises:
        ConfigError: When no such file exists.
    """
    candidate = Path(path)
    if candidate.exists():
        return candidate.resolve()
    name = candidate.name if candidate.suffix in ('.yaml', '.yml') else f'{candidate.name}.yaml'
    try:
        return share_file(Path('config/scenarios') / name)
    except ConfigError:
        raise ConfigError(f'scenario: expected an existing YAML file or a name under '
                          f'config/scenarios/, got {str(path)!r}') from None


def load_scenario(path: str | Path, overrides: Sequence[str] = ()) -> Scenario:
    """Load and validate a scenario file with ``dotted.key=value`` overrides.

    Args:
        path: Scenario YAML path or a name under ``config/scenarios/`` (``'exp3'``).
        overrides: For example ``['controller.desired_force_n=-60', 'seed=3']``.

    Returns:
        The validated scenario.

    Raises:
        ConfigError: On a missing file, YAML errors, unknown keys or invalid values.
    """
    file = resolve_scenario_path(path)
    try:
        with open(file, encoding='utf-8') as stream:
            raw = yaml.safe_load(stream)
    except yaml.YAMLError as exc:
        raise ConfigError(f'{file}: expected valid YAML, got {exc}') from exc
    if raw is None:
        raw = {}
    require(isinstance(raw, dict), ConfigError,
            f'{file}: expected a mapping at the top level, got {describe(raw)}')
    try:
        return scenario_from_dict(raw, overrides, source_file=str(file))
    except ConfigError as exc:
        raise ConfigError(f'{file.name}: {exc}') from exc


# ----------------------------------------------------------------------------- progress


class Progress:
    """A single updating terminal line: sim time, percent and realtime factor.

    Quiet when the stream is not a terminal (or ``enabled`` is false).

    Args:
        label: Prefix of the line.
        total_s: Simulated time of the whole run.
        enabled: Show anything at all.
        stream: Where to write (default ``sys.stderr``).
    """

    def __init__(self, label: str, total_s: float, enabled: bool = True,
                 stream: Any = None) -> None:
        import sys
        import time

        self._time = time.perf_counter
        self._stream = sys.stderr if stream is None else stream
        isatty = getattr(self._stream, 'isatty', None)
        self.enabled = bool(enabled and isatty is not None and isatty())
        self.label = label
        self.total_s = max(total_s, 1e-9)
        self._start = self._time()
        self._last = -1.0

    def update(self, t_s: float, *, force: bool = False) -> None:
        """Redraw the line (at most 5 times a second unless ``force``)."""
        if not self.enabled:
            return
        now = self._time()
        if not force and now - self._last < 0.2:
            return
        self._last = now
        wall = max(now - self._start, 1e-9)
        pct = 100.0 * min(max(t_s / self.total_s, 0.0), 1.0)
        self._stream.write(f'\r{self.label}: t = {t_s:6.2f} / {self.total_s:.2f} s '
                           f'{pct:5.1f} %  realtime x{t_s / wall:5.2f}   ')
        self._stream.flush()

    def close(self, t_s: float) -> None:
        """Draw the final state and end the line."""
        if self.enabled:
            self.update(t_s, force=True)
            self._stream.write('\n')
            self._stream.flush()


# ----------------------------------------------------------------------------- bag

TOPIC_JOINT_STATES = '/joint_states'
TOPIC_OBSERVER_WRENCH = '/disturbance_observer/wrench'
TOPIC_FT_SENSOR = '/ft_sensor/wrench'
TOPIC_CONTACT = '/servo_bridge/contact_wrench'
TOPIC_COMMANDS = '/forward_position_controller/commands'
TOPIC_STATE = '/hsmic_controller/state'
PHASE_CODES = {'waiting': 0, 'ramp': 1, 'active': 2, 'backoff': 3, 'none': -1}
STATE_LABELS = ('force_error_n', 's_0', 's_1', 's_2', 's_3', 's_4', 's_5',
                'z_0', 'z_1', 'z_2', 'z_3', 'z_4', 'z_5', 'phase')


def _stamp(typestore: Any, t_s: float) -> Any:
    ns = int(round(t_s * 1e9))
    time_cls = typestore.types['builtin_interfaces/msg/Time']
    return time_cls(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


def _wrench_msg(typestore: Any, t_s: float, frame: str, w: Array) -> Any:
    t = typestore.types
    header = t['std_msgs/msg/Header'](stamp=_stamp(typestore, t_s), frame_id=frame)
    vec = t['geometry_msgs/msg/Vector3']
    wrench = t['geometry_msgs/msg/Wrench'](force=vec(x=float(w[0]), y=float(w[1]),
                                                     z=float(w[2])),
                                           torque=vec(x=float(w[3]), y=float(w[4]),
                                                      z=float(w[5])))
    return t['geometry_msgs/msg/WrenchStamped'](header=header, wrench=wrench)


def _array_msg(typestore: Any, values: Array, labels: Sequence[str] = ()) -> Any:
    t = typestore.types
    dims = [t['std_msgs/msg/MultiArrayDimension'](label=','.join(labels), size=len(values),
                                                  stride=len(values))] if labels else []
    layout = t['std_msgs/msg/MultiArrayLayout'](dim=dims, data_offset=0)
    return t['std_msgs/msg/Float64MultiArray'](layout=layout,
                                               data=np.asarray(values, dtype=np.float64))


def write_bag(path: Path, series: Mapping[str, Array], joint_names: Sequence[str]) -> Path:
    """Write the recorded series as a rosbag2 MCAP bag with the topics of the ROS run.

    Message ``k`` of every topic carries the sim time of cycle ``k`` in its header (and as
    the bag timestamp): ``/joint_states`` (encoder position, velocity signal, effort),
    ``/disturbance_observer/wrench`` (tool0), ``/ft_sensor/wrench`` (raw, ft_sensor frame),
    ``/servo_bridge/contact_wrench`` (exact, tool0), ``/forward_position_controller/commands``
    and ``/hsmic_controller/state`` (Float64MultiArray ``[force_error_n, s(6), z(6), phase]``,
    labels in the layout).

    Args:
        path: Bag directory to create (``DIR/run.mcap``); an existing one is replaced.
        series: The arrays of :class:`RunResult.series`.
        joint_names: Joint order of the vectors.

    Returns:
        The bag directory.
    """
    import shutil

    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import Stores, get_typestore

    if path.exists():
        shutil.rmtree(path) if path.is_dir() else path.unlink()
    store = get_typestore(Stores.ROS2_JAZZY)
    types_ = store.types
    t_s = series['t_s']
    with Writer(path, version=9, storage_plugin=StoragePlugin.MCAP) as writer:
        conns = {
            TOPIC_JOINT_STATES: writer.add_connection(
                TOPIC_JOINT_STATES, 'sensor_msgs/msg/JointState', typestore=store),
            TOPIC_OBSERVER_WRENCH: writer.add_connection(
                TOPIC_OBSERVER_WRENCH, 'geometry_msgs/msg/WrenchStamped', typestore=store),
            TOPIC_FT_SENSOR: writer.add_connection(
                TOPIC_FT_SENSOR, 'geometry_msgs/msg/WrenchStamped', typestore=store),
            TOPIC_CONTACT: writer.add_connection(
                TOPIC_CONTACT, 'geometry_msgs/msg/WrenchStamped', typestore=store),
            TOPIC_COMMANDS: writer.add_connection(
                TOPIC_COMMANDS, 'std_msgs/msg/Float64MultiArray', typestore=store),
            TOPIC_STATE: writer.add_connection(
                TOPIC_STATE, 'std_msgs/msg/Float64MultiArray', typestore=store),
        }
        names = list(joint_names)
        joint_state = types_['sensor_msgs/msg/JointState']
        header_cls = types_['std_msgs/msg/Header']
        state = np.column_stack([series['force_error_n'], series['s'], series['z'],
                                 series['phase']]).astype(np.float64)
        for k in range(len(t_s)):
            t = float(t_s[k])
            ns = int(round(t * 1e9))
            js = joint_state(header=header_cls(stamp=_stamp(store, t), frame_id=''),
                             name=names, position=np.asarray(series['q'][k], dtype=float),
                             velocity=np.asarray(series['dq'][k], dtype=float),
                             effort=np.asarray(series['tau'][k], dtype=float))
            msgs = (
                (TOPIC_JOINT_STATES, js, 'sensor_msgs/msg/JointState'),
                (TOPIC_OBSERVER_WRENCH,
                 _wrench_msg(store, t, 'tool0', series['observer_wrench'][k]),
                 'geometry_msgs/msg/WrenchStamped'),
                (TOPIC_FT_SENSOR, _wrench_msg(store, t, 'ft_sensor', series['ft_raw'][k]),
                 'geometry_msgs/msg/WrenchStamped'),
                (TOPIC_CONTACT, _wrench_msg(store, t, 'tool0', series['contact_tool0'][k]),
                 'geometry_msgs/msg/WrenchStamped'),
                (TOPIC_COMMANDS, _array_msg(store, series['command'][k]),
                 'std_msgs/msg/Float64MultiArray'),
                (TOPIC_STATE, _array_msg(store, state[k], STATE_LABELS),
                 'std_msgs/msg/Float64MultiArray'),
            )
            for topic, msg, msgtype in msgs:
                writer.write(conns[topic], ns, store.serialize_cdr(msg, msgtype))
    return path


# ----------------------------------------------------------------------------- world


def make_workpiece(spec: WorkpieceSpec) -> Any:
    """Build the simulator's workpiece object from a scenario's workpiece section.

    Args:
        spec: The workpiece section.

    Returns:
        A ``sim_bridge.world.PlanarWorkpiece`` or ``CurvedWorkpiece``.

    Raises:
        ConfigError: On a parameter the workpiece class does not have.
    """
    from sim_bridge import world

    cls: type = world.PlanarWorkpiece if spec.type == 'planar' else world.CurvedWorkpiece
    height_key = 'surface_height_m' if spec.type == 'planar' else 'apex_height_m'
    names = [f.name for f in dataclasses.fields(cls) if f.name != height_key]
    kwargs: dict[str, Any] = {height_key: spec.height_m}
    for key, value in spec.params.items():
        require(key in names, ConfigError,
                f'workpiece.params.{key}: expected one of {", ".join(names)}, got {key!r}')
        kwargs[key] = tuple(value) if isinstance(value, list) else value
    try:
        return cls(**kwargs)
    except (TypeError, ValueError) as exc:
        if isinstance(exc, ConfigError):
            raise ConfigError(f'workpiece.params: {exc}') from exc
        raise ConfigError(f'workpiece.params: expected valid values, got '
                          f'{describe(dict(spec.params))}') from exc


def scenario_profile(scenario: Scenario, name: str | None = None) -> Any:
    """The simulation profile of a scenario, with its workpiece's contact overrides.

    Args:
        scenario: The scenario.
        name: Profile name or file to load instead of ``scenario.profile``.

    Returns:
        A ``SimProfile``; ``workpiece.stiffness_n_m`` / ``workpiece.friction_coefficient``
        replace the profile's contact values when set.
    """
    from sim_bridge.profile import SimProfile

    prof = SimProfile.load(name or scenario.profile)
    changes: dict[str, float] = {}
    if scenario.workpiece.stiffness_n_m is not None:
        changes['normal_stiffness_n_m'] = float(scenario.workpiece.stiffness_n_m)
    if scenario.workpiece.friction_coefficient is not None:
        changes['friction_coefficient'] = float(scenario.workpiece.friction_coefficient)
    if changes:
        prof = dataclasses.replace(prof, contact=dataclasses.replace(prof.contact, **changes))
    return prof


def build_world(scenario: Scenario, profile: Any = None) -> tuple[Any, Array]:
    """World configuration and initial joint configuration of a scenario.

    The tool points straight down (tool0 Z = -base Z, X = base X) at ``start.tool_xy_m``,
    ``start.penetration_m`` below the workpiece surface there (the simulator's
    ``SimWorld.contact_pose``, a damped-least-squares solve on the true kinematics). Cheap:
    one MuJoCo compile, no simulation; the servo bridge node uses it too.

    Args:
        scenario: The scenario.
        profile: A loaded ``SimProfile`` (default: ``scenario.profile`` loaded here).

    Returns:
        ``(WorldConfig, q_initial_rad)``.
    """
    from sim_bridge import world

    prof = scenario_profile(scenario) if profile is None else profile
    config = world.WorldConfig(workpiece=make_workpiece(scenario.workpiece))
    sim_world = world.build_world(config, prof)
    x, y = scenario.start.tool_xy_m
    q0 = sim_world.contact_pose(float(x), float(y), scenario.start.penetration_m)
    return config, np.asarray(q0, dtype=np.float64)


# ----------------------------------------------------------------------------- plots

AXIS_NAMES = ('fx', 'fy', 'fz', 'mx', 'my', 'mz')
AXIS_UNITS = ('N', 'N', 'N', 'N m', 'N m', 'N m')


def _pyplot() -> Any:
    import matplotlib

    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    return plt


def plot_six_axes(path: Path, t_s: Array, sensor_raw_tool0: Array, sensor_filtered_tool0: Array,
                  observer_tool0: Array, window_s: Sequence[float], title: str,
                  naive_tool0: Array | None = None) -> Path:
    """Paper Fig. 7 style: raw sensor (blue), filtered sensor (black dashed), observer (red).

    Args:
        path: PNG file to write.
        t_s: Time since motion start (N,).
        sensor_raw_tool0: Raw sensor in tool0 (N, 6).
        sensor_filtered_tool0: Filtered sensor in tool0 (N, 6).
        observer_tool0: Observer estimate (N, 6).
        window_s: Metrics window, shaded.
        title: Figure title.
        naive_tool0: The naive estimate (N, 6), drawn faintly when given.

    Returns:
        ``path``.
    """
    plt = _pyplot()
    fig, axes = plt.subplots(3, 2, figsize=(12, 9), sharex=True)
    letters = 'abcdef'
    for i in range(6):
        ax = axes[i % 3, i // 3]
        if naive_tool0 is not None:
            ax.plot(t_s, naive_tool0[:, i], color='0.75', lw=0.5, label='naive J^-T tau')
        ax.plot(t_s, sensor_raw_tool0[:, i], color='tab:blue', lw=0.5, label='sensor (raw)')
        ax.plot(t_s, sensor_filtered_tool0[:, i], 'k--', lw=1.0, label='sensor (filtered)')
        ax.plot(t_s, observer_tool0[:, i], color='tab:red', lw=1.0, label='observer')
        ax.axvspan(window_s[0], window_s[1], color='0.93', zorder=0)
        ax.set_ylabel(f'{AXIS_NAMES[i]} ({AXIS_UNITS[i]})')
        ax.set_title(f'({letters[i]}) {AXIS_NAMES[i]}', fontsize=9)
        ax.grid(True, lw=0.3)
        finite = np.concatenate([sensor_filtered_tool0[:, i], observer_tool0[:, i]])
        lo, hi = float(np.min(finite)), float(np.max(finite))
        pad = max(0.25 * (hi - lo), 0.5 if i < 3 else 0.05)
        ax.set_ylim(lo - pad, hi + pad)
    for ax in axes[-1]:
        ax.set_xlabel('time since motion start (s)')
    axes[0, 0].legend(loc='best', fontsize=7)
    fig.suptitle(title)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def plot_force(path: Path, t_s: Array, sensor_raw_fz: Array, sensor_filtered_fz: Array,
               observer_fz: Array | None, desired_n: float | None,
               window_s: Sequence[float], title: str, band_n: float = 3.0,
               ax: Any = None) -> Path:
    """Paper Figs. 8, 10, 13 style: tool0 Fz, raw and filtered sensor, observer, F_d +/- band.

    Args:
        path: PNG file (ignored when ``ax`` is given).
        t_s: Time since motion start (N,).
        sensor_raw_fz: Raw sensor Fz in tool0 (N,).
        sensor_filtered_fz: Filtered sensor Fz (N,).
        observer_fz: Observer Fz (N,) or None.
        desired_n: Desired force (None: no band).
        window_s: Metrics window, shaded.
        title: Title.
        band_n: Half width of the green band (the paper: 3 N).
        ax: Draw into this axes instead of a new figure.

    Returns:
        ``path``.
    """
    plt = _pyplot()
    own = ax is None
    if own:
        fig, ax = plt.subplots(figsize=(9, 4))
    ax.plot(t_s, sensor_raw_fz, color='tab:blue', lw=0.5, label='sensor (raw)')
    ax.plot(t_s, sensor_filtered_fz, 'k--', lw=1.0, label='sensor (filtered)')
    if observer_fz is not None:
        ax.plot(t_s, observer_fz, color='tab:red', lw=1.0, label='observer')
    if desired_n is not None:
        for sign in (-1.0, 1.0):
            ax.axhline(desired_n + sign * band_n, color='tab:green', ls=':', lw=1.2,
                       label=f'desired +/- {band_n:g} N' if sign < 0 else None)
    ax.axvspan(window_s[0], window_s[1], color='0.93', zorder=0)
    ax.set_xlabel('time since motion start (s)')
    ax.set_ylabel('tool0 Fz (N)')
    ax.set_title(title, fontsize=10)
    ax.grid(True, lw=0.3)
    ax.legend(loc='best', fontsize=7)
    if own:
        fig.tight_layout()
        path.parent.mkdir(parents=True, exist_ok=True)
        fig.savefig(path, dpi=110)
        plt.close(fig)
    return path


# ----------------------------------------------------------------------------- models


def nominal_urdf(profile_name: str, model: str = 'nominal') -> Path:
    """URDF of the observer/controller model for a profile.

    ``'true'`` (or a profile whose nominal model equals the true one, such as ``ideal``) gives
    ``description/rb03a1_like.urdf``; otherwise ``description/rb03a1_like_nominal_<name>.urdf``
    (shipped for ``paper_like``), generated into ``results/description/`` when missing.

    Args:
        profile_name: Profile name or YAML path.
        model: ``'nominal'`` or ``'true'``.

    Returns:
        The URDF path.
    """
    from dobhsmic.core import description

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
    from dobhsmic.core.friction import FrictionModel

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
    from dobhsmic.core.friction import FrictionModel

    base = nominal_friction(profile, scenario.observer.model)
    scale = scenario.observer.sign_velocity_rad_s
    if scale is None:
        return base
    return FrictionModel(viscous_nm_s_rad=base.viscous, coulomb_nm=base.coulomb,
                         sign_velocity_rad_s=scale)


COMPENSATION_KINDS = ('none', 'free_space_calibration', 'iterative_ft',
                      'calibrated_iterative_ft', 'file', 'given')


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
    from dobhsmic.core.friction import FrictionModel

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
    return {'label': f'K_I {gain_label}, sgn scale {scale:g} rad/s, {comp_text}',
            'gain_set': observer_gain_label(scenario), 'k_i_per_s': gains.tolist(),
            'sign_velocity_rad_s': float(scale), 'compensation': compensation_kind}


def observer_dynamics(scenario: Scenario) -> Any:
    """The observer's :class:`RobotDynamics` (nominal URDF of the scenario's profile)."""
    from dobhsmic.core.dynamics import RobotDynamics

    return RobotDynamics.from_urdf(nominal_urdf(scenario.profile, scenario.observer.model))


def controller_config(scenario: Scenario, controller_type: str | None = None,
                      desired_force_n: float | None = None,
                      gain_set: str | None = None) -> Any:
    """The :class:`ControllerConfig` of a scenario (the controller node builds the same).

    Args:
        scenario: The scenario.
        controller_type: Override of ``controller.type`` (``'none'`` maps to ``'hsmic'``;
            the runner then uses no controller at all).
        desired_force_n: Override of ``controller.desired_force_n``.
        gain_set: Override of ``controller.gain_set``.

    Returns:
        The validated configuration.
    """
    from dobhsmic.core.config import ControllerConfig, StartupConfig, load_gain_set

    kind = scenario.controller.type if controller_type is None else controller_type
    force = scenario.controller.desired_force_n if desired_force_n is None else desired_force_n
    gains = load_gain_set(scenario.controller.gain_set if gain_set is None else gain_set)
    return ControllerConfig(
        type='hsmic' if kind == 'none' else kind, gain_set=gains,
        desired_wrench_tool0=(0.0, 0.0, float(force), 0.0, 0.0, 0.0), dt_s=CONTROL_DT_S,
        startup=StartupConfig(engage_delay_s=scenario.timing.engage_delay_s,
                              ramp_s=scenario.timing.ramp_s))


def observer_gains(scenario: Scenario) -> Array:
    """K_I of the observer (6,), 1/s.

    ``observer.k_i``, else ``observer.gain_set`` (default: the controller's gain set; a set
    without an observer section falls back to ``paper``).
    """
    from dobhsmic.core.config import load_gain_set

    if scenario.observer.k_i is not None:
        return np.asarray(scenario.observer.k_i, dtype=np.float64)
    gains = load_gain_set(scenario.observer.gain_set or scenario.controller.gain_set)
    if gains.observer_k_i is None:
        gains = load_gain_set('paper')
    require(gains.observer_k_i is not None, ConfigError,
            f'observer gain set: expected observer.k_i in {gains.name!r}, got none')
    return np.asarray(gains.observer_k_i, dtype=np.float64)


# ----------------------------------------------------------------------------- planned path


@dataclass
class PlannedPath:
    """A planned trajectory recorded with the planning controller (experiment 4).

    Attributes:
        positions_m: Waypoint positions of tool0 in ``base_link`` (M, 3).
        rotation: Constant ``base_R_tool0`` of the waypoints (3, 3).
        speed_m_s: Cruise speed of the path.
        file: Where it was saved (``.npz``) or None.
    """

    positions_m: Array
    rotation: Array
    speed_m_s: float
    file: Path | None = None

    def trajectory(self, blend_s: float = 0.5) -> Any:
        """The :class:`WaypointPath` through the recorded positions (start/stop blends)."""
        from dobhsmic.core.trajectory import WaypointPath

        poses = []
        for p in self.positions_m:
            pose = np.eye(4)
            pose[:3, :3] = self.rotation
            pose[:3, 3] = p
            poses.append(pose)
        return WaypointPath(poses, speed_m_s=self.speed_m_s, blend_s=blend_s)

    def lifted(self, lift_m: float) -> PlannedPath:
        """The same path ``lift_m`` higher along base Z (the free-space calibration run)."""
        return PlannedPath(self.positions_m + np.array([0.0, 0.0, float(lift_m)]),
                           self.rotation.copy(), self.speed_m_s, None)

    def save(self, path: Path) -> Path:
        """Write ``positions_m``, ``rotation``, ``speed_m_s`` to an ``.npz``."""
        path.parent.mkdir(parents=True, exist_ok=True)
        np.savez(path, positions_m=self.positions_m, rotation=self.rotation,
                 speed_m_s=np.array(self.speed_m_s))
        self.file = path
        return path

    @classmethod
    def load(cls, path: Path) -> PlannedPath:
        """Read a file written by :meth:`save`."""
        try:
            with np.load(path) as data:
                return cls(np.asarray(data['positions_m']), np.asarray(data['rotation']),
                           float(data['speed_m_s']), Path(path))
        except (OSError, KeyError, ValueError) as exc:
            raise ConfigError(f'planned path: expected an .npz with positions_m, rotation, '
                              f'speed_m_s, got {str(path)!r}: {exc}') from exc


def planned_path_from_series(series: Mapping[str, Array], speed_m_s: float, t_end_s: float,
                             smoothing_s: float, spacing_m: float = 0.001) -> PlannedPath:
    """Turn a recorded tool path into waypoints (moving average, resampled by arc length).

    Args:
        series: A run's series (``t_s``, ``tool_position_m``, ``tool_rotation``).
        speed_m_s: Speed of the planned path.
        t_end_s: End of the motion (samples after it are dropped).
        smoothing_s: Moving-average length in time.
        spacing_m: Waypoint spacing along the path.

    Returns:
        The planned path (tool orientation: the recorded start orientation).
    """
    t = series['t_s']
    pos = np.asarray(series['tool_position_m'])[t <= t_end_s + 1e-9]
    n_avg = max(int(round(smoothing_s / CONTROL_DT_S)), 1)
    if n_avg > 1 and len(pos) > n_avg:
        kernel = np.ones(n_avg) / n_avg
        pad = n_avg // 2
        padded = np.pad(pos, ((pad, n_avg - 1 - pad), (0, 0)), mode='edge')
        pos = np.column_stack([np.convolve(padded[:, i], kernel, mode='valid')
                               for i in range(3)])
    steps = np.linalg.norm(np.diff(pos, axis=0), axis=1)
    arc = np.concatenate([[0.0], np.cumsum(steps)])
    n_pts = max(int(arc[-1] / spacing_m), 1) + 1
    targets = np.linspace(0.0, arc[-1], n_pts)
    keep = np.concatenate([[True], steps > 1e-12])
    arc_k, pos_k = arc[keep], pos[keep]
    way = np.column_stack([np.interp(targets, arc_k, pos_k[:, i]) for i in range(3)])
    rotation = np.asarray(series['tool_rotation'][0])
    return PlannedPath(way, rotation, speed_m_s)


def record_planning_path(scenario: Scenario, out_dir: Path, progress: bool = True,
                         plots: bool = False) -> PlannedPath:
    """Experiment 4 step 0: record the planned trajectory with the planning controller.

    The planning controller (``planning.controller``, fed by ``planning.force_source``, the
    paper: the F/T sensor, proportional, -15 N) follows the straight line A -> B of
    ``motion`` from the start pose, engaged from the motion start with a 1 s ramp (it is a
    recording aid, not one of the compared runs); the recorded tool0 path (moving-averaged over
    ``planning.smoothing_s``, resampled every 1 mm) becomes the planned trajectory.

    Args:
        scenario: The experiment-4 scenario.
        out_dir: Where the planning run and ``planned_path.npz`` go.
        progress: Show progress on a terminal.
        plots: Write the planning run's plots.

    Returns:
        The planned path (saved to ``out_dir/planned_path.npz``).
    """
    pl = scenario.planning
    scn = scenario.replace(controller__type=pl.controller,
                           controller__force_source=pl.force_source,
                           controller__desired_force_n=pl.desired_force_n,
                           controller__gain_set=pl.gain_set, observer__compensation_file=None,
                           timing__engage_delay_s=0.0, timing__ramp_s=1.0,
                           planning__enabled=False)
    run = run_experiment(scn, out_dir, progress=progress, plots=plots, bag=False,
                         label=f'{scenario.name} planning')
    path = planned_path_from_series(run.series, scenario.motion.speed_m_s,
                                    run.motion_end_s, pl.smoothing_s)
    path.save(Path(out_dir) / 'planned_path.npz')
    return path


# ----------------------------------------------------------------------------- runner


@dataclass
class RunResult:
    """Outcome of :func:`run_experiment`.

    Attributes:
        scenario: The scenario that ran.
        metrics: The ``metrics.json`` dictionary (DESIGN.md section 9).
        series: Every recorded signal, one row per 1 ms cycle (see :func:`run_experiment`).
        motion_end_s: End of the motion (= end of the metrics window).
        out_dir: Output directory (None when nothing was written).
        files: Written files by role (``metrics``, ``bag``, ``series``, plots).
    """

    scenario: Scenario
    metrics: dict[str, Any]
    series: dict[str, NDArray[Any]]
    motion_end_s: float
    out_dir: Path | None = None
    files: dict[str, Path] = field(default_factory=dict)


def _default_trajectory(scenario: Scenario, start_pose: Array) -> Any:
    from dobhsmic.core.trajectory import LinearSegment

    end = start_pose.copy()
    end[:3, 3] = start_pose[:3, 3] + scenario.motion.length_m * scenario.motion.unit_direction
    return LinearSegment(start_pose, end, speed_m_s=scenario.motion.speed_m_s,
                         blend_s=scenario.motion.blend_s)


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


def _reseed_noise(sim: Any, noise_seed: int) -> None:
    """Restart the simulator's noise streams from ``noise_seed``, keeping its ripple phases.

    The ripple phase is a property of the robot's motors (drawn from the scenario's seed);
    the calibration run must see the same robot but independent noise.
    """
    model = sim.signal_model
    require(hasattr(model, 'ripple_phase_rad') and hasattr(model, '_phase'), ConfigError,
            'noise_seed: expected sim_bridge.signals.SignalModel with ripple_phase_rad, got '
            f'{type(model).__name__}')
    phase = np.array(model.ripple_phase_rad, dtype=np.float64)
    model.reset(int(noise_seed))
    model.ripple_phase_rad = phase
    model._phase = phase.tolist()  # noqa: SLF001 - the per-cycle copy of ripple_phase_rad


_CALIBRATION_CACHE: dict[tuple[Any, ...], tuple[Array, Array, dict[str, Any]]] = {}


def _calibration_key(scenario: Scenario, planned: PlannedPath | None) -> tuple[Any, ...]:
    obs = scenario.observer
    path_key = None if planned is None else (planned.positions_m.shape,
                                             float(np.sum(planned.positions_m)),
                                             float(planned.speed_m_s))
    return (scenario.profile, scenario.seed, repr(scenario.workpiece), repr(scenario.start),
            repr(scenario.motion), obs.model, obs.sign_velocity_rad_s, obs.calibration_lift_m,
            obs.calibration_gain_per_s, obs.calibration_smoothing_s,
            obs.calibration_noise_seed_offset, obs.calibration_ripple_order, path_key)


def _moving_average(x: Array, n_avg: int) -> Array:
    """Centred moving average of ``n_avg`` samples along axis 0 (edge-padded)."""
    if n_avg <= 1 or len(x) <= n_avg:
        return np.array(x, dtype=np.float64)
    kernel = np.ones(n_avg) / n_avg
    pad = n_avg // 2
    padded = np.pad(x, ((pad, n_avg - 1 - pad), (0, 0)), mode='edge')
    return np.column_stack([np.convolve(padded[:, i], kernel, mode='valid')
                            for i in range(x.shape[1])])


def _observer_lowpass(u: Array, gain_per_s: float) -> Array:
    """The observer's response ``r`` to an input torque ``u`` (M, n) (its eq. 9 discretised)."""
    a = math.exp(-gain_per_s * CONTROL_DT_S)
    half_b = 0.5 * (1.0 - a)
    y = np.empty_like(u)
    y[0] = u[0]
    for k in range(1, len(u)):
        y[k] = a * y[k - 1] + half_b * (u[k] + u[k - 1])
    return y


def ripple_fit(q_rad: Array, r_nm: Array, cycles_per_rad: Array, gain_per_s: float,
               n_avg: int, k_start: int = 0, min_highpass: float = 0.25) -> Array:
    """Identify the position-periodic torque ripple ``a sin(w q) + b cos(w q)`` per joint.

    ``w = cycles_per_rad`` (the ripple harmonic per motor revolution times the reduction
    ratio, rad/rad). The residual ``r`` of the calibration observer (gain ``gain_per_s``)
    and the two regressors passed through the same observer filter are high-passed by the
    same moving average (``n_avg`` samples), so the slow model error drops out; ``(a, b)``
    come from a least-squares fit over the samples from ``k_start`` on. A joint whose ripple
    is too slow to be told apart from the slow model error (less than ``min_highpass`` of
    its regressors' variance passes the high-pass) keeps ``(0, 0)``.

    Args:
        q_rad: Joint positions of the run (M, 6), rad.
        r_nm: Observer residual of the run (M, 6), N m.
        cycles_per_rad: ``w`` per joint (6,); 0 disables a joint.
        gain_per_s: K_I of the run's observer (all joints), 1/s.
        n_avg: Moving-average length of the high-pass, samples.
        k_start: First sample used (skips the observer's start transient).
        min_highpass: Least fraction of the regressor variance the high-pass must keep.

    Returns:
        ``coef`` (6, 2): ``a`` (sine) and ``b`` (cosine) per joint, N m.
    """
    coef = np.zeros((q_rad.shape[1], 2))
    for j, w in enumerate(np.asarray(cycles_per_rad, dtype=np.float64)):
        if w <= 0.0:
            continue
        phase = w * q_rad[:, j]
        reg = np.column_stack([np.sin(phase), np.cos(phase)])
        reg = _observer_lowpass(reg, gain_per_s)
        reg_hp = (reg - _moving_average(reg, n_avg))[k_start:]
        spread = reg[k_start:] - reg[k_start:].mean(axis=0)
        total = float(np.sum(spread * spread))
        if total <= 0.0 or float(np.sum(reg_hp * reg_hp)) < min_highpass * total:
            continue
        r_j = r_nm[:, j:j + 1]
        r_hp = (r_j - _moving_average(r_j, n_avg))[k_start:, 0]
        gram = reg_hp.T.dot(reg_hp)
        if np.linalg.cond(gram) > 1e8:
            continue
        coef[j] = np.linalg.solve(gram, reg_hp.T.dot(r_hp))
    return coef


def ripple_torque(q_rad: Array, coef: Array, cycles_per_rad: Array) -> Array:
    """Ripple torques ``a sin(w q) + b cos(w q)`` at joint samples (M, 6), N m."""
    phase = np.asarray(q_rad) * np.asarray(cycles_per_rad)[None, :]
    return np.asarray(coef[:, 0] * np.sin(phase) + coef[:, 1] * np.cos(phase))


def calibration_table(run: RunResult, lift_m: float, smoothing_s: float, gain_per_s: float,
                      sample_s: float = 0.01, ripple_cycles_per_rad: Array | None = None,
                      ) -> tuple[Array, Array]:
    """Compensation table of a free-space calibration run, mapped onto the contact path.

    The calibration observer's residual ``r`` (model error only: no contact) is smoothed by
    a centred moving average of ``smoothing_s``; its first ``5 / gain_per_s`` seconds (the
    observer's start transient) take the first converged value. Every ``sample_s`` the
    recorded tool pose is lowered by ``lift_m`` and solved on the true kinematics (MuJoCo
    DLS, seeded with the previous solution) for the joint configuration of the contact run
    at the same point of the path; the table holds those configurations with the smoothed
    residual.

    Motor torque ripple is a function of the motor angle, so the ripple the lifted run
    records (at the lifted configuration) has another phase than the ripple of the contact
    run at the same point of the path. While the joints move fast the moving average removes
    it, but as they decelerate to the end point its period outgrows the window and it would
    enter the table as a wrong, quasi-static offset. With ``ripple_cycles_per_rad`` the
    ripple ``a sin(w q) + b cos(w q)`` is identified from the lifted run (:func:`ripple_fit`,
    no sensor), removed from ``r`` before the smoothing, and added back evaluated at the
    contact configurations, so the table also cancels the contact run's own ripple.

    Args:
        run: The lifted run (:func:`free_space_calibration`).
        lift_m: Its height above the contact path, m.
        smoothing_s: Moving-average length, s.
        gain_per_s: K_I of its observer, 1/s.
        sample_s: Table spacing in time, s.
        ripple_cycles_per_rad: Ripple harmonic per joint radian ``w`` (6,) (harmonic per
            motor revolution times reduction ratio), or None (no ripple model).

    Returns:
        ``(q_samples_rad (M, 6), tau_nm (M, 6))``.
    """
    from sim_bridge import world as sim_world_mod

    series = run.series
    r = np.asarray(series['observer_r'], dtype=np.float64).copy()
    k_settle = min(int(math.ceil(5.0 / gain_per_s / CONTROL_DT_S)), len(r) - 1)
    n_avg = max(int(round(smoothing_s / CONTROL_DT_S)), 1)
    q_lift = np.asarray(series['q'], dtype=np.float64)
    coef = None
    if ripple_cycles_per_rad is not None:
        w = np.asarray(ripple_cycles_per_rad, dtype=np.float64)
        coef = ripple_fit(q_lift, r, w, gain_per_s, max(n_avg, 2), k_settle)
        r = r - _observer_lowpass(ripple_torque(q_lift, coef, w), gain_per_s)
    r[:k_settle] = r[k_settle]
    r = _moving_average(r, n_avg)
    step = max(int(round(sample_s / CONTROL_DT_S)), 1)
    idx = np.arange(0, len(r), step)
    if idx[-1] != len(r) - 1:
        idx = np.append(idx, len(r) - 1)
    scn = run.scenario
    profile = scenario_profile(scn)
    world = sim_world_mod.build_world(
        sim_world_mod.WorldConfig(workpiece=make_workpiece(scn.workpiece)), profile)
    q_c = np.zeros((len(idx), 6))
    seed = np.asarray(series['q'][0], dtype=np.float64)
    x0, y0 = scn.start.tool_xy_m
    seed = np.asarray(world.contact_pose(float(x0), float(y0), scn.start.penetration_m, seed))
    for j, k in enumerate(idx):
        target = np.eye(4)
        target[:3, :3] = series['tool_rotation'][k]
        target[:3, 3] = series['tool_position_m'][k] - np.array([0.0, 0.0, lift_m])
        seed = np.asarray(sim_world_mod.solve_ik(world.model, world.tool_site, target, seed))
        q_c[j] = seed
    tau = r[idx]
    if coef is not None:
        tau = tau + ripple_torque(q_c, coef, np.asarray(ripple_cycles_per_rad))
    return q_c, tau


def ripple_cycles_per_rad(scenario: Scenario) -> Array | None:
    """Ripple cycles per joint radian: ripple order per motor revolution times reduction ratio.

    The reduction ratios come from the observer's URDF transmissions, the order from
    ``observer.calibration_ripple_order`` (a motor datasheet figure, not read from the
    simulator); amplitude and phase are identified by :func:`ripple_fit`.

    Returns:
        ``w`` per joint (6,), or None when the order is 0 (no ripple model).
    """
    from dobhsmic.core.dynamics import read_transmissions

    order = scenario.observer.calibration_ripple_order
    if order <= 0:
        return None
    ratio, _ = read_transmissions(nominal_urdf(scenario.profile, scenario.observer.model),
                                  [f'joint_{i}' for i in range(1, 7)])
    return np.asarray(float(order) * ratio, dtype=np.float64)


def free_space_calibration(scenario: Scenario, planned: PlannedPath | None = None,
                           out_dir: Path | None = None, progress: bool = False,
                           ) -> tuple[Any, dict[str, Any]]:
    """Sensor-free low-speed model-error compensation (the paper's remedy, section 6.2.1).

    Runs the scenario's planned motion ``observer.calibration_lift_m`` above the workpiece
    (same start point, same timing, no contact, no force controller) with a fast observer
    (``observer.calibration_gain_per_s`` on every joint, the scenario's nominal model and
    friction), so its residual is the model error along the motion: gravity and inertia
    mismatch, the friction mismatch including the Stribeck rise the nominal eq. 2 model
    lacks, and the ripple of the slow joints. :func:`calibration_table` maps it onto the
    contact path; the contact run loads it as :class:`TorqueCompensation`, so its residual
    converges to the external torque alone. The noise of the calibration run is independent
    (seed ``seed + calibration_noise_seed_offset``); no F/T sensor value is used. Tables are
    cached per process (the same calibration serves several contact runs).

    Args:
        scenario: The contact scenario (its ``observer`` section configures the calibration).
        planned: Its planned path (experiment 4), or None for the straight motion.
        out_dir: Where the calibration run's metrics and table go (None: nowhere).
        progress: Show progress on a terminal.

    Returns:
        ``(TorqueCompensation, info)``, ``info`` recorded under ``calibration`` in metrics.
    """
    from dobhsmic.core.observer import TorqueCompensation

    obs = scenario.observer
    key = _calibration_key(scenario, planned)
    cached = _CALIBRATION_CACHE.get(key)
    if cached is None:
        gain = obs.calibration_gain_per_s
        cal = scenario.replace(controller__type='none', observer__free_space_calibration=False,
                               observer__compensation_file=None,
                               observer__k_i=(gain,) * 6, planning__enabled=False)
        noise_seed = scenario.seed + obs.calibration_noise_seed_offset
        run = run_experiment(cal, out_dir, progress=progress, plots=False, bag=False,
                             planned=planned, lift_m=obs.calibration_lift_m,
                             noise_seed=noise_seed, compensation_kind='none',
                             label=f'{scenario.name} free-space calibration')
        q_c, tau = calibration_table(run, obs.calibration_lift_m, obs.calibration_smoothing_s,
                                     gain, ripple_cycles_per_rad=ripple_cycles_per_rad(cal))
        contact = np.asarray(run.series['contact_tool0'])
        info = {'lift_m': obs.calibration_lift_m, 'observer_gain_per_s': gain,
                'ripple_order': obs.calibration_ripple_order,
                'smoothing_s': obs.calibration_smoothing_s, 'noise_seed': noise_seed,
                'samples': int(len(q_c)),
                'max_contact_force_n': float(np.max(np.abs(contact[:, :3]))),
                'table_mean_nm': tau.mean(axis=0).tolist(),
                'table_max_abs_nm': np.abs(tau).max(axis=0).tolist(),
                'wall_time_s': run.metrics.get('wall_time_s')}
        require(info['max_contact_force_n'] < 1e-6, ConfigError,
                'free-space calibration: expected no contact in the lifted run, got '
                f'{info["max_contact_force_n"]:.3g} N (raise observer.calibration_lift_m)')
        cached = (q_c, tau, info)
        _CALIBRATION_CACHE[key] = cached
        if out_dir is not None:
            TorqueCompensation(q_c, tau).save(Path(out_dir) / 'calibration_table.npz')
    q_c, tau, info = cached
    return TorqueCompensation(q_c.copy(), tau.copy()), dict(info)


def run_experiment(scenario: Scenario, out_dir: str | Path | None, progress: bool = True, *,
                   plots: bool = True, bag: bool = True, planned: PlannedPath | None = None,
                   trajectory: Any = None, compensation: Any = None,
                   compensation_iterations: int | None = None,
                   label: str | None = None, compensation_kind: str | None = None,
                   lift_m: float = 0.0, noise_seed: int | None = None) -> RunResult:
    """Run one scenario in-process, cycle by cycle as the lockstep ROS run does.

    Per 1 ms cycle ``k`` (module docstring): ``signals_k`` -> ``observer.update(q, dq,
    tau)`` -> ``wrench_k`` (observer, or the sensor through ``FtSensorAdapter``) ->
    ``ForceControlPipeline.step(t_k, q, dq, wrench_k)`` -> ``command_k`` ->
    ``sim.step(command_k)``.

    Recorded series (N samples, ``t_s`` since motion start): ``q``, ``dq``, ``tau``,
    ``q_true``, ``observer_wrench``, ``naive_wrench``, ``observer_r``, ``tau_compensation``,
    ``ft_raw`` (sensor frame), ``sensor_tool0`` (eq. 12, payload removed),
    ``sensor_filtered_tool0``, ``contact_tool0`` (exact), ``command``, ``force_error_n``,
    ``s``, ``z``, ``phase`` (codes of :data:`PHASE_CODES`), ``flags`` (count),
    ``tool_position_m``, ``tool_rotation``, ``reference_position_m``.

    Args:
        scenario: The scenario.
        out_dir: Output directory (None: write nothing).
        progress: Show a progress line on a terminal.
        plots: Write the PNG plots.
        bag: Write ``run.mcap``.
        planned: Planned path (experiment 4); recorded first when the scenario asks for one
            and neither this nor ``trajectory`` is given.
        trajectory: Explicit reference trajectory (overrides ``planned``).
        compensation: Observer torque compensation (default: ``observer.compensation_file``).
        compensation_iterations: Recorded in the metrics (default: 0, or 1 with a file).
        label: Progress-line label.
        compensation_kind: What ``compensation`` is, for the labels (one of
            :data:`COMPENSATION_KINDS`; default ``'given'``, ``'file'`` for
            ``observer.compensation_file``, ``'free_space_calibration'`` when the scenario
            asks for it, else ``'none'``).
        lift_m: Run everything this far above the scenario's start pose and planned path
            (the free-space calibration run; 0 for the contact runs), m.
        noise_seed: Seed of the noise streams when it differs from ``scenario.seed`` (the
            robot, including its ripple phases, stays that of ``scenario.seed``).

    Returns:
        The :class:`RunResult`.
    """
    import time

    import pinocchio as pin

    from dobhsmic.core.dynamics import RobotDynamics
    from dobhsmic.core.ft_sensor import FtSensorAdapter
    from dobhsmic.core.metrics import compute_metrics, filtered_sensor
    from dobhsmic.core.observer import MomentumObserver, ObserverConfig
    from dobhsmic.core.pipeline import build_pipeline
    from sim_bridge import world as sim_world_mod
    from sim_bridge.simulator import SimulatedRobot

    out = None if out_dir is None else Path(out_dir)
    wall0 = time.perf_counter()
    profile = scenario_profile(scenario)
    config = sim_world_mod.WorldConfig(workpiece=make_workpiece(scenario.workpiece))
    sim_world = sim_world_mod.build_world(config, profile)
    x0, y0 = scenario.start.tool_xy_m
    q0 = np.asarray(sim_world.contact_pose(float(x0), float(y0),
                                           scenario.start.penetration_m - lift_m),
                    dtype=np.float64)
    sim = SimulatedRobot(sim_world, profile, seed=scenario.seed, q_initial=q0)
    if noise_seed is not None and noise_seed != scenario.seed:
        _reseed_noise(sim, noise_seed)

    urdf = nominal_urdf(scenario.profile, scenario.observer.model)
    obs_dyn = RobotDynamics.from_urdf(urdf)
    ctrl_dyn = RobotDynamics.from_urdf(urdf)
    cfg = controller_config(scenario)
    kind = scenario.controller.type
    start_pose = ctrl_dyn.frame_pose(q0)
    if trajectory is None:
        if planned is None and scenario.planning.enabled and out is not None:
            planned = record_planning_path(scenario, out / 'planning', progress=progress)
        if planned is not None and lift_m != 0.0:
            planned = planned.lifted(lift_m)
        trajectory = (planned.trajectory(scenario.motion.blend_s) if planned is not None
                      else _default_trajectory(scenario, start_pose))
    else:
        require(lift_m == 0.0, ConfigError, 'run_experiment: expected lift_m = 0 with an '
                f'explicit trajectory, got {lift_m}')

    calibration_info: dict[str, Any] | None = None
    if compensation is not None:
        kind_comp = compensation_kind or 'given'
    elif scenario.observer.free_space_calibration:
        require(lift_m == 0.0, ConfigError, 'run_experiment: expected a contact run for '
                'observer.free_space_calibration, got a lifted run')
        compensation, calibration_info = free_space_calibration(
            scenario, planned=planned, out_dir=None if out is None else out / 'calibration',
            progress=progress)
        kind_comp = 'free_space_calibration'
    else:
        compensation = load_compensation(scenario)
        kind_comp = 'none' if compensation is None else 'file'
        if compensation_iterations is None and compensation is not None:
            compensation_iterations = 1
    require(kind_comp in COMPENSATION_KINDS, ConfigError,
            f'compensation_kind: expected one of {", ".join(COMPENSATION_KINDS)}, got '
            f'{kind_comp!r}')
    friction = observer_friction(scenario, profile)
    obs_config = ObserverConfig(gains_per_s=observer_gains(scenario), dt_s=CONTROL_DT_S,
                                friction=friction)
    observer = MomentumObserver(obs_dyn, obs_config, compensation)
    adapter = FtSensorAdapter()
    pipeline = build_pipeline(ctrl_dyn, cfg, trajectory, q0, kind)

    motion_end = float(trajectory.duration_s)
    t_end = motion_end + scenario.motion.hold_after_s
    n = int(round(t_end / CONTROL_DT_S)) + 1
    rec: dict[str, NDArray[Any]] = {name: np.zeros((n, 6)) for name in (
        'q', 'dq', 'tau', 'q_true', 'observer_wrench', 'naive_wrench', 'observer_r',
        'tau_compensation', 'ft_raw', 'sensor_tool0', 'contact_tool0', 'command', 's', 'z')}
    rec['t_s'] = np.zeros(n)
    rec['force_error_n'] = np.zeros(n)
    rec['phase'] = np.zeros(n)
    rec['flags'] = np.zeros(n)
    rec['tool_position_m'] = np.zeros((n, 3))
    rec['reference_position_m'] = np.zeros((n, 3))
    rotations = np.zeros((n, 3, 3))

    fk_model = obs_dyn.model
    fk_data = fk_model.createData()
    tool_id = fk_model.getFrameId('tool0')
    sensor_id = fk_model.getFrameId('ft_sensor')
    use_sensor = scenario.controller.force_source == 'sensor'
    bar = Progress(label or f'{scenario.name} seed {scenario.seed}', motion_end,
                   enabled=progress)
    signals = sim.signals()
    for k in range(n):
        t = k * CONTROL_DT_S
        q, dq, tau = signals.q_rad, signals.dq_rad_s, signals.tau_nm
        est = observer.update(q, dq, tau)
        # Naive estimate (DESIGN.md section 9) from the observer: J^-T (tau_model - tau), the
        # external wrench ON the robot (the contract's sign), quasi-static (no M ddq).
        naive = est.naive_wrench_tool0
        pin.framesForwardKinematics(fk_model, fk_data, q)
        tool_pose = fk_data.oMf[tool_id]
        base_r_sensor = fk_data.oMf[sensor_id].rotation
        sensor_tool0 = adapter.to_tool0(signals.ft_wrench_sensor, base_r_sensor)
        wrench = sensor_tool0 if use_sensor else est.wrench_tool0
        output = pipeline.step(t, q, dq, wrench)
        command = output.q_command
        rec['t_s'][k] = t
        rec['q'][k] = q
        rec['dq'][k] = dq
        rec['tau'][k] = tau
        rec['q_true'][k] = signals.q_true
        rec['observer_wrench'][k] = est.wrench_tool0
        rec['naive_wrench'][k] = naive
        rec['observer_r'][k] = est.r_nm
        rec['tau_compensation'][k] = est.tau_compensation_nm
        rec['ft_raw'][k] = signals.ft_wrench_sensor
        rec['sensor_tool0'][k] = sensor_tool0
        rec['contact_tool0'][k] = signals.contact_wrench_tool0
        rec['command'][k] = command
        rec['tool_position_m'][k] = tool_pose.translation
        rotations[k] = tool_pose.rotation
        if output.reference is not None:
            rec['reference_position_m'][k] = output.reference.pose[:3, 3]
        step = output.controller_step
        if step is not None and kind != 'none':
            rec['force_error_n'][k] = step.force_error_n[2]
            rec['s'][k] = step.s
            rec['z'][k] = step.z
            rec['phase'][k] = PHASE_CODES.get(step.phase, -1)
        else:
            rec['phase'][k] = PHASE_CODES['backoff' if 'backoff' in output.flags else 'none']
        rec['flags'][k] = len(output.flags)
        if k + 1 < n:
            signals = sim.step(command)
        bar.update(t)
    bar.close(t_end)
    rec['tool_rotation'] = rotations
    rec['sensor_filtered_tool0'] = filtered_sensor(rec['t_s'], rec['sensor_tool0'])
    wall = time.perf_counter() - wall0

    has_controller = kind != 'none'
    metrics = compute_metrics(
        rec['t_s'], observer_wrench_tool0=rec['observer_wrench'],
        sensor_wrench_tool0=rec['sensor_tool0'], truth_wrench_tool0=rec['contact_tool0'],
        naive_wrench_tool0=rec['naive_wrench'],
        desired_force_n=scenario.controller.desired_force_n if has_controller else None,
        window_s=(scenario.timing.window_start_s, motion_end), scenario=scenario.name,
        profile=profile.name, gain_set=scenario.controller.gain_set if has_controller else None,
        controller=kind, force_source=scenario.controller.force_source if has_controller
        else None, seed=scenario.seed, compensation_iterations=compensation_iterations or 0,
        sim_time_s=t_end, wall_time_s=wall)
    naive_axes: dict[str, dict[str, float]] = {}
    mask = (rec['t_s'] >= scenario.timing.window_start_s) & (rec['t_s'] <= motion_end)
    for i, axis in enumerate(AXIS_NAMES):
        diff = rec['naive_wrench'][mask, i] - rec['sensor_filtered_tool0'][mask, i]
        naive_axes[axis] = {'max_dev': float(np.max(np.abs(diff))),
                            'rmse': float(np.sqrt(np.mean(diff * diff)))}
    metrics['naive_axes'] = naive_axes
    metrics['contact_fz_window_mean_n'] = float(np.mean(rec['contact_tool0'][mask, 2]))
    metrics['sensor_filtered_fz_window_range_n'] = [
        float(np.min(rec['sensor_filtered_tool0'][mask, 2])),
        float(np.max(rec['sensor_filtered_tool0'][mask, 2]))]
    metrics['observer_gain_set'] = observer_gain_label(scenario)
    metrics['observer_k_i_per_s'] = observer_gains(scenario).tolist()
    metrics['observer_variant'] = observer_variant(scenario, kind_comp,
                                                   compensation_iterations or 0)
    metrics['observer_compensation'] = kind_comp
    if calibration_info is not None:
        metrics['calibration'] = calibration_info
    if lift_m != 0.0:
        metrics['lift_m'] = lift_m
    if noise_seed is not None:
        metrics['noise_seed'] = noise_seed
    metrics['observer_model'] = str(urdf.name)
    metrics['motion_end_s'] = motion_end
    metrics['pipeline_flag_cycles'] = int(np.count_nonzero(rec['flags']))
    metrics['initial_contact_force_n'] = float(rec['contact_tool0'][0, 2])
    metrics['contact_stiffness_n_m'] = float(profile.contact.normal_stiffness_n_m)
    metrics['contact_friction_coefficient'] = float(profile.contact.friction_coefficient)
    metrics['scenario_settings'] = scenario.to_dict()
    result = RunResult(scenario, metrics, rec, motion_end, out)
    if out is not None:
        write_outputs(result, plots=plots, bag=bag, joint_names=obs_dyn.joint_names)
    return result


def write_outputs(result: RunResult, *, plots: bool = True, bag: bool = True,
                  joint_names: Sequence[str] = ()) -> None:
    """Write metrics.json, series.npz, run.mcap and the plots of a run into its out_dir."""
    import json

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
        from dobhsmic.core.description import JOINT_NAMES

        result.files['bag'] = write_bag(out / 'run.mcap', result.series,
                                        list(joint_names) or list(JOINT_NAMES))
    if plots:
        result.files.update(plot_run(result, out))


def plot_run(result: RunResult, out: Path) -> dict[str, Path]:
    """The paper-style plots of one run (Fig. 7 six axes; Figs. 8/10/13 force)."""
    s = result.series
    m = result.metrics
    t = s['t_s']
    window = m['window_s']
    scn = result.scenario
    files: dict[str, Path] = {}
    title = (f'{scn.name}: {m["controller"]}'
             + (f' ({m["force_source"]}-fed, F_d = {m["desired_force_n"]:g} N, gain set '
                f'{m["gain_set"]})' if m['controller'] != 'none' else ' (observer only)')
             + f', {m["profile"]}, seed {m["seed"]}')
    files['plot_axes'] = plot_six_axes(out / 'wrench_axes.png', t, s['sensor_tool0'],
                                       s['sensor_filtered_tool0'], s['observer_wrench'],
                                       window, title)
    files['plot_force'] = plot_force(
        out / 'force_z.png', t, s['sensor_tool0'][:, 2], s['sensor_filtered_tool0'][:, 2],
        s['observer_wrench'][:, 2], m['desired_force_n'], window, title)
    return files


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
