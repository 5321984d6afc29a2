"""The compiled closed-loop kernel (slungcli/_ckernel.c) through ctypes, or the Python fallback.

`rk4_run` has the signature of `simulate.rk4_run`; which implementation runs is decided once:
the C library when it was built at install time, unless SLUNG_PURE_PYTHON=1. Both give the same
numbers (tests/test_kernel.py); the C one is ~1000x faster.
"""

from __future__ import annotations

import ctypes
import importlib.util
import os

import numpy as np

_double_p = ctypes.POINTER(ctypes.c_double)
_int64_p = ctypes.POINTER(ctypes.c_int64)


def _load() -> ctypes.CDLL | None:
    if os.environ.get("SLUNG_PURE_PYTHON") == "1":
        return None
    spec = importlib.util.find_spec("slungcli._ckernel")
    if spec is None or spec.origin is None:
        return None
    try:
        lib = ctypes.CDLL(spec.origin)
    except OSError:
        return None
    i64, dbl = ctypes.c_int64, ctypes.c_double
    lib.slung_rk4_run.restype = None
    lib.slung_rk4_run.argtypes = [_double_p, _double_p, dbl, i64, i64, i64, i64, i64, _double_p,
                                  i64, _double_p, _int64_p, _double_p, _double_p, _double_p,
                                  _int64_p, _double_p, _double_p, i64]
    lib.slung_control.restype = None
    lib.slung_control.argtypes = [_double_p, _double_p, _double_p, _double_p]
    lib.slung_plant_derivative.restype = None
    lib.slung_plant_derivative.argtypes = [_double_p, dbl, dbl, dbl, dbl, _double_p, _double_p]
    return lib


_LIB = _load()
COMPILED = _LIB is not None


def _d(a: np.ndarray):
    assert a.dtype == np.float64 and a.flags.c_contiguous
    return a.ctypes.data_as(_double_p)


def _i(a: np.ndarray):
    assert a.dtype == np.int64 and a.flags.c_contiguous
    return a.ctypes.data_as(_int64_p)


def rk4_run(x, p, dt, step_start, step_end, n_steps, log_every, mode, ref_table, tolerances,
            carry, log_x, log_u, log_ref, log_phase, log_tension, events) -> None:
    """simulate.rk4_run, compiled; falls back to the Python source."""
    if _LIB is None:
        from slungcli.simulate import rk4_run as python_rk4_run

        python_rk4_run(x, p, dt, step_start, step_end, n_steps, log_every, mode, ref_table,
                       tolerances, carry, log_x, log_u, log_ref, log_phase, log_tension, events)
        return
    _LIB.slung_rk4_run(_d(x), _d(p), dt, step_start, step_end, n_steps, log_every, mode,
                       _d(ref_table), ref_table.shape[0], _d(tolerances), _i(carry), _d(log_x),
                       _d(log_u), _d(log_ref), _i(log_phase), _d(log_tension), _d(events),
                       events.shape[0])


def control(x: np.ndarray, ref: np.ndarray, p: np.ndarray, u: np.ndarray) -> None:
    """control.control, compiled."""
    if _LIB is None:
        from slungcli.control import control as python_control

        python_control(x, ref, p, u)
        return
    _LIB.slung_control(_d(x), _d(ref), _d(p), _d(u))


def plant_derivative(x: np.ndarray, thrust_n: float, tau_x: float, tau_y: float, tau_z: float,
                     p: np.ndarray, dx: np.ndarray) -> None:
    """model.plant_derivative, compiled."""
    if _LIB is None:
        from slungcli.model import plant_derivative as python_plant

        python_plant(x, thrust_n, tau_x, tau_y, tau_z, p, dx)
        return
    _LIB.slung_plant_derivative(_d(x), thrust_n, tau_x, tau_y, tau_z, _d(p), _d(dx))
