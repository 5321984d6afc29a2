"""Paper Sec. IV-B: the timing s(t) along the path (constant speed, or minimum-jerk scaling)."""

from __future__ import annotations

import numpy as np

# ---------------------------------------------------------------------------------------------
# Timing: s(t), s'(t), s''(t)

MIN_JERK_SAMPLES = 20001


def min_jerk(tau: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """sigma(tau) = 10 tau^3 - 15 tau^4 + 6 tau^5 and its first two derivatives, tau in [0, 1]."""
    tau = np.clip(tau, 0.0, 1.0)
    sigma = tau**3 * (10.0 + tau * (-15.0 + 6.0 * tau))
    dsigma = 30.0 * tau**2 * (1.0 - tau) ** 2
    d2sigma = 60.0 * tau * (1.0 - tau) * (1.0 - 2.0 * tau)
    return sigma, dsigma, d2sigma


def shaped_min_jerk(t: np.ndarray, length: float, duration_s: float,
                    amplitudes: tuple[float, ...], times_s: tuple[float, ...]
                    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The smooth profile s(t) = L sigma(t / T) convolved with a shaper's impulses:
    s_cmd(t) = sum_i A_i s(t - t_i) (s = 0 before its start, L after its end), and its first two
    derivatives. sum A_i = 1, so it starts at 0 and ends at rest at L, t_N later than s(t).

    Each term is the smooth profile at its own time: the shaped s(t) is a weighted mean of points
    of one path parameter, so the reference stays on the planned path."""
    t = np.asarray(t, dtype=float)
    s = np.zeros_like(t)
    ds = np.zeros_like(t)
    d2s = np.zeros_like(t)
    for a, ti in zip(amplitudes, times_s, strict=True):
        sigma, dsigma, d2sigma = min_jerk((t - ti) / duration_s)
        s += a * length * sigma
        ds += a * length * dsigma / duration_s
        d2s += a * length * d2sigma / duration_s**2
    return s, ds, d2s
