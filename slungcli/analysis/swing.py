"""Swing metrics: peak, residual, settling time, and the swing's decay (log decrement, damping
ratio) or growth from successive peaks.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from slungcli.analysis.signals import extrema, settling_time_s
from slungcli.analysis.tracking import phase_spans
from slungcli.log.record import RunRecord

# ---------------------------------------------------------------------------------------------
# Swing


def swing_peak_deg(record: RunRecord) -> tuple[float | None, float | None]:
    """Largest swing angle (deg) over every integration step (`record.extreme`), and the time
    of the log sample that ends the interval holding it (s)."""
    angle = record.extreme("swing_angle_max_deg")
    if not np.isfinite(angle).any():
        return None, None
    i = int(np.nanargmax(angle))
    return float(angle[i]), float(record.time_s[i])


def residual_swing_deg(record: RunRecord, window_s: float = 5.0) -> float | None:
    """Largest swing angle (deg) over the last `window_s` seconds (the whole run if shorter)."""
    if record.n_samples == 0:
        return None
    t = record.time_s
    sel = t >= t[-1] - window_s
    return float(np.max(record.extreme("swing_angle_max_deg")[sel]))


def swing_settling_time_s(record: RunRecord, threshold_deg: float = 2.0) -> float | None:
    """First time (s) after which the swing angle stays below `threshold_deg`; None if never."""
    return settling_time_s(record.time_s, record.swing_angle_deg, threshold_deg)


def pendulum_frequency_radps(gravity_mps2: float, cable_length_m: float) -> float:
    """Small-angle pendulum frequency sqrt(g / l), rad/s."""
    return math.sqrt(gravity_mps2 / cable_length_m)


def damping_ratio_from_decrement(log_decrement: float) -> float:
    """Damping ratio zeta = delta / sqrt(4 pi^2 + delta^2) of a logarithmic decrement delta
    (per full cycle), the inverse of delta = 2 pi zeta / sqrt(1 - zeta^2)."""
    return log_decrement / math.sqrt(4.0 * math.pi**2 + log_decrement**2)


@dataclass(frozen=True)
class SwingDecay:
    """Envelope decay of the swing, from one planar component of r (r1 or r2).

    Amplitudes are of the oscillation about its local mean: the component less its moving
    average over one pendulum period (`detrended`), and then the amplitude of extremum k is
    measured from the chord through extrema k - 1 and k + 1. Both steps remove an offset that
    varies slowly (the quasi-static cable tilt while the vehicle accelerates) and keep the ratio
    of successive amplitudes of a damped sinusoid exact. The decrement needs at least three
    decaying peaks with a neighbour on each side above the noise floor, after the first half
    period of the run (lost to the moving average): for a 0.3 rad swing, damping ratios up to
    about 0.25; otherwise it is None."""

    component: str  # "r1" or "r2", the one with the larger oscillation; "" if none
    peak_times_s: np.ndarray = field(default_factory=lambda: np.zeros(0))  # decaying part
    amplitudes: np.ndarray = field(default_factory=lambda: np.zeros(0))  # same units as r
    log_decrement: float | None = None  # per full cycle
    damping_ratio: float | None = None
    decay_rate_1ps: float | None = None  # sigma = zeta omega_n
    frequency_radps: float | None = None  # damped frequency omega_d
    # for figures: the signed extrema of the detrended component at peak_times_s, the fitted
    # envelope exp(envelope_log_intercept - decay_rate_1ps t), and the detrending window
    peak_values: np.ndarray = field(default_factory=lambda: np.zeros(0))
    envelope_log_intercept: float | None = None
    window_s: float = 0.0
    # why the fit is not a free decay (the swing is driven by a varying wind, or sustained at the
    # noise level); "" when it is one. The fitted values above are kept for the figure, but the
    # metrics report n/a with this reason (`decay_reason`).
    not_free: str = ""

    @property
    def peak_count(self) -> int:
        return int(self.peak_times_s.shape[0])


def moving_mean(t: np.ndarray, x: np.ndarray, window_s: float) -> np.ndarray:
    """Centred moving average of x over window_s (time-weighted, any sampling); NaN where the
    window does not fit inside the record."""
    n = t.shape[0]
    if n < 2 or window_s <= 0:
        return np.full(n, np.nan)
    integral = np.concatenate(([0.0], np.cumsum(0.5 * (x[1:] + x[:-1]) * np.diff(t))))
    half = 0.5 * window_s
    lo, hi = t - half, t + half
    out = (np.interp(hi, t, integral) - np.interp(lo, t, integral)) / window_s
    out[(lo < t[0] - 1e-12) | (hi > t[-1] + 1e-12)] = np.nan
    return out


def detrended(t: np.ndarray, x: np.ndarray, window_s: float) -> tuple[np.ndarray, np.ndarray]:
    """x less its centred moving average over window_s, on the samples where the window fits
    (half a window is lost at each end): (times, values)."""
    local = moving_mean(t, x, window_s)
    valid = np.isfinite(local)
    return t[valid], x[valid] - local[valid]


def _component_decay(t: np.ndarray, x: np.ndarray, floor: float, name: str,
                     window_s: float) -> SwingDecay:
    # Remove the slow motion first: the moving average over one pendulum period cancels an
    # oscillation near that period and passes any trend linear over the window unchanged, so
    # x - mean is the swing about its local mean. It is a linear time-invariant filter: a damped
    # sinusoid stays one, with the same decay rate and frequency, only scaled.
    t, x = detrended(t, x, window_s)
    if t.shape[0] < 3:
        return SwingDecay("")
    # Peak to valley of an oscillation of amplitude A is 2 A: hysteresis 2 floor ignores noise.
    et, ev = extrema(t, x, 2.0 * floor)
    if ev.shape[0] < 3:
        return SwingDecay("")
    # Amplitude of extremum k: its distance from the chord through its two neighbours (opposite
    # extrema half a cycle before and after). Any offset linear over a cycle cancels; for a
    # damped sinusoid it is A_k (1 + cosh(delta / 2)), the same geometric ratio as A_k, scaled
    # (the scale is removed once delta is known).
    raw = np.abs(ev[1:-1] - 0.5 * (ev[:-2] + ev[2:]))
    rt = et[1:-1]
    before, after = rt - et[:-2], et[2:] - rt
    # An extremum is part of a regular oscillation only if both its half periods agree (the first
    # peak after a pause, or a bump of the slow motion, are not).
    regular = (np.abs(after - before) <= 0.3 * np.minimum(after, before))
    keep = regular & (raw / 2.0 >= floor)
    if not keep.any():
        return SwingDecay("")
    # The decaying part: from the largest peak while the amplitudes keep decreasing (a 5 % rise
    # is tolerated as interpolation noise), stay above the floor and keep the same half period.
    # A later excitation (the next waypoint) ends it.
    start = int(np.argmax(np.where(keep, raw, -1.0)))
    half0 = after[start]
    stop = start + 1
    while (stop < raw.shape[0] and keep[stop] and raw[stop] <= 1.05 * raw[stop - 1]
           and abs(after[stop] - half0) <= 0.3 * half0):
        stop += 1
    times, amps, values = rt[start:stop], raw[start:stop], ev[1:-1][start:stop]
    freq = None
    if times.shape[0] >= 2:
        # least squares of peak time against peak index: the half period
        half_period = float(np.polyfit(np.arange(times.shape[0]), times, 1)[0])
        if half_period > 0:
            freq = math.pi / half_period
    if times.shape[0] < 3 or freq is None:
        return SwingDecay(name, times, amps / 2.0, frequency_radps=freq, peak_values=values,
                          window_s=window_s)
    # Least squares of ln(amplitude) against peak time: the decay rate sigma (against time rather
    # than index, so the rate stays right where the half periods are slightly uneven). Weighted
    # by the amplitude: an error e on amplitude A moves ln A by e / A, so the small peaks near the
    # floor would otherwise dominate the fit with their noise.
    slope, intercept = (float(c) for c in np.polyfit(times, np.log(amps), 1, w=amps))
    sigma = -slope
    delta = sigma * 2.0 * math.pi / freq  # per full cycle
    zeta = damping_ratio_from_decrement(delta)
    scale = 1.0 + math.cosh(delta / 2.0)
    return SwingDecay(name, times, amps / scale, delta, zeta, sigma, freq, values,
                      intercept - math.log(scale), window_s)


# A free decay needs no forcing while it is measured: a wind that varies by more than this (rms
# of its deviation from its mean, m/s) over the fitted peaks drives the swing (turbulence), and
# the peaks' decay is then the balance of forcing and damping, not the damping. A steady wind, or
# a gust that is over before the first fitted peak, does not count.
DRIVEN_WIND_RMS_MPS = 0.05
# A free decay keeps decaying: if, after the fitted peaks and in the same phase, the swing comes
# back to this fraction of the first fitted peak, it is sustained (by sensor noise through the
# loop, or turbulence) and the fitted "decay" is a lull of a random swing, below the noise.
SUSTAINED_FRACTION = 0.5


def _wind_rms_mps(record: RunRecord, t0: float, t1: float) -> tuple[float, str]:
    """Largest rms deviation of the wind from its mean over [t0, t1], at the load or the
    quadrotor (0 when the run has no wind), and where."""
    sel = (record.time_s >= t0) & (record.time_s <= t1)
    best, where = 0.0, ""
    for values, name in ((record.wind_at_load_mps, "load"), (record.wind_at_quad_mps,
                                                             "quadrotor")):
        if values.shape[0] != record.n_samples or int(sel.sum()) < 2:
            continue
        w = values[sel]
        rms = float(np.sqrt(np.mean(np.sum((w - w.mean(axis=0)) ** 2, axis=1))))
        if rms > best:
            best, where = rms, name
    return best, where


def _later_peak(record: RunRecord, decay: SwingDecay, floor: float) -> tuple[float, float]:
    """The largest amplitude (chord, halved, the units of SwingDecay.amplitudes before scaling)
    of the swing component's peaks after the fitted ones and in the same phase, and its time;
    (0, nan) if none."""
    t_last = float(decay.peak_times_s[-1])
    t_end = float(record.time_s[-1])
    for span in phase_spans(record):
        if span.t_start_s <= t_last <= span.t_end_s:
            t_end = span.t_end_s
    j = 0 if decay.component == "r1" else 1
    td, xd = detrended(record.time_s, record.cable_direction[:, j], decay.window_s)
    et, ev = extrema(td, xd, 2.0 * floor)
    if ev.shape[0] < 3:
        return 0.0, math.nan
    raw = np.abs(ev[1:-1] - 0.5 * (ev[:-2] + ev[2:])) / 2.0
    rt = et[1:-1]
    sel = (rt > t_last + 1e-9) & (rt <= t_end)
    if not sel.any():
        return 0.0, math.nan
    k = int(np.argmax(np.where(sel, raw, -1.0)))
    return float(raw[k]), float(rt[k])


def cable_direction_noise_rad(record: RunRecord) -> float:
    """The standard deviation of the cable direction sensor's noise the stored mission gives
    (sensors.cable_direction_noise_rad), rad; 0 without one."""
    import json

    try:
        data = json.loads(record.mission_json) if record.mission_json.strip() else {}
    except ValueError:
        return 0.0
    sensors = data.get("sensors") if isinstance(data, dict) else None
    value = sensors.get("cable_direction_noise_rad") if isinstance(sensors, dict) else None
    return float(value) if isinstance(value, int | float) and math.isfinite(value) else 0.0


def free_decay_reason(record: RunRecord, decay: SwingDecay, noise_floor: float = 1e-3) -> str:
    """Why the fitted peaks are not a free decay, or "" if they are one: the wind varies over
    them (DRIVEN_WIND_RMS_MPS: the swing is driven); the largest is smaller than the cable
    direction sensor's noise (the loop feeds back mostly noise: the swing is the noise's); or
    the swing comes back after them in the same phase to SUSTAINED_FRACTION of the first fitted
    peak (sustained at the noise level)."""
    if decay.damping_ratio is None or decay.peak_count < 3:
        return ""
    t0, t1 = float(decay.peak_times_s[0]), float(decay.peak_times_s[-1])
    rms, where = _wind_rms_mps(record, t0, t1)
    if rms > DRIVEN_WIND_RMS_MPS:
        return (f"driven, not a free decay: the wind at the {where} varies by {rms:.3g} m/s rms "
                f"over the fitted peaks ({t0:.4g} .. {t1:.4g} s; more than "
                f"{DRIVEN_WIND_RMS_MPS:g}): turbulence drives the swing")
    noise = cable_direction_noise_rad(record)
    top = float(np.max(decay.amplitudes))
    if top < noise:
        return (f"below the noise: the fitted peaks ({top:.3g} of {decay.component} at most) "
                f"are smaller than the cable direction sensor's noise ({noise:g} rad): the swing "
                "is the loop's response to the noise, not a free decay")
    scale = 1.0 + math.cosh((decay.log_decrement or 0.0) / 2.0)
    first = float(decay.amplitudes[0]) * scale / 2.0  # chord units, as _later_peak
    later, at = _later_peak(record, decay, noise_floor)
    if first > 0 and later >= SUSTAINED_FRACTION * first:
        drop = 1.0 - float(decay.amplitudes[-1] / decay.amplitudes[0])
        return (f"below the noise: the fitted peaks fall by {100 * drop:.3g} % and the swing "
                f"comes back to {100 * later / first:.3g} % of the first one at {at:.4g} s, in "
                "the same phase: a sustained (noise- or turbulence-driven) swing, not a free "
                "decay")
    return ""


def swing_decay(record: RunRecord, noise_floor: float = 1e-3, gravity_mps2: float = 9.81
                ) -> SwingDecay:
    """Envelope decay of the swing from the planar components r1, r2 of the cable direction.

    For each component, less its moving average over one pendulum period 2 pi sqrt(l / g): the
    alternating extrema that stand out above the noise floor, their amplitudes about the local
    mean, the decaying part (from the largest peak while amplitudes decrease and half periods
    stay regular), a least-squares fit of ln(amplitude) against peak time (decay rate sigma,
    weighted by the amplitude) and of peak time against peak index (half period pi / omega_d).
    The logarithmic decrement per cycle is delta = 2 pi sigma / omega_d and the damping ratio
    delta / sqrt(4 pi^2 + delta^2). The component whose decaying part starts higher is
    reported. When the fitted peaks are not a free decay (`free_decay_reason`: a varying wind
    over them, or a swing sustained at the noise level), `not_free` says why."""
    t = record.time_s
    best = SwingDecay("")
    window = 2.0 * math.pi / pendulum_frequency_radps(gravity_mps2, record.cable_length_m)
    for j, name in ((0, "r1"), (1, "r2")):
        d = _component_decay(t, record.cable_direction[:, j], noise_floor, name, window)
        if d.peak_count == 0:
            continue
        if best.peak_count == 0 or d.amplitudes[0] > best.amplitudes[0]:
            best = d
    reason = free_decay_reason(record, best, noise_floor)
    if reason:
        import dataclasses

        best = dataclasses.replace(best, not_free=reason)
    return best


@dataclass(frozen=True)
class SwingGrowth:
    """Growth of the swing envelope over the last part of the run, from one planar component of
    r (see `swing_growth`)."""

    component: str  # "r1" or "r2"; "" if neither has enough peaks
    window_start_s: float = 0.0  # the fit uses the peaks from here to the end
    peak_times_s: np.ndarray = field(default_factory=lambda: np.zeros(0))
    amplitudes: np.ndarray = field(default_factory=lambda: np.zeros(0))  # chord amplitudes
    growth_rate_1ps: float | None = None

    @property
    def peak_count(self) -> int:
        return int(self.peak_times_s.shape[0])


def _component_peaks(t: np.ndarray, x: np.ndarray, floor: float, window_s: float, start_s: float
                     ) -> tuple[np.ndarray, np.ndarray]:
    """Times and chord amplitudes of the extrema of x about its moving mean (see SwingDecay:
    for A e^{s t} sin(w t) the amplitudes are A e^{s t_k} (1 + cosh(s pi / w)), the same
    geometric ratio as the envelope), only those at least `floor` (half the chord) and whose
    whole measurement uses samples from start_s on: the previous extremum (the chord) and the
    moving mean half a window before it."""
    t, x = detrended(t, x, window_s)
    if t.shape[0] < 3:
        return np.zeros(0), np.zeros(0)
    et, ev = extrema(t, x, 2.0 * floor)
    if ev.shape[0] < 3:
        return np.zeros(0), np.zeros(0)
    raw = np.abs(ev[1:-1] - 0.5 * (ev[:-2] + ev[2:]))
    keep = (raw / 2.0 >= floor) & (et[:-2] - 0.5 * window_s >= start_s)
    return et[1:-1][keep], raw[keep]


def swing_growth(record: RunRecord, noise_floor: float = 1e-3, gravity_mps2: float = 9.81,
                 fraction: float = 0.5) -> SwingGrowth:
    """Envelope growth rate of the swing over the last `fraction` of the run, 1/s.

    Definition: for each planar component r1, r2 of the cable direction, less its moving average
    over one pendulum period 2 pi sqrt(l / g), take the extrema that stand out above the noise
    floor and lie in the fit window [t_w, t_end], where t_w = t_end - fraction (t_end - t_0), or
    the start of the run's last phase if that is later (a phase change excites a new transient),
    and whose measurement uses only samples after t_w (the previous extremum, and the moving
    mean half a window before it). The amplitude of each is its distance from the chord through
    its two neighbours. The growth rate is the (unweighted) least-squares slope of ln(amplitude)
    against peak time, so a swing A e^{s t} sin(w t) gives exactly s: positive when the swing
    grows, negative when it decays. It needs at least 3 such peaks; the component with the
    larger peak in the window is reported. Unlike the damping ratio, it is computed whether the
    swing grows or decays, and over the end of the run, where an unstable loop shows itself."""
    t = record.time_s
    best = SwingGrowth("")
    if t.shape[0] < 3:
        return best
    start = float(t[-1] - fraction * (t[-1] - t[0]))
    # A phase change (the next waypoint, the end of the path) excites the swing afresh: peaks
    # before it belong to another transient and would read as growth. Fit from the last one.
    spans = phase_spans(record)
    if len(spans) > 1:
        start = max(start, spans[-1].t_start_s)
    window = 2.0 * math.pi / pendulum_frequency_radps(gravity_mps2, record.cable_length_m)
    best_amp = -1.0
    for j, name in ((0, "r1"), (1, "r2")):
        pt, amp = _component_peaks(t, record.cable_direction[:, j], noise_floor, window, start)
        if pt.shape[0] < 3 or not np.all(np.isfinite(amp)):
            continue
        if float(np.max(amp)) > best_amp:
            slope = float(np.polyfit(pt, np.log(amp), 1)[0])
            best, best_amp = SwingGrowth(name, start, pt, amp, slope), float(np.max(amp))
    if best.peak_count == 0:
        return SwingGrowth("", start)
    return best


def swing_angle_peaks(record: RunRecord, noise_floor_deg: float = 0.1) -> tuple[np.ndarray,
                                                                                   np.ndarray]:
    """Local maxima of the swing angle (times s, angles deg) standing out by more than the
    noise floor: the envelope of the angle as a user sees it (for figures)."""
    et, ev = extrema(record.time_s, record.swing_angle_deg, noise_floor_deg)
    if ev.shape[0] == 0:
        return et, ev
    # extrema alternate; keep the maxima (those above both neighbours or the larger ends)
    is_max = np.zeros(ev.shape[0], dtype=bool)
    if ev.shape[0] == 1:
        is_max[0] = True
    else:
        is_max[:-1] = ev[:-1] > ev[1:]
        is_max[-1] = ev[-1] > ev[-2]
    return et[is_max], ev[is_max]
