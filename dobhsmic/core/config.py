"""Typed, validated configuration of the force controllers: start-up, safety, the controller.

Every class is a frozen dataclass validated in ``__post_init__``; invalid values raise
:class:`dobhsmic.core.errors.ConfigError` with an "expected X, got Y" message. Mappings
(possibly flattened, dotted) are parsed by :func:`dobhsmic.core.settings.parse`. The gain
sets, and the unit convention of their gains (translations in the gain set's
``translation_unit``), are :mod:`dobhsmic.core.gain_sets`.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from dobhsmic.core.errors import ConfigError, as_float, describe, require
from dobhsmic.core.gain_sets import DEFAULT_GAIN_SET, GainSet, Vec6, as_vec6, load_gain_set

Array = NDArray[np.float64]

CONTROLLER_TYPES: tuple[str, ...] = ('none', 'hsmic', 'impedance', 'proportional')
"""``none`` runs no force controller: the reference is followed as planned (experiment 1)."""
CONTROL_DT_S = 0.001
"""The control cycle dT of the observer, the controllers and the simulated drives, s."""
DEFAULT_DESIRED_FORCE_N = -40.0


@dataclass(frozen=True)
class StartupConfig:
    """Start-up behaviour (DESIGN.md section 5, paper section 6.2.3).

    Phases, with ``t`` the time since motion start:

    - ``waiting`` for ``t < engage_delay_s``: the controller is inactive, its output is zero
      and its states (z, the adjustment velocity) are held at their reset values;
    - ``ramp`` for ``engage_delay_s <= t < engage_delay_s + ramp_s``: the adjustment velocity
      is limited per axis to ``ramp(t) * max_adjust_speed`` (per cycle ``|X_A| <=
      ramp(t) * max_adjust_speed * dT``) with ``ramp`` rising linearly from 0 to 1;
    - ``active`` afterwards: the hard safety limit ``max_adjust_speed`` still applies.

    Attributes:
        engage_delay_s: Delay between motion start and controller engagement (>= 0).
        ramp_s: Duration of the limited (ramped) phase (>= 0).
        max_adjust_speed_m_s: Translational adjustment speed limit (> 0).
        max_adjust_rot_rad_s: Rotational adjustment speed limit (> 0).
    """

    engage_delay_s: float = 2.0
    ramp_s: float = 4.0
    max_adjust_speed_m_s: float = 0.01
    max_adjust_rot_rad_s: float = 0.1

    def __post_init__(self) -> None:
        object.__setattr__(self, 'engage_delay_s',
                           as_float('engage_delay_s', self.engage_delay_s, non_negative=True))
        object.__setattr__(self, 'ramp_s', as_float('ramp_s', self.ramp_s, non_negative=True))
        object.__setattr__(self, 'max_adjust_speed_m_s', as_float(
            'max_adjust_speed_m_s', self.max_adjust_speed_m_s, positive=True))
        object.__setattr__(self, 'max_adjust_rot_rad_s', as_float(
            'max_adjust_rot_rad_s', self.max_adjust_rot_rad_s, positive=True))

    def phase(self, t_s: float) -> tuple[str, float]:
        """Return the phase and the ramp factor in [0, 1] at ``t_s`` after motion start.

        Args:
            t_s: Time since motion start.

        Returns:
            ``(phase, factor)`` with phase ``'waiting'``, ``'ramp'`` or ``'active'``.
        """
        if t_s < self.engage_delay_s:
            return 'waiting', 0.0
        t_ramp = t_s - self.engage_delay_s
        if t_ramp < self.ramp_s:
            return 'ramp', t_ramp / self.ramp_s
        return 'active', 1.0

    def speed_limit_si(self) -> Array:
        """Return the per-axis hard adjustment speed limit ``[v, v, v, w, w, w]`` in SI."""
        v, w = self.max_adjust_speed_m_s, self.max_adjust_rot_rad_s
        return np.array([v, v, v, w, w, w])


@dataclass(frozen=True)
class SafetyConfig:
    """Safety limits applied by :class:`dobhsmic.core.pipeline.ForceControlPipeline`.

    Attributes:
        force_limit_n: ``|F_hat_z|`` above this latches the ``backoff`` state (> 0).
        backoff_speed_m_s: Retraction speed along -Z of tool0 while backing off (> 0).
        joint_speed_scale: Fraction (0, 1] of the joint speed limits (paper Table 1) that a
            command may move per cycle.
        joint_limit_margin_rad: Margin kept inside the joint position limits (>= 0).
    """

    force_limit_n: float = 150.0
    backoff_speed_m_s: float = 0.005
    joint_speed_scale: float = 1.0
    joint_limit_margin_rad: float = 0.0

    def __post_init__(self) -> None:
        object.__setattr__(self, 'force_limit_n',
                           as_float('force_limit_n', self.force_limit_n, positive=True))
        object.__setattr__(self, 'backoff_speed_m_s',
                           as_float('backoff_speed_m_s', self.backoff_speed_m_s, positive=True))
        scale = as_float('joint_speed_scale', self.joint_speed_scale, positive=True)
        require(scale <= 1.0, ConfigError,
                f'joint_speed_scale: expected a number in (0, 1], got {scale}')
        object.__setattr__(self, 'joint_speed_scale', scale)
        object.__setattr__(self, 'joint_limit_margin_rad', as_float(
            'joint_limit_margin_rad', self.joint_limit_margin_rad, non_negative=True))


@dataclass(frozen=True)
class ControllerConfig:
    """Everything a force controller and the pipeline need besides the models.

    Attributes:
        type: One of :data:`CONTROLLER_TYPES` (``'none'``: no force controller).
        gain_set: The gain set (:data:`DEFAULT_GAIN_SET` by default).
        desired_wrench_tool0: F_d, the desired external wrench ON the robot in tool0
            (DESIGN.md section 4: pressing gives fz < 0, e.g. ``[0, 0, -40, 0, 0, 0]``). Only
            its force-controlled components ((I - S) F_d) are used.
        dt_s: Control cycle dT (> 0).
        startup: Start-up phases and adjustment limits.
        safety: Pipeline safety limits.
        force_dims_feedforward: True (default): the reference's motion along force-controlled
            axes is a feed-forward the controller adjusts around (the recorded planning
            trajectory of experiment 4 is followed and corrected); False: the paper's literal
            ``e_I = x - S x_d``, i.e. the reference is ignored along force-controlled axes.
            Both are identical when the reference does not move along those axes (exp. 1-3).
    """

    type: str = 'hsmic'
    gain_set: GainSet = field(default_factory=lambda: load_gain_set(DEFAULT_GAIN_SET))
    desired_wrench_tool0: Vec6 = (0.0, 0.0, DEFAULT_DESIRED_FORCE_N, 0.0, 0.0, 0.0)
    dt_s: float = CONTROL_DT_S
    startup: StartupConfig = field(default_factory=StartupConfig)
    safety: SafetyConfig = field(default_factory=SafetyConfig)
    force_dims_feedforward: bool = True

    def __post_init__(self) -> None:
        require(self.type in CONTROLLER_TYPES, ConfigError,
                f'type: expected one of {list(CONTROLLER_TYPES)}, got {describe(self.type)}')
        require(isinstance(self.gain_set, GainSet), ConfigError,
                f'gain_set: expected GainSet, got {type(self.gain_set).__name__}')
        object.__setattr__(self, 'desired_wrench_tool0',
                           as_vec6('desired_wrench_tool0', self.desired_wrench_tool0))
        object.__setattr__(self, 'dt_s', as_float('dt_s', self.dt_s, positive=True))
        require(isinstance(self.startup, StartupConfig), ConfigError,
                f'startup: expected StartupConfig, got {type(self.startup).__name__}')
        require(isinstance(self.safety, SafetyConfig), ConfigError,
                f'safety: expected SafetyConfig, got {type(self.safety).__name__}')
        require(isinstance(self.force_dims_feedforward, bool), ConfigError,
                'force_dims_feedforward: expected true or false, got '
                f'{describe(self.force_dims_feedforward)}')

    @property
    def desired_force_n(self) -> float:
        """The desired tool0 fz (N, on the robot)."""
        return self.desired_wrench_tool0[2]
