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
    lib.slung_scan_messages.restype = i64
    lib.slung_scan_messages.argtypes = [ctypes.c_char_p, _int64_p, _int64_p, i64, i64,
                                        _double_p]
    lib.slung_find_strings.restype = i64
    lib.slung_find_strings.argtypes = [ctypes.c_char_p, _int64_p, _int64_p, i64,
                                       ctypes.c_char_p, i64, _int64_p, _int64_p]
    u8 = ctypes.POINTER(ctypes.c_uint8)
    lib.slung_render.restype = i64
    lib.slung_render.argtypes = [_double_p, i64, _int64_p, _int64_p, _int64_p, _int64_p, u8,
                                 _int64_p, u8, _int64_p, _int64_p, _int64_p, _int64_p,
                                 _int64_p, i64, u8, _int64_p, _int64_p, u8, _double_p, i64, i64,
                                 i64, i64, u8, u8, _int64_p]
    return lib


_LIB = _load()
COMPILED = _LIB is not None


def _d(a: np.ndarray):
    assert a.dtype == np.float64 and a.flags.c_contiguous
    return a.ctypes.data_as(_double_p)


def _i(a: np.ndarray):
    assert a.dtype == np.int64 and a.flags.c_contiguous
    return a.ctypes.data_as(_int64_p)


def _u8(a: np.ndarray):
    assert a.dtype == np.uint8 and a.flags.c_contiguous
    return a.ctypes.data_as(ctypes.POINTER(ctypes.c_uint8))


def scan_messages(data: bytes, starts: np.ndarray, ends: np.ndarray, per_message: int,
                  out: np.ndarray) -> int:
    """The numbers of messages data[starts[k]:ends[k]] into out (n, per_message); -1 when each
    had exactly per_message numbers, else the first message that did not."""
    return _LIB.slung_scan_messages(data, _i(starts), _i(ends), starts.shape[0], per_message,
                                    _d(out))


def find_strings(data: bytes, starts: np.ndarray, ends: np.ndarray, key: str
                 ) -> tuple[np.ndarray, np.ndarray] | None:
    """Where the JSON string value of `key` lies in each message (quotes included), or None if
    a message has none."""
    n = starts.shape[0]
    value_start, value_end = np.empty(n, np.int64), np.empty(n, np.int64)
    raw = key.encode()
    bad = _LIB.slung_find_strings(data, _i(starts), _i(ends), n, raw, len(raw), _i(value_start),
                                  _i(value_end))
    return (value_start, value_end) if bad < 0 else None


def render(values, ts_sec, ts_nsec, log_ns, phase, str_blob, str_off, const_blob, piece_off,
           piece_len, piece_slot, chan_piece, chan_id, ev_blob, ev_off, ev_before, stamp, p10,
           i0, i1, e0, e1, scratch, out, msg_off) -> int:
    """_jsonfmt.render, compiled (the caller checks COMPILED first)."""
    values = np.ascontiguousarray(values, dtype=np.float64)
    return _LIB.slung_render(
        _d(values), values.shape[1], _i(ts_sec), _i(ts_nsec), _i(log_ns), _i(phase),
        _u8(str_blob), _i(str_off), _u8(const_blob), _i(piece_off), _i(piece_len),
        _i(piece_slot), _i(chan_piece), _i(chan_id), chan_id.shape[0], _u8(ev_blob),
        _i(ev_off), _i(ev_before), _u8(stamp), _d(p10), i0, i1, e0, e1, _u8(scratch),
        _u8(out), _i(msg_off))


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
