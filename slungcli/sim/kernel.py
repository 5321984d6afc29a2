"""The compiled extension (sim/_ckernel.c, log/_cjson.c, log/_ccrc.c) through ctypes.

`rk4_run` has the signature of `rk4.rk4_run`; which implementation runs is decided once:
the C library when it was built at install time, unless SLUNG_PURE_PYTHON=1. Both give the same
numbers (tests/test_simulate.py); the C one is ~1000x faster. The log's renderer, number
scanner, chunk cutter and CRC-32 are here too; the log writer falls back to Python (json,
numpy, zlib) when COMPILED is False.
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
    # message bytes are passed by address (bytes, bytearray or uint8 array: see _addr)
    ptr = ctypes.c_void_p
    lib.slung_scan_messages.restype = i64
    lib.slung_scan_messages.argtypes = [ptr, _int64_p, _int64_p, i64, i64, _double_p,
                                        _int64_p]
    lib.slung_match_strings.restype = i64
    lib.slung_match_strings.argtypes = [ptr, _int64_p, _int64_p, i64, ctypes.c_char_p, i64,
                                        ctypes.c_char_p, _int64_p, i64, _int64_p, _int64_p,
                                        _int64_p]
    lib.slung_same_layout.restype = ctypes.c_int
    lib.slung_same_layout.argtypes = [ptr, i64, i64, ptr, i64, i64]
    lib.slung_count_numbers.restype = i64
    lib.slung_count_numbers.argtypes = [ptr, i64, i64]
    lib.slung_crc32_available.restype = ctypes.c_int
    lib.slung_crc32_available.argtypes = []
    lib.slung_crc32.restype = ctypes.c_uint32
    lib.slung_crc32.argtypes = [ptr, ctypes.c_size_t, ctypes.c_uint32]
    lib.slung_take_chunk.restype = None
    lib.slung_take_chunk.argtypes = [ptr, i64, ctypes.c_char_p, _int64_p, i64, _int64_p,
                                     _int64_p, _double_p, i64, ptr, i64]
    u8 = ctypes.POINTER(ctypes.c_uint8)
    lib.slung_render.restype = i64
    lib.slung_render.argtypes = [_double_p, i64, _int64_p, _int64_p, _int64_p, _int64_p, u8,
                                 _int64_p, u8, _int64_p, _int64_p, _int64_p, _int64_p,
                                 _int64_p, i64, u8, _int64_p, _int64_p, u8, _double_p, i64, i64,
                                 i64, i64, u8, u8, _int64_p]
    return lib


_LIB, _WHY_NOT = _load()
COMPILED = _LIB is not None
# the compiled CRC-32 folds with carry-less multiplication (x86-64 with PCLMULQDQ) ~3x faster
# than zlib's; elsewhere zlib.crc32 is the one to use
FAST_CRC32 = COMPILED and bool(_LIB.slung_crc32_available())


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


def _u8(a: np.ndarray, what: str = "array"):
    _check_array(a, np.uint8, what)
    return a.ctypes.data_as(ctypes.POINTER(ctypes.c_uint8))


# Every integer handed to C is checked here, the last guard before a C loop indexes with it
# (the mission loader validates the ranges users give). Steps and counts also pass through
# doubles (event rows, t = i dt), exact only below 2**53.
MAX_EXACT_INT = 2**53
# the vector sizes of model.py (N_STATE, N_PARAMS) and control.py (N_CONTROL)
_N_STATE, _N_CONTROL, _N_PARAMS, _N_REF, _N_EXTREMES, _N_CARRY = 19, 10, 19, 9, 9, 8
_N_FLIGHT_STATE = 29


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


def _span(name: str, start: Any, end: Any, size: int) -> tuple[int, int]:
    """0 <= start <= end <= size."""
    end = _int(f"{name} end", end, 0, size)
    return _int(f"{name} start", start, 0, end), end


def _spans(name: str, starts: np.ndarray, ends: np.ndarray, size: int) -> int:
    """Message spans starts[k] .. ends[k] within a buffer of `size` bytes; their count."""
    _shape(f"{name} starts", starts, np.int64, (None,))
    _shape(f"{name} ends", ends, np.int64, (starts.shape[0],))
    if starts.shape[0] and not (starts.min() >= 0 and ends.max() <= size
                                and bool(np.all(starts <= ends))):
        raise ValueError(f"kernel: {name} spans must lie within the {size} bytes given")
    return starts.shape[0]


def _addr(data: Any) -> tuple[int, np.ndarray]:
    """The address of a bytes-like object's bytes, and the array that keeps it alive."""
    view = np.frombuffer(data, dtype=np.uint8)
    return view.ctypes.data, view


def scan_messages(data: Any, starts: np.ndarray, ends: np.ndarray, per_message: int,
                  out: np.ndarray) -> int:
    """The numbers of messages data[starts[k]:ends[k]] into out (n, per_message); -1 when each
    had exactly per_message numbers, else the first message that did not."""
    address, keep = _addr(data)
    n = _spans("scan_messages", starts, ends, keep.shape[0])
    per_message = _int("per_message", per_message)
    _check_array(out, np.float64, "out")
    if out.size < n * per_message:
        raise ValueError(f"kernel: out holds {out.size} numbers, {n} x {per_message} needed")
    return _LIB.slung_scan_messages(address, _i(starts), _i(ends), n, per_message, _d(out), None)


def match_strings(data: Any, starts: np.ndarray, ends: np.ndarray, key: str,
                  candidates: list[bytes]) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
    """The JSON string value of `key` in each message data[starts[k]:ends[k]] as an index into
    `candidates` (JSON texts, quotes included), -1 where it is none of them, with where each
    value lies (quotes included); None if a message has no such string."""
    n = _spans("match_strings", starts, ends, np.frombuffer(data, dtype=np.uint8).shape[0])
    code = np.empty(n, np.int64)
    value_start, value_end = np.empty(n, np.int64), np.empty(n, np.int64)
    raw = key.encode()
    cand_off = np.concatenate([[0], np.cumsum([len(c) for c in candidates])]).astype(np.int64)
    address, _keep = _addr(data)
    bad = _LIB.slung_match_strings(address, _i(starts), _i(ends), n, raw, len(raw),
                                   b"".join(candidates), _i(cand_off), len(candidates), _i(code),
                                   _i(value_start), _i(value_end))
    return (code, value_start, value_end) if bad < 0 else None


def same_layout(a: Any, a_start: int, a_end: int, b: Any, b_start: int, b_end: int) -> bool:
    """Whether messages a[a_start:a_end] and b[b_start:b_end] have the same text but for their
    numbers and string values (the same keys in the same order)."""
    address_a, keep_a = _addr(a)
    address_b, keep_b = _addr(b)
    a_start, a_end = _span("same_layout a", a_start, a_end, keep_a.shape[0])
    b_start, b_end = _span("same_layout b", b_start, b_end, keep_b.shape[0])
    return bool(_LIB.slung_same_layout(address_a, a_start, a_end, address_b, b_start, b_end))


def count_numbers(data: Any, start: int, end: int) -> int:
    """How many numbers data[start:end] holds, as scan_messages counts them."""
    address, keep = _addr(data)
    start, end = _span("count_numbers", start, end, keep.shape[0])
    return _LIB.slung_count_numbers(address, start, end)


def crc32(data: Any, crc: int = 0) -> int:
    """zlib.crc32(data, crc), compiled (check FAST_CRC32 first)."""
    crc = _int("crc", crc, 0, 2**32 - 1)
    address, view = _addr(data)
    return _LIB.slung_crc32(address, view.shape[0], crc)


def take_chunk(chunk: np.ndarray, index: bytes, plan: np.ndarray, numbers: np.ndarray,
               gathered: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """slung_take_chunk (see _cjson.c): the messages of several channels of one decompressed
    chunk, located by their Message Index entries in `index`, checked, their numbers scanned
    into `numbers` and their data copied into `gathered`. Returns (positions, status)."""
    for buffer in (chunk, gathered):
        assert buffer.dtype == np.uint8 and buffer.flags.c_contiguous
    plan = np.ascontiguousarray(plan, dtype=np.int64)
    if plan.ndim != 2 or plan.shape[0] == 0 or plan.min() < 0 or plan.max() >= MAX_EXACT_INT:
        raise ValueError(f"kernel: take_chunk plan must be rows of counts and offsets in "
                         f"0 .. 2**53, got shape {plan.shape}")
    _check_array(numbers, np.float64, "numbers")
    positions = np.empty(4 * int(plan[:, 1].sum()), np.int64)
    status = np.empty(3 * plan.shape[0], np.int64)
    _LIB.slung_take_chunk(chunk.ctypes.data, chunk.shape[0], index, _i(plan), plan.shape[0],
                          _i(positions), _i(status), _d(numbers), numbers.shape[0],
                          gathered.ctypes.data, gathered.shape[0])
    return positions, status


def render(values, ts_sec, ts_nsec, log_ns, phase, str_blob, str_off, const_blob, piece_off,
           piece_len, piece_slot, chan_piece, chan_id, ev_blob, ev_off, ev_before, stamp, p10,
           i0, i1, e0, e1, scratch, out, msg_off) -> int:
    """log.numbers.render, compiled (the caller checks COMPILED first)."""
    values = np.ascontiguousarray(values, dtype=np.float64)
    if values.ndim != 2:
        raise ValueError(f"kernel: render values must be 2-D, got shape {values.shape}")
    i0, i1 = _span("render samples", i0, i1, values.shape[0])
    e0, e1 = _span("render events", e0, e1, max(0, ev_off.shape[0] - 1))
    for name, array in (("ts_sec", ts_sec), ("ts_nsec", ts_nsec), ("log_ns", log_ns),
                        ("phase", phase)):
        if array.shape[0] < i1:
            raise ValueError(f"kernel: render {name} has {array.shape[0]} entries, {i1} needed")
    if ev_before.shape[0] < e1:
        raise ValueError(f"kernel: render ev_before has {ev_before.shape[0]} entries, {e1} needed")
    return _LIB.slung_render(
        _d(values), values.shape[1], _i(ts_sec), _i(ts_nsec), _i(log_ns), _i(phase),
        _u8(str_blob), _i(str_off), _u8(const_blob), _i(piece_off), _i(piece_len),
        _i(piece_slot), _i(chan_piece), _i(chan_id), chan_id.shape[0], _u8(ev_blob),
        _i(ev_off), _i(ev_before), _u8(stamp), _d(p10), i0, i1, e0, e1, _u8(scratch),
        _u8(out), _i(msg_off))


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
