"""Two small causal/centred filters of the sensor-free calibration and ripple identification.

- :func:`moving_average`: centred moving average along axis 0, edge-padded (zero phase).
- :func:`observer_lowpass`: the momentum observer's response ``r`` to an input torque
  ``u``, i.e. its first-order law (eq. 9, ``dr/dt = K_I (u - r)``) discretised with the
  trapezoidal rule at the control period.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

Array = NDArray[np.float64]


def moving_average(x: Array, n_avg: int) -> Array:
    """Centred moving average of ``n_avg`` samples along axis 0 (edge-padded).

    Args:
        x: Samples (M, n).
        n_avg: Window length in samples; ``<= 1`` (or a window longer than the data)
            returns a copy of ``x``.

    Returns:
        The averaged samples (M, n).
    """
    if n_avg <= 1 or len(x) <= n_avg:
        return np.array(x, dtype=np.float64)
    kernel = np.ones(n_avg) / n_avg
    pad = n_avg // 2
    padded = np.pad(x, ((pad, n_avg - 1 - pad), (0, 0)), mode='edge')
    return np.column_stack([np.convolve(padded[:, i], kernel, mode='valid')
                            for i in range(x.shape[1])])


def observer_lowpass(u: Array, gain_per_s: float, dt_s: float) -> Array:
    """The observer's response ``r`` to an input torque ``u`` (M, n) (eq. 9 discretised).

    Args:
        u: Input torque samples (M, n), one per control cycle.
        gain_per_s: Observer gain K_I (all columns), 1/s.
        dt_s: Control period, s.

    Returns:
        ``r`` (M, n), starting at ``r_0 = u_0``.
    """
    a = math.exp(-gain_per_s * dt_s)
    half_b = 0.5 * (1.0 - a)
    y = np.empty_like(u)
    y[0] = u[0]
    for k in range(1, len(u)):
        y[k] = a * y[k - 1] + half_b * (u[k] + u[k - 1])
    return y
