"""Fast JSON number formatting and bulk rendering of MCAP message records (private to runlog).

Why this exists: a 240 s run at 100 Hz is about 170,000 JSON messages. `json.dumps` per message
plus the `mcap` Writer takes seconds; here each channel's message is a template (constant text
with numbered slots), and one compiled loop fills the slots sample by sample, straight into the
byte layout of MCAP Message records.

Number format (the only one slung writes, also used for the constant parts of a message):
- |v| < 1e9: fixed point with 9 decimals, rounded half up on |v| * 1e9, trailing zeros and a
  trailing "." trimmed: 0.25 -> "0.25", 2.0 -> "2", -0.0 and |v| < 5e-10 -> "0",
  -1.5e-6 -> "-0.0000015". Absolute error <= 5e-10 (+1 ulp of |v| * 1e9).
- |v| >= 1e9: one digit, up to 9 decimals, "e" and the exponent: 1.5e12 -> "1.5e12".
  Relative error <= 5e-10 (1e-9 for exponent 308, truncated so it never parses as Infinity).
So every number round-trips to 1e-9 absolute or relative, is valid JSON (no "+", no "1." or
".5", no leading zeros) and has at most 21 characters. Non-finite values are rejected by the
caller before they get here.

The functions below are the reference; slungcli/_cjson.c is their C port, which `encode_run`
uses where the extension was built (`kernel.COMPILED`). Both give identical bytes, because they
use only integer arithmetic, IEEE multiplication / division and a table of correctly rounded
powers of ten (no log10 or pow whose last bit could differ between libraries).
"""

from __future__ import annotations

import numpy as np

# Correctly rounded float64 powers of ten, 1e0 .. 1e308 (parsed from decimal text).
POW10 = np.array([float(f"1e{k}") for k in range(309)], dtype=np.float64)

# Longest text put_num can write: "-" + 10 integer digits + "." + 9 decimals.
MAX_NUMBER_CHARS = 21
# Longest text of a timestamp object {"sec":S,"nsec":N} with S < 2**64.
MAX_TIMESTAMP_CHARS = len('{"sec":,"nsec":}') + 20 + 9

# The constant text of a timestamp object; passed to render as a (writable) argument, because
# every array type a helper sees (read-only, global constant) means one more compilation.
STAMP_TEXT = b'{"sec":,"nsec":}'
# Message record: opcode (1) + length (8) + channel id (2) + sequence (4) + log and publish time.
MESSAGE_HEADER_BYTES = 1 + 8 + 2 + 4 + 8 + 8


# Indices and digit arithmetic use uint64, as the C port does.
_U0 = np.uint64(0)
_U1 = np.uint64(1)
_U10 = np.uint64(10)
_E9 = np.uint64(1_000_000_000)
_ZERO = np.uint8(48)
# int64 constants for helper arguments.
_I0, _I2, _I4, _I7, _I8, _I15, _I16 = (np.int64(k) for k in (0, 2, 4, 7, 8, 15, 16))


def put_uint(out, pos, k):
    """Write the integer k (a uint64) in decimal at out[pos:]; return the new position."""
    u = k
    nd = _U1
    t = u
    while t >= _U10:
        t //= _U10
        nd += _U1
    end = np.uint64(pos) + nd
    q = end
    while True:
        q -= _U1
        out[q] = _ZERO + np.uint8(u % _U10)
        u //= _U10
        if u == _U0:
            break
    return np.int64(end)


def put_fraction(out, pos, f):
    """Write "." and the 9-digit fraction f (0 < f < 1e9), trailing zeros trimmed."""
    u = np.uint64(f)
    nd = np.uint64(9)
    while u % _U10 == _U0:
        u //= _U10
        nd -= _U1
    p = np.uint64(pos)
    out[p] = 46
    end = p + _U1 + nd
    q = end
    while q > p + _U1:
        q -= _U1
        out[q] = _ZERO + np.uint8(u % _U10)
        u //= _U10
    return np.int64(end)


def put_num(out, pos, v, p10):
    """Write the finite float v in slung's JSON number format (module docstring) at out[pos:]."""
    a = -v if v < 0.0 else v
    e = 0
    if a >= 1e9:  # scientific: 1 <= a / 10**e < 10
        e = 9
        while e < 308 and a >= p10[e + 1]:
            e += 1
        # Round half up, but truncate at e = 308: rounding 1.7976931348623157e308 up would
        # print a number above the largest double, which readers parse as Infinity.
        half = 0.0 if e == 308 else 0.5
        k = np.uint64(a / p10[e] * 1e9 + half)
        if k >= np.uint64(10_000_000_000):
            e += 1
            k = np.uint64(a / p10[e] * 1e9 + 0.5)
    else:
        k = np.uint64(a * 1e9 + 0.5)
    if k == _U0:
        out[np.uint64(pos)] = _ZERO
        return pos + 1
    if v < 0.0:
        out[np.uint64(pos)] = 45
        pos += 1
    pos = put_uint(out, pos, k // _E9)
    f = k % _E9
    if f != _U0:
        pos = put_fraction(out, pos, f)
    if e:
        out[np.uint64(pos)] = 101
        pos = put_uint(out, pos + 1, np.uint64(e))
    return pos


def put_le(out, pos, value, nbytes):
    """Write the non-negative integer value as nbytes little-endian bytes."""
    u = np.uint64(value)
    p = np.uint64(pos)
    for b in range(nbytes):
        out[p + np.uint64(b)] = np.uint8(u & np.uint64(0xFF))
        u >>= np.uint64(8)
    return pos + nbytes


def put_bytes(out, pos, src, a, b):
    """Copy src[a:b] to out[pos:]; return the new position."""
    n = np.uint64(b - a)
    p = np.uint64(pos)
    s = np.uint64(a)
    k = _U0
    while k < n:
        out[p + k] = src[s + k]
        k += _U1
    return pos + (b - a)


def render(
    values, ts_sec, ts_nsec, log_ns, phase, str_blob, str_off,
    const_blob, piece_off, piece_len, piece_slot, chan_piece, chan_id,
    ev_blob, ev_off, ev_before, stamp, p10, i0, i1, e0, e1, scratch, out, msg_off,
):
    """Write the Message records of samples i0 .. i1 - 1 and events e0 .. e1 - 1 into `out`.

    Returns the number of bytes used; msg_off receives each record's offset in `out`, in file
    order. values (n, ncol) float64 holds the per-sample numbers; slot j < ncol of a template
    takes values[i, j], slot ncol the timestamp object {"sec":..,"nsec":..} of sample i, slot
    ncol + 1 the JSON string str_blob[str_off[phase[i]]:str_off[phase[i] + 1]]. Channel c's
    template is pieces chan_piece[c] .. chan_piece[c + 1] - 1, each the constant text
    const_blob[piece_off[p]:piece_off[p] + piece_len[p]] followed by slot piece_slot[p] (-1:
    none); stamp is STAMP_TEXT. Sample i's messages have sequence i and log time = publish
    time = log_ns[i]. Event record e (complete, pre-rendered: ev_blob[ev_off[e]:ev_off[e + 1]])
    is copied just before sample ev_before[e] (or at the end, if that is i1). Runs without the
    GIL.
    """
    ncol = values.shape[1]
    nchan = chan_id.shape[0]
    s_off = np.empty(ncol + 3, np.int64)
    pos = _I0
    m = 0
    e = e0
    for i in range(i0, i1 + 1):
        while e < e1 and ev_before[e] <= i:
            msg_off[m] = pos
            m += 1
            pos = put_bytes(out, pos, ev_blob, ev_off[e], ev_off[e + 1])
            e += 1
        if i == i1:
            break
        # Format each number of this sample once; the templates copy the text where needed.
        q = _I0
        for j in range(ncol):
            s_off[j] = q
            q = put_num(scratch, q, values[i, j], p10)
        s_off[ncol] = q
        q = put_bytes(scratch, q, stamp, _I0, _I7)
        q = put_uint(scratch, q, np.uint64(ts_sec[i]))
        q = put_bytes(scratch, q, stamp, _I7, _I15)
        q = put_uint(scratch, q, np.uint64(ts_nsec[i]))
        q = put_bytes(scratch, q, stamp, _I15, _I16)
        s_off[ncol + 1] = q
        s_off[ncol + 2] = put_bytes(scratch, q, str_blob, str_off[phase[i]], str_off[phase[i] + 1])
        t = log_ns[i]
        for c in range(nchan):
            start = pos
            out[pos] = 5
            pos = put_le(out, pos + 9, chan_id[c], _I2)
            pos = put_le(out, pos, i, _I4)
            pos = put_le(out, pos, t, _I8)
            pos = put_le(out, pos, t, _I8)
            for p in range(chan_piece[c], chan_piece[c + 1]):
                a = piece_off[p]
                pos = put_bytes(out, pos, const_blob, a, a + piece_len[p])
                s = piece_slot[p]
                if s >= 0:
                    pos = put_bytes(out, pos, scratch, s_off[s], s_off[s + 1])
            put_le(out, start + 1, pos - start - 9, _I8)
            msg_off[m] = start
            m += 1
    return pos


def format_number(v: float) -> str:
    """`v` in slung's JSON number format (module docstring); pure Python, for constant text."""
    buf = np.zeros(MAX_NUMBER_CHARS + 4, np.uint8)
    end = put_num(buf, 0, float(v), POW10)
    return buf[:end].tobytes().decode("ascii")
