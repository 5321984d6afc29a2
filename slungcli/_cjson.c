/*
 * The log's number formatter and message renderer: a port of slungcli/_jsonfmt.py (`put_*`,
 * `render`), which stays as the reference and the fallback. Integer arithmetic, IEEE multiply /
 * divide and the caller's table of correctly rounded powers of ten only, so both give the same
 * bytes. Then the reader's number scanner (its fallback is json.loads). Part of the _ckernel
 * extension.
 */
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

static int64_t put_uint(uint8_t *out, int64_t pos, uint64_t u) {
    uint64_t nd = 1, t = u;
    while (t >= 10) { t /= 10; nd++; }
    int64_t end = pos + (int64_t)nd, q = end;
    do { q--; out[q] = (uint8_t)('0' + u % 10); u /= 10; } while (u != 0);
    return end;
}

static int64_t put_fraction(uint8_t *out, int64_t pos, uint64_t u) {
    int64_t nd = 9;
    while (u % 10 == 0) { u /= 10; nd--; }
    out[pos] = '.';
    int64_t end = pos + 1 + nd, q = end;
    while (q > pos + 1) { q--; out[q] = (uint8_t)('0' + u % 10); u /= 10; }
    return end;
}

static int64_t put_num(uint8_t *out, int64_t pos, double v, const double *p10) {
    double a = v < 0.0 ? -v : v;
    int e = 0;
    uint64_t k;
    if (a >= 1e9) {
        e = 9;
        while (e < 308 && a >= p10[e + 1]) e++;
        double half = e == 308 ? 0.0 : 0.5;
        k = (uint64_t)(a / p10[e] * 1e9 + half);
        if (k >= 10000000000ULL) {
            e++;
            k = (uint64_t)(a / p10[e] * 1e9 + 0.5);
        }
    } else {
        k = (uint64_t)(a * 1e9 + 0.5);
    }
    if (k == 0) { out[pos] = '0'; return pos + 1; }
    if (v < 0.0) out[pos++] = '-';
    pos = put_uint(out, pos, k / 1000000000ULL);
    uint64_t f = k % 1000000000ULL;
    if (f != 0) pos = put_fraction(out, pos, f);
    if (e) { out[pos] = 'e'; pos = put_uint(out, pos + 1, (uint64_t)e); }
    return pos;
}

static int64_t put_le(uint8_t *out, int64_t pos, uint64_t u, int nbytes) {
    for (int b = 0; b < nbytes; b++) { out[pos + b] = (uint8_t)(u & 0xFF); u >>= 8; }
    return pos + nbytes;
}

static inline int64_t put_bytes(uint8_t *out, int64_t pos, const uint8_t *src, int64_t a,
                                int64_t b) {
    memcpy(out + pos, src + a, (size_t)(b - a));
    return pos + (b - a);
}

/* _jsonfmt.render: the Message records of samples i0..i1-1 and events e0..e1-1 */
int64_t slung_render(const double *values, int64_t ncol, const int64_t *ts_sec,
                     const int64_t *ts_nsec, const int64_t *log_ns, const int64_t *phase,
                     const uint8_t *str_blob, const int64_t *str_off, const uint8_t *const_blob,
                     const int64_t *piece_off, const int64_t *piece_len,
                     const int64_t *piece_slot, const int64_t *chan_piece,
                     const int64_t *chan_id, int64_t nchan, const uint8_t *ev_blob,
                     const int64_t *ev_off, const int64_t *ev_before, const uint8_t *stamp,
                     const double *p10, int64_t i0, int64_t i1, int64_t e0, int64_t e1,
                     uint8_t *scratch, uint8_t *out, int64_t *msg_off) {
    int64_t *s_off = malloc(sizeof(int64_t) * (size_t)(ncol + 3));
    int64_t pos = 0, m = 0, e = e0;
    for (int64_t i = i0; i < i1 + 1; i++) {
        while (e < e1 && ev_before[e] <= i) {
            msg_off[m++] = pos;
            pos = put_bytes(out, pos, ev_blob, ev_off[e], ev_off[e + 1]);
            e++;
        }
        if (i == i1) break;
        int64_t q = 0;
        for (int64_t j = 0; j < ncol; j++) {
            s_off[j] = q;
            q = put_num(scratch, q, values[i * ncol + j], p10);
        }
        s_off[ncol] = q;
        q = put_bytes(scratch, q, stamp, 0, 7);
        q = put_uint(scratch, q, (uint64_t)ts_sec[i]);
        q = put_bytes(scratch, q, stamp, 7, 15);
        q = put_uint(scratch, q, (uint64_t)ts_nsec[i]);
        q = put_bytes(scratch, q, stamp, 15, 16);
        s_off[ncol + 1] = q;
        s_off[ncol + 2] = put_bytes(scratch, q, str_blob, str_off[phase[i]],
                                    str_off[phase[i] + 1]);
        uint64_t t = (uint64_t)log_ns[i];
        for (int64_t c = 0; c < nchan; c++) {
            int64_t start = pos;
            out[pos] = 5;
            pos = put_le(out, pos + 9, (uint64_t)chan_id[c], 2);
            pos = put_le(out, pos, (uint64_t)i, 4);
            pos = put_le(out, pos, t, 8);
            pos = put_le(out, pos, t, 8);
            for (int64_t p = chan_piece[c]; p < chan_piece[c + 1]; p++) {
                int64_t a = piece_off[p];
                pos = put_bytes(out, pos, const_blob, a, a + piece_len[p]);
                int64_t s = piece_slot[p];
                if (s >= 0) pos = put_bytes(out, pos, scratch, s_off[s], s_off[s + 1]);
            }
            put_le(out, start + 1, (uint64_t)(pos - start - 9), 8);
            msg_off[m++] = start;
        }
    }
    free(s_off);
    return pos;
}

/* A number of slung's own format (at most 15 significant digits, no exponent beyond 1e22) is
 * converted exactly: an exact integer times or over an exact power of ten, one IEEE operation,
 * hence correctly rounded like strtod. Anything else goes to strtod. */
static const double EXACT_POW10[23] = {1e0, 1e1, 1e2, 1e3, 1e4, 1e5, 1e6, 1e7, 1e8, 1e9, 1e10,
                                       1e11, 1e12, 1e13, 1e14, 1e15, 1e16, 1e17, 1e18, 1e19,
                                       1e20, 1e21, 1e22};

static double parse_number(const char *s, int64_t len) {
    int64_t i = 0;
    int negative = 0, digits = 0, frac = 0, seen_point = 0;
    uint64_t mantissa = 0;
    if (i < len && s[i] == '-') { negative = 1; i++; }
    for (; i < len; i++) {
        char c = s[i];
        if (c >= '0' && c <= '9') {
            if (mantissa != 0 || c != '0') digits++;
            if (digits > 15) break;
            mantissa = mantissa * 10 + (uint64_t)(c - '0');
            if (seen_point) frac++;
        } else if (c == '.' && !seen_point) {
            seen_point = 1;
        } else {
            break;
        }
    }
    if (i == len && frac <= 22) {
        double value = frac ? (double)mantissa / EXACT_POW10[frac] : (double)mantissa;
        return negative ? -value : value;
    }
    char buffer[64];
    int64_t n = len < 63 ? len : 63;
    memcpy(buffer, s, (size_t)n);
    buffer[n] = 0;
    return strtod(buffer, NULL);
}

static int is_number_char(char c) {
    return (c >= '0' && c <= '9') || c == '-' || c == '+' || c == '.' || c == 'e' || c == 'E';
}

/* The numbers of text[a:b] in order (strings skipped) into out; returns how many there were. */
static int64_t scan_span(const char *text, int64_t a, int64_t b, double *out, int64_t max_out) {
    int64_t n = 0, i = a;
    while (i < b) {
        char c = text[i];
        if (c == '"') {
            i++;
            while (i < b && text[i] != '"') i += text[i] == '\\' ? 2 : 1;
            i++;
        } else if (c == '-' || (c >= '0' && c <= '9')) {
            int64_t j = i;
            while (j < b && is_number_char(text[j])) j++;
            if (n < max_out) out[n] = parse_number(text + i, j - i);
            n++;
            i = j;
        } else {
            i++;
        }
    }
    return n;
}

/*
 * The numbers of n messages buf[starts[k]:ends[k]], per_msg each, into out (n x per_msg).
 * Returns -1 when every message had exactly per_msg numbers, else the first message that did
 * not (the caller then decodes the messages one by one).
 */
int64_t slung_scan_messages(const char *buf, const int64_t *starts, const int64_t *ends,
                            int64_t n, int64_t per_msg, double *out) {
    for (int64_t k = 0; k < n; k++) {
        if (scan_span(buf, starts[k], ends[k], out + k * per_msg, per_msg) != per_msg) return k;
    }
    return -1;
}

/*
 * Where the string value of "key" is in each message: value_start/value_end bracket the JSON
 * string with its quotes. Returns -1 when every message has one, else the first that does not.
 */
int64_t slung_find_strings(const char *buf, const int64_t *starts, const int64_t *ends,
                           int64_t n, const char *key, int64_t key_len, int64_t *value_start,
                           int64_t *value_end) {
    for (int64_t k = 0; k < n; k++) {
        int64_t i = starts[k], b = ends[k], found = -1;
        while (i + key_len + 3 <= b) {
            if (buf[i] == '"' && memcmp(buf + i + 1, key, (size_t)key_len) == 0
                && buf[i + 1 + key_len] == '"' && buf[i + 2 + key_len] == ':'
                && buf[i + 3 + key_len] == '"') {
                found = i + 3 + key_len;
                break;
            }
            i++;
        }
        if (found < 0) return k;
        int64_t j = found + 1;
        while (j < b && buf[j] != '"') j += buf[j] == '\\' ? 2 : 1;
        if (j >= b) return k;
        value_start[k] = found;
        value_end[k] = j + 1;
    }
    return -1;
}

