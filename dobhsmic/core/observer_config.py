"""Settings of the momentum observer (:class:`ObserverConfig`) and the laws it takes.

:class:`JointFriction` (eq. 2, :class:`dobhsmic.core.friction.FrictionModel`, or an identified
law) and :class:`EffortRipple` (a motor torque ripple) are the protocols of what
:class:`dobhsmic.core.observer.MomentumObserver` subtracts; :class:`ObserverConfig` holds the
gains, the period and those models, validated on construction.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Protocol, runtime_checkable

import numpy as np
from numpy.typing import ArrayLike, NDArray

from dobhsmic.core.config import CONTROL_DT_S
from dobhsmic.core.contact_wrench import PointContact
from dobhsmic.core.dynamics import DEFAULT_JACOBIAN_DAMPING
from dobhsmic.core.errors import ConfigError, as_float, as_vector, describe, require
from dobhsmic.core.friction import FrictionModel
from dobhsmic.core.identification.friction_law import FrictionLaw

Array = NDArray[np.float64]


@runtime_checkable
class JointFriction(Protocol):
    """A joint friction law: eq. 2 (:class:`FrictionModel`) or an identified one."""

    def torque(self, dq: Array) -> Array:
        """Friction torque (n,) at joint velocities (n,), N m."""
        ...

    def for_joints(self, n: int) -> JointFriction:
        """The law for an ``n``-joint arm (raises ConfigError when it cannot be)."""
        ...


@runtime_checkable
class EffortRipple(Protocol):
    """A position-periodic error of the effort signal (motor torque ripple)."""

    def torque(self, q_rad: ArrayLike) -> Array:
        """Ripple (n,) at joint positions (n,), N m."""
        ...


@dataclass(frozen=True, eq=False)
class ObserverConfig:
    """Settings of :class:`MomentumObserver` (validated on construction).

    After construction ``gains_per_s`` holds a read-only float64 array of shape (n,), one
    gain per joint (the observer checks ``n`` against its model).

    Attributes:
        gains_per_s: Diagonal of K_I per joint (all > 0), 1/s (the paper: 1, 10, 5, 0.5, 1,
            0.01).
        dt_s: Sample period of :meth:`MomentumObserver.update` (> 0), s.
        friction: Joint friction subtracted in ``beta``: the nominal eq. 2 model, or an
            identified law (:class:`dobhsmic.core.identification.friction_law.FrictionLaw`).
        jacobian_damping: Maximum ``lambda^2`` of the damped ``J^-T`` (>= 0).
        friction_velocity_window: The velocity the friction is evaluated at: 0 the velocity
            signal ``dq`` (the paper); ``m >= 1`` the encoder difference
            ``(q_k - q_{k-m}) / (m dt)`` (delayed by ``m dt / 2``, but free of the velocity
            signal's noise, which the steep friction near rest turns into a bias).
        effort_ripple: Ripple of the effort signal subtracted from the measured torque
            (:class:`dobhsmic.core.identification.ripple.RippleModel`), or None.
        point_contact: Estimate the wrench as a force through the tool's contact point
            (:mod:`dobhsmic.core.contact_wrench`) instead of ``J^-T r``, or None.
    """

    gains_per_s: ArrayLike
    dt_s: float = CONTROL_DT_S
    friction: FrictionModel | FrictionLaw = field(default_factory=FrictionModel)
    jacobian_damping: float = DEFAULT_JACOBIAN_DAMPING
    friction_velocity_window: int = 0
    effort_ripple: EffortRipple | None = None
    point_contact: PointContact | None = None
    _gains: Array = field(init=False, repr=False)

    def __post_init__(self) -> None:
        gains = as_vector('gains_per_s', self.gains_per_s, max(int(np.size(self.gains_per_s)), 1))
        require(bool(np.all(gains > 0.0)), ConfigError,
                f'gains_per_s: expected values > 0 (one per joint), got {gains.tolist()}')
        dt_s = as_float('dt_s', self.dt_s, positive=True)
        damping = as_float('jacobian_damping', self.jacobian_damping)
        require(damping >= 0.0, ConfigError,
                f'jacobian_damping: expected a number >= 0, got {damping!r}')
        require(isinstance(self.friction, JointFriction), ConfigError,
                f'friction: expected a friction law with torque(dq) and for_joints(n), got '
                f'{describe(self.friction)}')
        window = self.friction_velocity_window
        require(isinstance(window, (int, np.integer)) and not isinstance(window, bool)
                and window >= 0, ConfigError,
                f'friction_velocity_window: expected an integer >= 0, got {window!r}')
        require(self.effort_ripple is None or isinstance(self.effort_ripple, EffortRipple),
                ConfigError, f'effort_ripple: expected None or a ripple with torque(q), got '
                f'{describe(self.effort_ripple)}')
        require(self.point_contact is None or isinstance(self.point_contact, PointContact),
                ConfigError, f'point_contact: expected None or a PointContact, got '
                f'{describe(self.point_contact)}')
        object.__setattr__(self, 'friction_velocity_window', int(window))
        gains.flags.writeable = False
        object.__setattr__(self, 'gains_per_s', gains)
        object.__setattr__(self, '_gains', gains)
        object.__setattr__(self, 'dt_s', dt_s)
        object.__setattr__(self, 'jacobian_damping', damping)

    @property
    def gains(self) -> Array:
        """K_I diagonal as a typed read-only array (n,), 1/s."""
        return self._gains
