"""Base inertial parameters by weighted least squares on the excitation recordings.

Signal processing (:func:`excitation_signals`), per recording:

1. the effort is the drive torque averaged over the cycle ending at the sample; the mean of
   two neighbouring samples aligns it with the joint positions;
2. the identified ripple ``ripple(q)`` and friction ``tau_f(v)`` are removed, ``v`` the
   encoder central difference (the velocity signal is too noisy for the steep friction near
   rest);
3. positions and the remaining torque pass the same zero-phase Butterworth low-pass;
   velocities and accelerations are central differences of the filtered positions;
4. the first and last ``edge_s`` (filter transients) are dropped and the rest decimated to
   ``decimate_s`` (neighbouring samples of a low-passed signal are not independent).

The fit (:func:`fit_base_parameters`) stacks ``Y_base(q, dq, ddq) beta = tau`` for every
joint and sample, solves it by least squares, estimates each joint's residual standard
deviation and solves again weighted by its inverse. The covariance is the weighted normal
matrix inverse scaled by the reduced chi-square and by the residuals' integrated
autocorrelation time (correlated residuals carry less information than their count).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from dobhsmic.core.dynamics import RobotDynamics
from dobhsmic.core.errors import ConfigError, as_float, require
from dobhsmic.core.identification.base_parameters import BaseParameters, torque_regressor
from dobhsmic.core.identification.errors import IdentificationError
from dobhsmic.core.identification.robot_interface import Recording
from dobhsmic.core.metrics import lowpass_zero_phase

Array = NDArray[np.float64]
TorqueOfVelocity = Callable[[Array], Array]
TorqueOfPosition = Callable[[Array], Array]


@dataclass(frozen=True)
class InertialFitSettings:
    """Signal processing of the inertial fit.

    Attributes:
        cutoff_hz: Low-pass cut-off of positions and torques, Hz.
        filter_order: Butterworth order (applied forwards and backwards).
        decimate_s: Spacing of the samples entering the fit, s.
        edge_s: Dropped at each end of a recording, s.
    """

    cutoff_hz: float = 5.0
    filter_order: int = 2
    decimate_s: float = 0.05
    edge_s: float = 1.0

    def __post_init__(self) -> None:
        for name in ('cutoff_hz', 'decimate_s'):
            as_float(f'inertial.{name}', getattr(self, name), positive=True)
        as_float('inertial.edge_s', self.edge_s, non_negative=True)
        require(isinstance(self.filter_order, int) and self.filter_order >= 1, ConfigError,
                f'inertial.filter_order: expected an integer >= 1, got {self.filter_order!r}')


@dataclass(frozen=True)
class ExcitationSignals:
    """Filtered samples of one excitation run.

    Attributes:
        q_rad, dq_rad_s, ddq_rad_s2: Joint motion (M, n).
        tau_nm: Torque left for the rigid body: effort - ripple - friction (M, n), N m.
    """

    q_rad: Array
    dq_rad_s: Array
    ddq_rad_s2: Array
    tau_nm: Array


@dataclass(frozen=True)
class InertialFit:
    """Identified base parameters.

    Attributes:
        beta: Base parameters (r,).
        std: Their standard errors (r,).
        residual_std_nm: Residual standard deviation per joint (n,), N m.
        samples: Samples per joint that entered the fit.
        condition: Condition number of the column-normalised weighted regressor.
        correlation_time: Integrated autocorrelation time of the residuals the covariance
            was inflated by (:func:`correlation_time`), samples.
    """

    beta: Array
    std: Array
    residual_std_nm: Array
    samples: int
    condition: float
    correlation_time: float = 1.0


def excitation_signals(recording: Recording, settings: InertialFitSettings,
                       friction: TorqueOfVelocity, ripple: TorqueOfPosition,
                       ) -> ExcitationSignals:
    """Filtered motion and rigid-body torque of a recording (module docstring).

    Args:
        recording: An excitation run (uniform sampling).
        settings: Signal processing.
        friction: Identified friction ``tau_f(dq)`` on (M, n) arrays.
        ripple: Identified ripple ``r(q)`` on (M, n) arrays.

    Returns:
        The decimated samples.

    Raises:
        IdentificationError: When the recording is too short for the edges and filter.
    """
    data = recording.arrays()
    t = data['t_s']
    dt = float(np.median(np.diff(t))) if t.size > 1 else 0.0
    edge = int(round(settings.edge_s / dt)) if dt > 0.0 else 0
    if t.size < 2 * edge + 20:
        raise IdentificationError(f'excitation {recording.label!r}: expected more than '
                                  f'{2 * edge + 20} samples, got {t.size}')
    q = data['q_rad']
    tau = data['tau_nm'].copy()
    tau[:-1] = 0.5 * (tau[:-1] + tau[1:])
    v = np.gradient(q, dt, axis=0)
    rigid = tau - ripple(q) - friction(v)
    q_f = lowpass_zero_phase(t, q, settings.cutoff_hz, settings.filter_order)
    rigid_f = lowpass_zero_phase(t, rigid, settings.cutoff_hz, settings.filter_order)
    dq_f = np.gradient(q_f, dt, axis=0)
    ddq_f = np.gradient(dq_f, dt, axis=0)
    step = max(int(round(settings.decimate_s / dt)), 1)
    idx = np.arange(edge, t.size - edge - 1, step)
    return ExcitationSignals(q_f[idx], dq_f[idx], ddq_f[idx], rigid_f[idx])


def _stack(dynamics: RobotDynamics, base: BaseParameters,
           signals: Sequence[ExcitationSignals]) -> tuple[Array, Array]:
    rows, rhs = [], []
    for s in signals:
        for k in range(s.q_rad.shape[0]):
            full = torque_regressor(dynamics, s.q_rad[k], s.dq_rad_s[k], s.ddq_rad_s2[k])
            rows.append(base.base_regressor(full))
            rhs.append(s.tau_nm[k])
    return np.stack(rows), np.stack(rhs)


def fit_base_parameters(dynamics: RobotDynamics, base: BaseParameters,
                        signals: Sequence[ExcitationSignals]) -> InertialFit:
    """Weighted least-squares base parameters (module docstring).

    Args:
        dynamics: Model (kinematics; its inertial values are not used).
        base: The base-parameter structure.
        signals: Processed excitation runs.

    Returns:
        The fit.

    Raises:
        IdentificationError: When the data do not determine every base parameter.
    """
    y, tau = _stack(dynamics, base, signals)
    m, n, r = y.shape
    if m * n < 3 * r:
        raise IdentificationError(f'inertial fit: expected at least {3 * r} equations for '
                                  f'{r} base parameters, got {m * n}')
    a = y.reshape(m * n, r)
    b = tau.reshape(m * n)
    beta, *_ = np.linalg.lstsq(a, b, rcond=None)
    res = (a.dot(beta) - b).reshape(m, n)
    sigma = np.maximum(res.std(axis=0), 1e-6)
    w = np.tile(1.0 / sigma, m)
    aw = a * w[:, None]
    norms = np.linalg.norm(aw, axis=0)
    cond = float(np.linalg.cond(aw / np.where(norms > 0.0, norms, 1.0)))
    if not np.all(norms > 0.0) or cond > 1e10:
        raise IdentificationError(f'inertial fit: expected an excitation that moves every '
                                  f'base parameter (condition < 1e10), got {cond:.3g}')
    beta, *_ = np.linalg.lstsq(aw, b * w, rcond=None)
    res_w = aw.dot(beta) - b * w
    dof = max(m * n - r, 1)
    chi2 = float(res_w.dot(res_w)) / dof
    res = (a.dot(beta) - b).reshape(m, n)
    inflation = correlation_time(res)
    cov = np.linalg.inv(aw.T.dot(aw)) * max(chi2, 1.0) * inflation
    return InertialFit(np.asarray(beta), np.sqrt(np.diag(cov)), res.std(axis=0), m, cond,
                       inflation)


def correlation_time(residuals: Array, max_lag: int = 50) -> float:
    """Integrated autocorrelation time of the residuals (samples; 1 for white residuals).

    ``1 + 2 sum_k rho_k`` per joint, summed until the autocorrelation ``rho_k`` first drops
    below 0.05, averaged over the joints. Correlated residuals (model error, filtered noise)
    carry less information than their count: the covariance is inflated by this factor.
    """
    taus = []
    for x in (residuals - residuals.mean(axis=0)).T:
        var = float(x.dot(x))
        if var <= 0.0:
            continue
        tau = 1.0
        for k in range(1, min(max_lag, x.size - 1)):
            rho = float(x[:-k].dot(x[k:])) / var
            if rho < 0.05:
                break
            tau += 2.0 * rho
        taus.append(tau)
    return float(np.mean(taus)) if taus else 1.0
