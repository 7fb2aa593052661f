"""Motor torque ripple of the effort signal: ``a sin(w q) + b cos(w q)`` per joint.

The ripple of a motor repeats ``h`` times per motor revolution (the ripple order, a motor
datasheet figure), i.e. ``w = h N`` times per joint radian (N: reduction ratio). It is a
function of the joint angle only, so the constant-velocity sweeps show it as a periodic
component of the effort along ``q``. :func:`fit_joint_ripple` removes a low-order
polynomial in ``q`` from every steady window (gravity and friction change slowly along a
window), fits ``(a, b)`` to what remains, and scans the integer orders ``1..max_order``: the
order with the most significant amplitude is kept (or the datasheet order when given), if
its amplitude exceeds ``significance`` standard errors; otherwise the joint has no ripple.
Windows shorter than ``min_periods`` ripple periods do not enter an order's fit (their
polynomial would absorb the ripple).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
import math
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from dobhsmic.core.errors import ConfigError, require

Array = NDArray[np.float64]


@dataclass(frozen=True, eq=False)
class RippleModel:
    """Ripple ``a sin(w q) + b cos(w q)`` per joint (``w = 0``: none).

    Attributes:
        cycles_per_rad: ``w = order * N`` per joint, 1/rad.
        sin_nm: ``a`` per joint, N m.
        cos_nm: ``b`` per joint, N m.
    """

    cycles_per_rad: Array
    sin_nm: Array
    cos_nm: Array

    def __post_init__(self) -> None:
        arrays = []
        for name in ('cycles_per_rad', 'sin_nm', 'cos_nm'):
            arr = np.array(getattr(self, name), dtype=np.float64).reshape(-1)
            require(bool(np.all(np.isfinite(arr))), ConfigError,
                    f'ripple.{name}: expected finite numbers, got {arr.tolist()}')
            arr.flags.writeable = False
            object.__setattr__(self, name, arr)
            arrays.append(arr)
        require(arrays[0].size == arrays[1].size == arrays[2].size, ConfigError,
                'ripple: expected equal lengths, got '
                f'{[a.size for a in arrays]}')
        require(bool(np.all(arrays[0] >= 0.0)), ConfigError,
                f'ripple.cycles_per_rad: expected values >= 0, got {arrays[0].tolist()}')

    @classmethod
    def none(cls, n: int) -> RippleModel:
        """No ripple on ``n`` joints."""
        return cls(np.zeros(n), np.zeros(n), np.zeros(n))

    @property
    def amplitude_nm(self) -> Array:
        """``sqrt(a^2 + b^2)`` per joint, N m."""
        return np.hypot(self.sin_nm, self.cos_nm)

    def torque(self, q_rad: ArrayLike) -> Array:
        """Ripple at joint positions ``q`` (n,) or (M, n), N m."""
        phase = np.asarray(q_rad, dtype=np.float64) * self.cycles_per_rad
        return np.asarray(self.sin_nm * np.sin(phase) + self.cos_nm * np.cos(phase))

    def to_mapping(self) -> dict[str, Any]:
        """Plain mapping (YAML)."""
        return {'cycles_per_rad': self.cycles_per_rad.tolist(),
                'sin_nm': self.sin_nm.tolist(), 'cos_nm': self.cos_nm.tolist()}

    @classmethod
    def from_mapping(cls, raw: Mapping[str, Any]) -> RippleModel:
        """Inverse of :meth:`to_mapping`."""
        keys = {'cycles_per_rad', 'sin_nm', 'cos_nm'}
        require(set(raw) == keys, ConfigError,
                f'ripple: expected keys {sorted(keys)}, got {sorted(raw)}')
        return cls(raw['cycles_per_rad'], raw['sin_nm'], raw['cos_nm'])


@dataclass(frozen=True)
class JointRippleFit:
    """The ripple of one joint.

    Attributes:
        joint: Joint (0-based).
        order: Selected order per motor revolution (0: no significant ripple).
        cycles_per_rad: ``order * N`` (0 when none), 1/rad.
        sin_nm: ``a``, N m.
        cos_nm: ``b``, N m.
        amplitude_std_nm: Standard error of the amplitude, N m.
        scan: Amplitude and its standard error per scanned order.
        noise_std_nm: Standard deviation of the effort noise (what is left after the
            per-window polynomial and the ripple), N m.
    """

    joint: int
    order: int
    cycles_per_rad: float
    sin_nm: float
    cos_nm: float
    amplitude_std_nm: float
    scan: dict[int, tuple[float, float]] = field(default_factory=dict)
    noise_std_nm: float = 0.0


def _detrend(x: Array, y: Array, degree: int) -> Array:
    """``y`` minus its least-squares polynomial of ``degree`` in ``x`` (columns of y)."""
    span = max(float(x.max() - x.min()), 1e-12)
    u = (x - 0.5 * (x.max() + x.min())) / span
    basis = np.vander(u, degree + 1)
    coef, *_ = np.linalg.lstsq(basis, y, rcond=None)
    return np.asarray(y - basis.dot(coef))


def _fit_order(windows: Sequence[tuple[Array, Array]], w: float, degree: int,
               min_periods: float) -> tuple[float, float, float] | None:
    xs, ys = [], []
    for q, tau in windows:
        if w * float(q.max() - q.min()) < 2.0 * math.pi * min_periods:
            continue
        cols = np.column_stack([np.sin(w * q), np.cos(w * q), tau])
        res = _detrend(q, cols, degree)
        xs.append(res[:, :2])
        ys.append(res[:, 2])
    if not xs:
        return None
    x = np.concatenate(xs)
    y = np.concatenate(ys)
    gram = x.T.dot(x)
    if np.linalg.cond(gram) > 1e8:
        return None
    coef = np.linalg.solve(gram, x.T.dot(y))
    res = y - x.dot(coef)
    dof = max(y.size - 2 - len(xs) * (degree + 1), 1)
    var = float(res.dot(res)) / dof
    cov = np.linalg.inv(gram) * var
    amp = float(np.hypot(*coef))
    if amp > 0.0:
        grad = coef / amp
        amp_std = float(math.sqrt(max(grad.dot(cov).dot(grad), 0.0)))
    else:
        amp_std = float(math.sqrt(np.trace(cov) / 2.0))
    return float(coef[0]), float(coef[1]), amp_std


def fit_joint_ripple(joint: int, windows: Sequence[tuple[Array, Array]],
                     reduction_ratio: float, max_order: int = 12,
                     datasheet_order: int | None = None, degree: int = 2,
                     min_periods: float = 2.0, significance: float = 5.0) -> JointRippleFit:
    """Identify one joint's ripple from its constant-velocity windows (module docstring).

    Args:
        joint: Joint (0-based).
        windows: ``(q_rad, tau_nm)`` sample arrays of the joint's steady windows.
        reduction_ratio: N of the joint.
        max_order: Highest order scanned.
        datasheet_order: Use this order instead of the scan's best (None: the scan's).
        degree: Degree of the per-window polynomial removed first.
        min_periods: Fewest ripple periods a window must span to enter a fit.
        significance: Amplitude / standard error needed to keep the ripple.

    Returns:
        The fit (order 0 when no ripple is significant or no window is long enough).
    """
    scan: dict[int, tuple[float, float]] = {}
    coefs: dict[int, tuple[float, float]] = {}
    orders = range(1, max_order + 1)
    if datasheet_order is not None and datasheet_order not in orders:
        orders = range(1, datasheet_order + 1)
    for h in orders:
        fit = _fit_order(windows, h * reduction_ratio, degree, min_periods)
        if fit is not None:
            scan[h] = (float(np.hypot(fit[0], fit[1])), fit[2])
            coefs[h] = (fit[0], fit[1])
    if datasheet_order is not None:
        best = datasheet_order if datasheet_order in scan else 0
    else:
        ratios = {h: a / max(s, 1e-12) for h, (a, s) in scan.items()}
        best = max(ratios, key=lambda h: ratios[h]) if ratios else 0
    if best == 0 or scan[best][0] < significance * scan[best][1]:
        return JointRippleFit(joint, 0, 0.0, 0.0, 0.0, scan[best][1] if best else 0.0, scan,
                              _noise_std(windows, degree, 0.0, 0.0, 0.0))
    a, b = coefs[best]
    w = best * reduction_ratio
    return JointRippleFit(joint, best, w, a, b, scan[best][1], scan,
                          _noise_std(windows, degree, w, a, b))


def _noise_std(windows: Sequence[tuple[Array, Array]], degree: int, w: float, a: float,
               b: float) -> float:
    """RMS of the windows after the polynomial and the ripple ``a sin + b cos``."""
    total, count = 0.0, 0
    for q, tau in windows:
        if q.size <= degree + 1:
            continue
        res = _detrend(q, tau - a * np.sin(w * q) - b * np.cos(w * q), degree)
        total += float(res.dot(res))
        count += q.size - degree - 1
    return math.sqrt(total / count) if count else 0.0


def ripple_model(fits: Sequence[JointRippleFit], n: int) -> RippleModel:
    """The :class:`RippleModel` of per-joint fits (joints without a fit: no ripple)."""
    w, a, b = np.zeros(n), np.zeros(n), np.zeros(n)
    for fit in fits:
        w[fit.joint], a[fit.joint], b[fit.joint] = fit.cycles_per_rad, fit.sin_nm, fit.cos_nm
    return RippleModel(w, a, b)
