"""Compiled kernels: numba's ``njit`` when it is installed, plain Python otherwise.

The per-cycle arithmetic of the 1 kHz loop (the simulator step, the observer and controller
kernels) is written once, as small functions over float64 arrays, and compiled by numba
with an explicit signature when the module is imported (``cache=True``: compiled once per
machine into ``__pycache__``, loaded in a fraction of a second afterwards), so no cycle ever
waits for a compilation. Without numba (or with ``DOBHSMIC_JIT=0``) the same functions run as plain
Python: identical results, several times slower (a warning says so once per process).

Compilation keeps IEEE semantics (no ``fastmath``, no contraction into fused multiply-adds),
so a compiled kernel returns the same bits as the Python expressions it mirrors; the
regression tests compare them bitwise or to 1e-12.

Kernels called once per cycle take one ``int64`` array of buffer addresses instead of many
arrays: numba's dispatcher checks every argument's type on each call (about 0.13 us per
array), and a cycle that touches a dozen buffers would spend more on that than on its
arithmetic. :func:`f64_at` and :func:`i64_at` turn an address back into an array inside a
kernel. The caller keeps every addressed array alive and never reallocates it (writes in
place only); MuJoCo's ``MjData``/``MjModel`` buffers never move for the object's lifetime.
"""

from __future__ import annotations

from collections.abc import Callable
import ctypes
import logging
import os
from typing import Any, TypeVar

import numpy as np
from numpy.typing import NDArray

F = TypeVar('F', bound=Callable[..., Any])

_LOG = logging.getLogger('dobhsmic.jit')
JIT_ENV = 'DOBHSMIC_JIT'
"""Environment variable: ``0`` runs the kernels as plain Python (debugging, profiling)."""


def _numba() -> Any:
    if os.environ.get(JIT_ENV, '1').strip().lower() in ('0', 'false', 'no', 'off'):
        return None
    try:
        import numba
    except ImportError:
        return None
    if numba.config.DISABLE_JIT:  # type: ignore[attr-defined]
        return None
    return numba


_NUMBA = _numba()
JIT_ENABLED: bool = _NUMBA is not None
"""The kernels are compiled (numba installed and not disabled)."""
_warned = False


def njit(signature: str) -> Callable[[F], F]:
    """Compile with ``numba.njit(signature, cache=True, nogil=True)``, or leave as Python.

    The explicit signature compiles the kernel when its module is imported (from the cache
    after the first time), never during a control cycle; an argument of another type is
    refused (``TypeError``) instead of compiled on the fly. Layouts: ``float64[::1]`` is a
    C-contiguous vector, ``float64[:, :]`` any 2-D layout.

    Args:
        signature: numba signature, e.g. ``'int64(float64[::1], float64[:])'``.

    Returns:
        A decorator: the compiled dispatcher, or the function itself without numba.
    """
    def decorate(fn: F) -> F:
        if _NUMBA is None:
            return fn
        return _NUMBA.njit(signature, cache=True, nogil=True)(fn)
    return decorate


def warn_if_interpreted(what: str) -> None:
    """Log once per process that ``what`` runs as plain Python (numba missing or disabled).

    Args:
        what: The component, for the message.
    """
    global _warned
    if JIT_ENABLED or _warned:
        return
    _warned = True
    reason = (f'{JIT_ENV}=0' if os.environ.get(JIT_ENV, '1').strip() == '0'
              else 'numba is not installed')
    _LOG.warning('%s: compiled kernels off (%s); running the same arithmetic as plain '
                 'Python, several times slower', what, reason)


def address(array: NDArray[Any]) -> int:
    """Address of the first element of a C-contiguous array (for :func:`f64_at`).

    Args:
        array: A C-contiguous float64 or int64 array the caller keeps alive.

    Returns:
        The address, an int.

    Raises:
        ValueError: When the array is not C-contiguous (an address would not describe it).
    """
    if not array.flags.c_contiguous:
        raise ValueError(f'address: expected a C-contiguous array, got strides {array.strides}')
    return int(array.ctypes.data)


def _interpreted_at(ctype: Any, dtype: Any) -> Callable[[int, Any], NDArray[Any]]:
    def at(addr: int, shape: Any) -> NDArray[Any]:
        count = int(np.prod(shape))
        buf = (ctype * count).from_address(int(addr))
        return np.frombuffer(buf, dtype=dtype).reshape(shape)
    return at


if _NUMBA is not None:
    from numba import carray, types
    from numba.extending import intrinsic

    def _pointer_intrinsic(element: Any) -> Any:
        @intrinsic
        def as_pointer(typingctx: Any, addr: Any) -> Any:
            sig = types.CPointer(element)(types.int64)

            def codegen(context: Any, builder: Any, signature: Any, args: Any) -> Any:
                return builder.inttoptr(args[0],
                                        context.get_value_type(types.CPointer(element)))
            return sig, codegen
        return as_pointer

    _f64_ptr = _pointer_intrinsic(types.float64)
    _i64_ptr = _pointer_intrinsic(types.int64)

    @_NUMBA.njit(cache=True, inline='always')
    def f64_at(addr: int, shape: Any) -> NDArray[np.float64]:
        """The float64 array of ``shape`` at ``addr`` (inside a compiled kernel)."""
        return carray(_f64_ptr(addr), shape)

    @_NUMBA.njit(cache=True, inline='always')
    def i64_at(addr: int, shape: Any) -> NDArray[np.int64]:
        """The int64 array of ``shape`` at ``addr`` (inside a compiled kernel)."""
        return carray(_i64_ptr(addr), shape)
else:
    f64_at = _interpreted_at(ctypes.c_double, np.float64)
    i64_at = _interpreted_at(ctypes.c_int64, np.int64)
