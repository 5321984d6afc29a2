"""The compiled extension (sim/_ckernel.c) through ctypes.

`rk4_run` has the signature of `sim.rk4.rk4_run`; which implementation runs is decided once:
the C library when it was built at install time, unless SLUNG_PURE_PYTHON=1. Both give the same
numbers (tests/test_simulate.py); the C one is ~1000x faster.
"""

from __future__ import annotations

import ctypes
import importlib.util
import math
import os
from typing import Any

import numpy as np

_double_p = ctypes.POINTER(ctypes.c_double)
_int64_p = ctypes.POINTER(ctypes.c_int64)


def _load() -> tuple[ctypes.CDLL | None, str]:
    """The compiled library, or None and why not. Any failure to load it (a missing or broken
    file, a symbol the build did not export, as a Windows build without the exports would be)
    falls back to the Python reference: slung must run, only slower."""
    if os.environ.get("SLUNG_PURE_PYTHON") == "1":
        return None, "SLUNG_PURE_PYTHON=1"
    try:
        spec = importlib.util.find_spec("slungcli._ckernel")
        if spec is None or spec.origin is None:
            return None, "the compiled kernel was not built at install (no C compiler?)"
        return _declare(ctypes.CDLL(spec.origin)), ""
    except Exception as exc:  # any failure means: use the Python reference
        first_line = (str(exc).splitlines() or [""])[0]
        return None, f"the compiled kernel failed to load: {type(exc).__name__}: {first_line}"


def _declare(lib: ctypes.CDLL) -> ctypes.CDLL:
    """Look up and declare every function used (a missing one raises AttributeError here)."""
    i64, dbl = ctypes.c_int64, ctypes.c_double
    lib.slung_rk4_run.restype = None
    lib.slung_rk4_run.argtypes = [_double_p, _double_p, dbl, i64, i64, i64, i64, i64, _double_p,
                                  i64, _double_p, _int64_p, _double_p, _double_p, _double_p,
                                  _int64_p, _double_p, _double_p, _double_p, i64]
    lib.slung_flight_run.restype = None
    lib.slung_flight_run.argtypes = [
        _double_p, _double_p, dbl, i64, i64, i64, i64, i64, _double_p, i64, _double_p, _int64_p,
        _double_p, _double_p, _double_p, _int64_p, _double_p, _double_p, _double_p, i64,
        _double_p, _double_p, _double_p, i64, _double_p, i64, _double_p, i64, i64, _double_p,
        _double_p, i64, _double_p]
    lib.slung_flight_derivative.restype = None
    lib.slung_flight_derivative.argtypes = [_double_p, _double_p, _double_p, _double_p, i64,
                                            _double_p, _double_p, _double_p]
    lib.slung_acos_deg.restype = None
    lib.slung_acos_deg.argtypes = [_double_p, i64, _double_p]
    lib.slung_control.restype = None
    lib.slung_control.argtypes = [_double_p, _double_p, _double_p, _double_p]
    lib.slung_plant_derivative.restype = None
    lib.slung_plant_derivative.argtypes = [_double_p, dbl, dbl, dbl, dbl, _double_p, _double_p]
    return lib


_LIB, _WHY_NOT = _load()
COMPILED = _LIB is not None


def kernel_description() -> str:
    """Which kernel runs, for `slung --version`: "compiled C" or "pure Python: <reason>"."""
    return "compiled C" if COMPILED else f"pure Python: {_WHY_NOT}"


def _check_array(a: Any, dtype: type, what: str) -> None:
    if not isinstance(a, np.ndarray) or a.dtype != dtype or not a.flags.c_contiguous:
        raise ValueError(f"kernel: {what} must be a C-contiguous {np.dtype(dtype).name} array, "
                         f"got {getattr(a, 'dtype', type(a).__name__)}")


def _d(a: np.ndarray, what: str = "array"):
    _check_array(a, np.float64, what)
    return a.ctypes.data_as(_double_p)


def _i(a: np.ndarray, what: str = "array"):
    _check_array(a, np.int64, what)
    return a.ctypes.data_as(_int64_p)


MAX_EXACT_INT = 2**53
# the vector sizes of model.py (N_STATE, N_PARAMS) and control.py (N_CONTROL)
_N_STATE, _N_CONTROL, _N_PARAMS, _N_REF, _N_EXTREMES, _N_CARRY = 19, 10, 19, 9, 9, 8
_N_FLIGHT_STATE = 32  # sim/flight.py N_FLIGHT_STATE


def _int(name: str, value: Any, low: int = 0, high: int = MAX_EXACT_INT) -> int:
    """value as an int in [low, high], else ValueError naming it."""
    if isinstance(value, bool) or not isinstance(value, int | np.integer):
        raise ValueError(f"kernel: {name} must be an integer, got {value!r}")
    number = int(value)
    if not low <= number <= high:
        raise ValueError(f"kernel: {name} = {number} is outside {low} .. {high}")
    return number


def _shape(name: str, a: Any, dtype: type, shape: tuple[int | None, ...]) -> np.ndarray:
    """a as a C-contiguous array of that dtype and shape (None: any size there)."""
    _check_array(a, dtype, name)
    if a.ndim != len(shape) or any(want is not None and got != want
                                   for got, want in zip(a.shape, shape, strict=True)):
        wanted = ", ".join("n" if n is None else str(n) for n in shape)
        raise ValueError(f"kernel: {name} must have shape ({wanted}), got {a.shape}")
    return a


def rk4_run(x, p, dt, step_start, step_end, n_steps, log_every, mode, ref_table, tolerances,
            carry, log_x, log_u, log_ref, log_phase, log_tension, log_extremes, events,
            flight=None) -> None:
    """rk4.rk4_run, compiled; falls back to the Python source. Every integer and shape is
    checked first (ValueError), so that the C loop can index without bounds checks."""
    _check_rk4_run(x, p, dt, step_start, step_end, n_steps, log_every, mode, ref_table,
                   tolerances, carry, log_x, log_u, log_ref, log_phase, log_tension, log_extremes,
                   events, flight)
    if _LIB is None:
        from slungcli.sim.rk4 import rk4_run as python_rk4_run

        python_rk4_run(x, p, dt, step_start, step_end, n_steps, log_every, mode, ref_table,
                       tolerances, carry, log_x, log_u, log_ref, log_phase, log_tension,
                       log_extremes, events, flight=flight)
        return
    if flight is not None:
        f = flight
        _LIB.slung_flight_run(
            _d(x), _d(p), dt, step_start, step_end, n_steps, log_every, mode, _d(ref_table),
            ref_table.shape[0], _d(tolerances), _i(carry), _d(log_x), _d(log_u), _d(log_ref),
            _i(log_phase), _d(log_tension), _d(log_extremes), _d(events), events.shape[0],
            _d(f.fp), _d(f.pc), _d(f.wind), f.wind.shape[0], _d(f.turbulence),
            f.turbulence.shape[0], _d(f.sensor_noise), f.sensor_noise.shape[0], f.noise_row0,
            _d(f.work),
            _d(f.ring), f.ring.shape[0], _d(f.log_flight))
        return
    _LIB.slung_rk4_run(_d(x), _d(p), dt, step_start, step_end, n_steps, log_every, mode,
                       _d(ref_table), ref_table.shape[0], _d(tolerances), _i(carry), _d(log_x),
                       _d(log_u), _d(log_ref), _i(log_phase), _d(log_tension),
                       _d(log_extremes), _d(events), events.shape[0])


def _check_rk4_run(x, p, dt, step_start, step_end, n_steps, log_every, mode, ref_table,
                   tolerances, carry, log_x, log_u, log_ref, log_phase, log_tension,
                   log_extremes, events, flight=None) -> None:
    _shape("x", x, np.float64, (_N_STATE if flight is None else _N_FLIGHT_STATE,))
    _shape("p", p, np.float64, (_N_PARAMS,))
    if not (isinstance(dt, float | int | np.floating) and math.isfinite(dt) and dt > 0):
        raise ValueError(f"kernel: dt must be a finite number > 0, got {dt!r}")
    n_steps = _int("n_steps", n_steps, 0, MAX_EXACT_INT - 1)
    step_end = _int("step_end", step_end, 0, MAX_EXACT_INT)
    step_start = _int("step_start", step_start, 0, min(step_end, n_steps + 1))
    log_every = _int("log_every", log_every, 1)
    mode = _int("mode", mode, 0, 1)
    n_ref = _shape("ref_table", ref_table, np.float64, (None, _N_REF)).shape[0]
    last = min(step_end, n_steps + 1)
    if n_ref < 1 or (mode == 0 and n_ref > 1 and n_ref < last):
        raise ValueError(f"kernel: ref_table has {n_ref} rows; mode {mode} up to step "
                         f"{last - 1} needs {'1' if mode else f'1 or {last}'}")
    _shape("tolerances", tolerances, np.float64, (3,))
    _shape("carry", carry, np.int64, (_N_CARRY,))
    n_log = _shape("log_x", log_x, np.float64, (None, _N_STATE)).shape[0]
    _shape("log_u", log_u, np.float64, (n_log, _N_CONTROL))
    _shape("log_ref", log_ref, np.float64, (n_log, _N_REF))
    _shape("log_phase", log_phase, np.int64, (n_log,))
    _shape("log_tension", log_tension, np.float64, (n_log,))
    _shape("log_extremes", log_extremes, np.float64, (n_log, _N_EXTREMES))
    max_events = _shape("events", events, np.float64, (None, 3)).shape[0]
    # carry: waypoint, slack, inverted, logged, events, status, step, above (rk4.C_*)
    logged = _int("carry[logged]", carry[3], 0, n_log)
    _int("carry[waypoint]", carry[0], 0, n_ref)
    _int("carry[events]", carry[4], 0, max_events)
    # the rows written: each sample of steps step_start..last-1, and the row of the sample to
    # come when the call ends between samples (its running extremes are kept there)
    to_log = (last - 1) // log_every - (step_start - 1) // log_every if last > step_start else 0
    pending = (1 if last > step_start and (last - 1) % log_every != 0
               and (logged + to_log) * log_every <= n_steps else 0)
    if logged + to_log + pending > n_log:
        raise ValueError(f"kernel: {to_log + pending} rows from row {logged} overrun the "
                         f"{n_log} rows of the log arrays")
    if flight is not None:
        _check_flight(flight, step_start, last, n_log)


def _whole(name: str, value: float, low: int = 0, high: int = MAX_EXACT_INT) -> int:
    """A float slot that holds a whole number (the C loop casts it), in [low, high]."""
    if not (math.isfinite(value) and value == math.floor(value)):
        raise ValueError(f"kernel: {name} must be a whole number, got {value!r}")
    return _int(name, int(value), low, high)


def _check_flight(f, step_start: int, last: int, n_log: int) -> None:
    """The flight inputs' shapes and the integers the C loop indexes with (sim/flight.py)."""
    from slungcli.sim.flight import (
        FP_CONTROL_EVERY,
        FP_DELAY_STEPS,
        FP_SENSORS,
        FP_TURBULENCE,
        N_FLIGHT_LOG,
        N_FP,
        N_MEASURED,
        N_SENSOR_NOISE,
        N_WORK,
        W_COUNTDOWN,
        W_RING,
        W_UPDATES,
    )

    fp = _shape("fp", f.fp, np.float64, (N_FP,))
    _shape("pc", f.pc, np.float64, (_N_PARAMS,))
    work = _shape("work", f.work, np.float64, (N_WORK,))
    every = _whole("fp[control_every]", fp[FP_CONTROL_EVERY], 1)
    delay = _whole("fp[delay_steps]", fp[FP_DELAY_STEPS], 0, MAX_EXACT_INT - 1)
    n_wind = _shape("wind", f.wind, np.float64, (None, 3)).shape[0]
    if n_wind != 1 and n_wind < last:
        raise ValueError(f"kernel: wind has {n_wind} rows; up to step {last - 1} needs 1 or "
                         f"{last}")
    countdown = _whole("work[countdown]", work[W_COUNTDOWN], 0, every - 1)
    updates = _whole("work[updates]", work[W_UPDATES], 0, MAX_EXACT_INT)
    row0 = _int("noise_row0", f.noise_row0, 0, updates)
    n_steps_here = max(last - step_start, 0)
    # the noise rows the call reads: from updates - row0 to that plus the updates to come
    needed = updates - row0 + (0 if countdown >= n_steps_here
                               else 1 + (n_steps_here - 1 - countdown) // every)
    n_turb = _shape("turbulence", f.turbulence, np.float64, (None, 3)).shape[0]
    if fp[FP_TURBULENCE] != 0.0 and n_turb < needed:
        raise ValueError(f"kernel: turbulence has {n_turb} rows, {needed} updates to come")
    n_noise = _shape("sensor_noise", f.sensor_noise, np.float64,
                     (None, N_SENSOR_NOISE)).shape[0]
    if fp[FP_SENSORS] != 0.0 and n_noise < needed:
        raise ValueError(f"kernel: sensor_noise has {n_noise} rows, {needed} updates to come")
    n_ring = _shape("ring", f.ring, np.float64, (None, N_MEASURED)).shape[0]
    if n_ring != delay + 1:
        raise ValueError(f"kernel: ring has {n_ring} rows, the delay needs {delay + 1}")
    _whole("work[ring]", work[W_RING], 0, n_ring - 1)
    _shape("log_flight", f.log_flight, np.float64, (n_log, N_FLIGHT_LOG))


def acos_deg(c: np.ndarray) -> np.ndarray:
    """model.acos_deg, compiled; falls back to the Python source."""
    if _LIB is None:
        from slungcli.sim.model import acos_deg as python_acos_deg

        return python_acos_deg(c)
    c = np.ascontiguousarray(c, dtype=np.float64).reshape(-1)
    out = np.empty(c.shape[0])
    _LIB.slung_acos_deg(_d(c), c.shape[0], _d(out))
    return out


def control(x: np.ndarray, ref: np.ndarray, p: np.ndarray, u: np.ndarray) -> None:
    """control.control, compiled."""
    _shape("x", x, np.float64, (_N_STATE,))
    _shape("ref", ref, np.float64, (_N_REF,))
    _shape("p", p, np.float64, (_N_PARAMS,))
    _shape("u", u, np.float64, (_N_CONTROL,))
    if _LIB is None:
        from slungcli.sim.control import control as python_control

        python_control(x, ref, p, u)
        return
    _LIB.slung_control(_d(x), _d(ref), _d(p), _d(u))


def plant_derivative(x: np.ndarray, thrust_n: float, tau_x: float, tau_y: float, tau_z: float,
                     p: np.ndarray, dx: np.ndarray) -> None:
    """model.plant_derivative, compiled."""
    _shape("x", x, np.float64, (_N_STATE,))
    _shape("p", p, np.float64, (_N_PARAMS,))
    _shape("dx", dx, np.float64, (_N_STATE,))
    if _LIB is None:
        from slungcli.sim.model import plant_derivative as python_plant

        python_plant(x, thrust_n, tau_x, tau_y, tau_z, p, dx)
        return
    _LIB.slung_plant_derivative(_d(x), thrust_n, tau_x, tau_y, tau_z, _d(p), _d(dx))
