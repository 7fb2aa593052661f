"""One exception hierarchy for the whole package.

Every message says what was expected and what was received ("expected X, got Y").
"""

from __future__ import annotations

from collections.abc import Collection, Mapping
import math
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray


class DobhsmicError(Exception):
    """Base class of every error raised by dobhsmic."""


class ConfigError(DobhsmicError, ValueError):
    """An invalid configuration value, parameter or file."""


class InputError(DobhsmicError, ValueError):
    """Invalid runtime input: wrong size, NaN or Inf, out-of-order data."""


class ModelError(DobhsmicError):
    """A robot model could not be built or is inconsistent."""


class IKError(DobhsmicError):
    """Inverse kinematics failed in a way the caller asked to be raised."""


def as_vector(name: str, value: ArrayLike, size: int, *,
              error: type[DobhsmicError] = ConfigError,
              finite: bool = True) -> NDArray[np.float64]:
    """Return ``value`` as a float vector of ``size`` elements or raise.

    Args:
        name: Name used in the error message.
        value: Anything numpy can turn into a 1-D float array (a scalar is broadcast).
        size: Expected number of elements.
        error: Exception class to raise.
        finite: Reject NaN and Inf when true.

    Returns:
        A new contiguous float64 array of shape ``(size,)``.

    Raises:
        DobhsmicError: Of class ``error`` when the value has the wrong size or is not finite.
    """
    try:
        arr = np.array(value, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise error(f'{name}: expected {size} numbers, got {value!r}') from exc
    if arr.ndim == 0:
        arr = np.full(size, float(arr))
    if arr.shape != (size,):
        raise error(f'{name}: expected {size} numbers, got shape {arr.shape}')
    if finite and not np.all(np.isfinite(arr)):
        raise error(f'{name}: expected finite numbers, got {arr.tolist()}')
    return np.ascontiguousarray(arr)


def check_vector(name: str, value: ArrayLike, size: int) -> NDArray[np.float64]:
    """Return a runtime input as a finite float64 vector of ``size`` or raise InputError.

    Fast for the common case (an ndarray of the right shape): no copy, one dot product.

    Args:
        name: Name used in the error message.
        value: The input.
        size: Expected number of elements.

    Returns:
        A float64 array of shape ``(size,)`` (the input itself when it already is one).

    Raises:
        InputError: On a wrong shape or NaN/Inf entries.
    """
    if type(value) is not np.ndarray or value.dtype != np.float64:
        try:
            value = np.asarray(value, dtype=np.float64)
        except (TypeError, ValueError) as exc:
            raise InputError(f'{name}: expected {size} numbers, got {describe(value)}') from exc
    if value.shape != (size,):
        raise InputError(f'{name}: expected shape ({size},), got {value.shape}')
    if not math.isfinite(value.dot(value)) and not np.all(np.isfinite(value)):
        raise InputError(f'{name}: expected finite numbers, got {value.tolist()}')
    return value


def as_matrix(name: str, value: ArrayLike, shape: tuple[int, int], *,
              error: type[DobhsmicError] = ConfigError) -> NDArray[np.float64]:
    """Return ``value`` as a finite float matrix of ``shape`` or raise.

    A 1-D value of length ``shape[0]`` is taken as the diagonal of a square matrix.

    Args:
        name: Name used in the error message.
        value: Matrix, or diagonal as a vector.
        shape: Expected shape.
        error: Exception class to raise.

    Returns:
        A float64 array of ``shape``.

    Raises:
        DobhsmicError: Of class ``error`` on a wrong shape or non-finite entries.
    """
    arr = np.array(value, dtype=np.float64)
    if arr.ndim == 1 and shape[0] == shape[1] and arr.shape == (shape[0],):
        arr = np.diag(arr)
    if arr.shape != shape:
        raise error(f'{name}: expected shape {shape}, got {arr.shape}')
    if not np.all(np.isfinite(arr)):
        raise error(f'{name}: expected finite numbers, got {arr.tolist()}')
    return arr


def as_float(name: str, value: Any, *, positive: bool = False,
             non_negative: bool = False) -> float:
    """Return ``value`` as a finite float or raise :class:`ConfigError`.

    Args:
        name: Name used in the error message.
        value: Anything ``float()`` accepts.
        positive: Also require ``> 0``.
        non_negative: Also require ``>= 0``.

    Returns:
        The float.

    Raises:
        ConfigError: When the value is not a number, not finite or out of range.
    """
    try:
        out = float(value)
    except (TypeError, ValueError) as exc:
        raise ConfigError(f'{name}: expected a number, got {describe(value)}') from exc
    require(math.isfinite(out), ConfigError, f'{name}: expected a finite number, got {out!r}')
    if positive:
        require(out > 0.0, ConfigError, f'{name}: expected a number > 0, got {out!r}')
    if non_negative:
        require(out >= 0.0, ConfigError, f'{name}: expected a number >= 0, got {out!r}')
    return out


def require(condition: bool, error: type[DobhsmicError], message: str) -> None:
    """Raise ``error(message)`` unless ``condition`` holds (never use ``assert`` for input).

    Args:
        condition: The check that must hold.
        error: Exception class to raise.
        message: An "expected X, got Y" message.

    Raises:
        DobhsmicError: Of class ``error`` when ``condition`` is false.
    """
    if not condition:
        raise error(message)


def check_keys(section: str, mapping: Mapping[str, Any], allowed: Collection[str]) -> None:
    """Raise :class:`ConfigError` when ``mapping`` has keys outside ``allowed``.

    Args:
        section: Where the mapping sits (the message's prefix), e.g. ``'tool_mount'``.
        mapping: The mapping read from a file or parameters.
        allowed: The keys it may have.

    Raises:
        ConfigError: "expected keys among [...], got unknown [...]".
    """
    unknown = sorted(set(mapping) - set(allowed))
    require(not unknown, ConfigError,
            f'{section}: expected keys among {sorted(allowed)}, got unknown {unknown}')


def describe(value: Any) -> str:
    """Short representation of a value for error messages."""
    text = repr(value)
    return text if len(text) <= 80 else text[:77] + '...'
