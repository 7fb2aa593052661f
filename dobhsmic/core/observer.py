"""Generalized-momentum disturbance observer (paper eqs. 7-11) and the naive estimate.

Continuous time (eqs. 7-10), with ``beta = tau + C_r^T dq - G - tau_f + tau_comp``::

    p     = M(q) dq
    p_hat = p(0) + integral_0^t (beta + r) dt          (p_hat(0) = p(0))
    r     = K_I (p - p_hat)

so ``r_dot = K_I (p_dot - beta - r)``: each ``r_i`` is a first-order low-pass (time constant
``1 / K_I,i``) of the disturbance ``p_dot - beta = tau_ext + model_error - tau_comp``. With
``tau_comp`` equal to the model error, ``r`` converges to the external joint torque
``tau_ext = J^T F`` and ``F_hat = J^-T r`` (eq. 11) to the external wrench on tool0 (the
damped inverse of :mod:`dobhsmic.core.dynamics`). No joint acceleration is used anywhere.

Discrete time (sample period ``dt``, index k). Over one period the disturbance
``d = p_dot - beta`` is taken as constant and ``beta`` as linear in time, which gives the
exact solution of the first-order law above:

    d_k   = (p_k - p_{k-1}) / dt - (beta_k + beta_{k-1}) / 2      (trapezoidal beta)
    r_k   = a r_{k-1} + (1 - a) d_k,        a = exp(-K_I dt)      (per joint)
    p_hat_k = p_k - r_k / K_I

It is unconditionally stable (``0 < a < 1`` for any gain), needs only the momentum difference
(no acceleration) and for a step of the external torque aligned with a sample reproduces
``r(t_k) = tau_ext (1 - exp(-K_I t_k))`` exactly.

The naive estimate beside it (the paper's "direct estimate through the Jacobian and the joint
torques", DESIGN.md section 9) is the quasi-static one without observer dynamics:

    naive_wrench = J^-T (tau_model - tau_measured),   tau_model = G + tau_f + C_r dq

It ignores ``M ddq`` (no acceleration is ever used) and applies no compensation. Sign: from
eq. 1, ``tau_d = M ddq + C_r dq + G + tau_f - tau``, so the model torque minus the measured
torque is the disturbance ON the robot, the same quantity ``r`` estimates and the sign
DESIGN.md section 4 requires for every wrench; DESIGN.md section 9 writes the difference the
other way round (``tau_measured - tau_model``), which would be the wrench the robot exerts.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from dobhsmic.core.dynamics import DEFAULT_JACOBIAN_DAMPING, JointTerms, RobotDynamics
from dobhsmic.core.errors import (
    ConfigError,
    InputError,
    check_vector,
    describe,
    require,
)
from dobhsmic.core.friction import FrictionModel
from dobhsmic.core.observer_config import EffortRipple, JointFriction, ObserverConfig
from dobhsmic.core.torque_compensation import TorqueCompensation, compensation_increment

Array = NDArray[np.float64]

__all__ = ['EffortRipple', 'JointFriction', 'MomentumObserver', 'ObserverConfig',
           'ObserverEstimate', 'TorqueCompensation', 'compensation_increment', 'naive_wrench']



# ---------------------------------------------------------------------------- observer
class ObserverEstimate(NamedTuple):
    """Output of one observer update.

    Attributes:
        r_nm: Residual r = K_I (p - p_hat) (n,), N m: estimated external joint torque.
        wrench_tool0: ``J^-T r`` (6,): wrench on the robot about tool0, in tool0 (eq. 11),
            or the point-contact estimate of ``ObserverConfig.point_contact``.
        naive_wrench_tool0: ``J^-T (G + tau_f + C_r dq - tau)`` (6,), no observer.
        tau_compensation_nm: The compensation torque used this cycle (n,), N m.
    """

    r_nm: Array
    wrench_tool0: Array
    naive_wrench_tool0: Array
    tau_compensation_nm: Array


class MomentumObserver:
    """Eqs. 7-11 with the exact first-order discretisation of the module docstring."""

    def __init__(self, dynamics: RobotDynamics, config: ObserverConfig,
                 compensation: TorqueCompensation | None = None) -> None:
        """Create an observer (call :meth:`reset` or let the first update initialise it).

        Args:
            dynamics: Nominal dynamics (tool frame = the wrench frame).
            config: Gains, period, friction, damping.
            compensation: Optional additive joint-torque term.
        """
        if not isinstance(config, ObserverConfig):
            raise ConfigError(f'config: expected an ObserverConfig, got {describe(config)}')
        self.dynamics = dynamics
        self.config = config
        self.compensation: TorqueCompensation | None = compensation
        n = dynamics.n
        gains = config.gains
        if gains.size == 1:
            gains = np.full(n, float(gains[0]))       # one value for every joint
        self._gains = gains
        self._a = np.exp(-gains * config.dt_s)
        one_minus_a = 1.0 - self._a
        self._b_over_dt = one_minus_a / config.dt_s
        self._half_b = 0.5 * one_minus_a
        n = dynamics.n
        require(gains.size == n, ConfigError,
                f'gains_per_s: expected {n} values (one per joint of the model), got '
                f'{gains.size}')
        require(compensation is None or compensation.n == n, ConfigError,
                f'compensation: expected a table of {n} joints, got '
                f'{None if compensation is None else compensation.n}')
        self._zero = np.zeros(n)
        self._friction = config.friction.for_joints(n)
        self._ripple = config.effort_ripple
        self._contact = config.point_contact
        if self._contact is not None:
            self._contact.check_joints(n)
        self._window = config.friction_velocity_window
        self._q_history = np.zeros((self._window + 1, n))
        self._t_history = np.zeros(self._window + 1)
        self._q_count = 0
        self._initialized = False
        self._r = np.zeros(n)
        self._p_prev = np.zeros(n)
        self._beta_prev = np.zeros(n)
        self._beta_valid = False
        self._warm = False
        self.samples = 0

    def _coefficients(self, dt_s: float) -> tuple[Array, Array, Array]:
        """``(a, (1 - a) / dt, (1 - a) / 2)`` of the module docstring for a period ``dt_s``."""
        if not (dt_s > 0.0 and math.isfinite(dt_s)):
            raise InputError(f'dt_s: expected a finite number > 0, got {dt_s!r}')
        a = np.exp(-self._gains * dt_s)
        one_minus_a = 1.0 - a
        return a, one_minus_a / dt_s, 0.5 * one_minus_a

    # ---------------------------------------------------------------- state access
    @property
    def initialized(self) -> bool:
        """True once reset (explicitly or by the first update)."""
        return self._initialized

    @property
    def r_nm(self) -> Array:
        """Current residual r (n,), N m (a copy)."""
        return self._r.copy()

    @property
    def p_hat(self) -> Array:
        """Current momentum estimate ``p - r / K_I`` at the last sample (n,)."""
        return np.asarray(self._p_prev - self._r / self._gains)

    # ---------------------------------------------------------------- operation
    def reset(self, q: ArrayLike, dq: ArrayLike,
              tau_measured_nm: ArrayLike | None = None) -> None:
        """Restart: ``p_hat(0) = p(0)`` and ``r = 0``.

        Args:
            q: Joint positions (n,), rad.
            dq: Joint velocities (n,), rad/s.
            tau_measured_nm: Joint torque at the reset sample (optional). Without it the first
                update integrates ``beta`` with its end value only (rectangle rule) instead of
                the trapezoid.
        """
        n = self.dynamics.n
        q, dq = check_vector('q', q, n), check_vector('dq', dq, n)
        self._q_count = 0
        if tau_measured_nm is not None:
            tau = check_vector('tau_measured_nm', tau_measured_nm, n)
            terms = self.dynamics.terms(q, dq, kinematics=False, validate=False)
            self._p_prev = terms.M.dot(dq)
            self._beta_prev = self._beta(terms, tau, self.config.dt_s)[1]
            self._beta_valid = True
        else:
            self._p_prev = self.dynamics.mass_matrix(q).dot(dq)
            self._beta_valid = False
        if self.compensation is not None:
            self.compensation.reset_search()
        self._r = np.zeros(n)
        self._initialized = True
        self._warm = False
        self.samples = 0

    def restart_warm(self) -> None:
        """Bridge a gap in the samples: the next update keeps ``r`` and re-seeds ``p_hat``.

        Over a gap the torques are unknown, so integrating across it would be wrong; setting
        ``p_hat = p - r / K_I`` at the next sample holds the residual at its last value (the
        best estimate of a slowly varying contact) instead of restarting it from 0. The
        encoder history of ``friction_velocity_window`` restarts too.
        """
        self._warm = True
        self._q_count = 0

    def update(self, q: ArrayLike, dq: ArrayLike, tau_measured_nm: ArrayLike,
               dt_s: float | None = None) -> ObserverEstimate:
        """Advance one sample period and return the estimate.

        Args:
            q: Joint positions (6,), rad (encoder).
            dq: Joint velocities (6,), rad/s (velocity signal).
            tau_measured_nm: Joint torques from the motor currents (6,), N m.
            dt_s: Time since the previous sample (from the stamps), s; None: ``config.dt_s``.
                The discretisation of the module docstring is exact for any ``dt_s``.

        Returns:
            :class:`ObserverEstimate`. The first call after construction resets the observer
            at that sample and returns ``r = 0``.

        Raises:
            InputError: On invalid inputs.
        """
        q, dq, tau = self._check_inputs(q, dq, tau_measured_nm)
        return self.update_from_terms(
            self.dynamics.terms(q, dq, kinematics=False, validate=False), tau, dt_s)

    def update_from_terms(self, terms: JointTerms, tau_measured_nm: Array,
                          dt_s: float | None = None) -> ObserverEstimate:
        """:meth:`update` on the terms of a pass of ``dynamics.terms`` at the sample's q, dq.

        Args:
            terms: Joint-space terms at the sample (``dynamics.terms(q, dq)``).
            tau_measured_nm: Joint torques from the motor currents (n,), N m (validated).
            dt_s: Time since the previous sample, s (None: ``config.dt_s``).

        Returns:
            :class:`ObserverEstimate`.
        """
        comp, beta, quasi = self._beta(terms, tau_measured_nm,
                                       self.config.dt_s if dt_s is None else dt_s)
        p = terms.M.dot(terms.dq)
        if not self._initialized:
            self._initialized = True
            self._r = np.zeros(self.dynamics.n)
        elif self._warm:
            self._warm = False  # r kept: p_hat = p - r / K_I (restart_warm)
        else:
            beta_prev = self._beta_prev if self._beta_valid else beta
            if dt_s is None or dt_s == self.config.dt_s:
                a, b_over_dt, half_b = self._a, self._b_over_dt, self._half_b
            else:
                a, b_over_dt, half_b = self._coefficients(dt_s)
            self._r = (a * self._r + b_over_dt * (p - self._p_prev)
                       - half_b * (beta + beta_prev))
        self._p_prev = p
        self._beta_prev = beta
        self._beta_valid = True
        self.samples += 1
        j_inv_t = self.dynamics.invert_jacobian(terms.J, self.config.jacobian_damping).J_inv_T
        r = self._r
        wrench = (j_inv_t.dot(r) if self._contact is None
                  else self._contact.wrench(terms.J, r))
        return ObserverEstimate(r.copy(), wrench,
                                j_inv_t.dot(terms.C_r.dot(terms.dq) - quasi),
                                comp if comp is not self._zero else self._zero.copy())

    def _friction_velocity(self, q: Array, dq: Array, dt_s: float) -> Array:
        """The velocity the friction is evaluated at (``friction_velocity_window``).

        Pushes ``q`` and its time (``dt_s`` after the previous sample) into the encoder
        history; until ``m`` samples are there the difference spans the samples seen, and
        with none (after a reset or a warm restart) the velocity signal is used.
        """
        if self._window == 0:
            return dq
        m = self._window
        slot = self._q_count % (m + 1)
        t_s = 0.0 if self._q_count == 0 else self._t_history[(slot - 1) % (m + 1)] + dt_s
        self._q_history[slot] = q
        self._t_history[slot] = t_s
        span = min(self._q_count, m)
        self._q_count += 1
        if span == 0:
            return dq
        old = (self._q_count - 1 - span) % (m + 1)
        return np.asarray((q - self._q_history[old]) / (t_s - self._t_history[old]))

    def _beta(self, terms: JointTerms, tau: Array,
              dt_s: float) -> tuple[Array, Array, Array]:
        """``(tau_comp, beta, tau - G - tau_f)`` of eq. 10 at the terms' state."""
        if self._ripple is not None:
            tau = tau - self._ripple.torque(terms.q)
        quasi = tau - terms.G - self._friction.torque(
            self._friction_velocity(terms.q, terms.dq, dt_s))
        beta = quasi + terms.C_r.T.dot(terms.dq)
        if self.compensation is not None:
            comp = self.compensation.torque(terms.q)
            beta += comp
        else:
            comp = self._zero
        return comp, beta, quasi

    def check_inputs(self, q: ArrayLike, dq: ArrayLike,
                     tau: ArrayLike) -> tuple[Array, Array, Array]:
        """The inputs of :meth:`update` validated, as float64 arrays.

        For :meth:`update_from_terms` on a pass shared with the controller.

        Args:
            q: Joint positions (n,), rad.
            dq: Joint velocities (n,), rad/s.
            tau: Motor-current joint torques (n,), N m.

        Raises:
            InputError: On a wrong shape or a non-finite value.
        """
        return self._check_inputs(q, dq, tau)

    def _check_inputs(self, q: ArrayLike, dq: ArrayLike,
                      tau: ArrayLike) -> tuple[Array, Array, Array]:
        """Validate the three inputs with one finiteness test in the common case."""
        shape = (self.dynamics.n,)
        if (type(q) is np.ndarray and type(dq) is np.ndarray and type(tau) is np.ndarray
                and q.shape == shape and dq.shape == shape and tau.shape == shape
                and q.dtype == np.float64 and dq.dtype == np.float64
                and tau.dtype == np.float64
                and math.isfinite(q.dot(q) + dq.dot(dq) + tau.dot(tau))):
            return q, dq, tau
        n = shape[0]
        return (check_vector('q', q, n), check_vector('dq', dq, n),
                check_vector('tau_measured_nm', tau, n))


def naive_wrench(dynamics: RobotDynamics, q: ArrayLike, dq: ArrayLike,
                 tau_measured_nm: ArrayLike, friction: FrictionModel,
                 damping: float = DEFAULT_JACOBIAN_DAMPING) -> Array:
    """The naive estimate ``J^-T ((G + tau_f + C_r dq) - tau)`` alone (6,).

    Args:
        dynamics: Nominal dynamics.
        q: Joint positions (6,), rad.
        dq: Joint velocities (6,), rad/s.
        tau_measured_nm: Measured joint torques (6,), N m.
        friction: Nominal friction model.
        damping: Maximum ``lambda^2`` of the damped inverse.

    Returns:
        Wrench on the robot about tool0 in tool0 (6,).
    """
    t = dynamics.terms(q, dq, kinematics=False)
    tau = check_vector('tau_measured_nm', tau_measured_nm, dynamics.n)
    model_torque = t.G + friction.for_joints(dynamics.n).torque(t.dq) + t.C_r.dot(t.dq)
    return np.asarray(dynamics.invert_jacobian(t.J, damping).J_inv_T.dot(model_torque - tau))
