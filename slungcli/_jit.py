"""Compile the physics kernels with numba when it is there; run them as plain Python otherwise.

The same source runs both ways and gives the same numbers (no fastmath, no parallel reductions),
so `NUMBA_DISABLE_JIT=1` or a machine without numba is slower, never different.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, TypeVar

F = TypeVar("F", bound=Callable[..., Any])

try:
    import numba

    def jit(function: F) -> F:
        return numba.njit(cache=True, fastmath=False, error_model="numpy")(function)

    COMPILED = not numba.config.DISABLE_JIT
except ImportError:  # pragma: no cover - numba is a dependency; this keeps slung usable without

    def jit(function: F) -> F:
        return function

    COMPILED = False
