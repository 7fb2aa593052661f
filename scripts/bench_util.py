"""Shared timing helper of the benchmark scripts (imported from ``scripts/``)."""

from __future__ import annotations

from collections.abc import Callable
import gc
import time

import numpy as np
from numpy.typing import NDArray
import pinocchio as pin


def timed(fn: Callable[[int], object], samples: int, warmup: int = 200) -> NDArray[np.float64]:
    """Per-call wall times (us) of ``fn(i)``, i = 0..samples-1, after ``warmup`` calls.

    The garbage collector is off while timing.

    Args:
        fn: The call to time; gets the sample index.
        samples: Number of timed calls.
        warmup: Number of untimed calls first (``fn(0) .. fn(warmup - 1)``).

    Returns:
        The wall times (samples,), microseconds.
    """
    for i in range(warmup):
        fn(i)
    out = np.empty(samples)
    clock = time.perf_counter_ns
    gc.disable()
    try:
        for i in range(samples):
            t0 = clock()
            fn(i)
            out[i] = (clock() - t0) * 1e-3
    finally:
        gc.enable()
    return out


def raw_cartesian_terms(model: pin.Model, data: pin.Data, frame_id: int,
                        q: NDArray[np.float64], dq: NDArray[np.float64]) -> object:
    """The bare Pinocchio calls the eq. 6 terms need (the "raw" column of the benchmarks).

    Args:
        model: Pinocchio model.
        data: Its data.
        frame_id: The tool frame.
        q: Joint positions, rad.
        dq: Joint velocities, rad/s.

    Returns:
        The gravity vector (the last call's result).
    """
    pin.crba(model, data, q)
    pin.computeCoriolisMatrix(model, data, q, dq)
    pin.getFrameJacobian(model, data, frame_id, pin.LOCAL)
    pin.getFrameJacobianTimeVariation(model, data, frame_id, pin.LOCAL)
    pin.updateFramePlacement(model, data, frame_id)
    return pin.computeGeneralizedGravity(model, data, q)
