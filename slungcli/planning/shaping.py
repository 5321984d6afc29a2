"""Input shapers for one damped mode: ZV and ZVD (Singer and Seering 1990), EI (Singhose, Seering
and Singer 1994), and the residual vibration they leave (the sensitivity curve).

A shaper is a train of impulses A_i at times t_i (A_i > 0, sum A_i = 1, t_1 = 0). A command
convolved with it excites a mode of natural frequency w and damping ratio zeta with the residual

    V(w, zeta) = exp(-zeta w t_N) |sum_i A_i exp((zeta w + j w_d) t_i)|,   w_d = w sqrt(1 - zeta^2)

as a fraction of what the unshaped command leaves (the same formula with one impulse at 0).
ZV and ZVD make V = 0 at the design mode (ZVD also dV/dw = 0); EI lets V be a small tolerance
at the design mode and puts two zeros either side of it, which widens the band it suppresses.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np

SHAPERS = ("zv", "zvd", "ei")
EI_TOLERANCE = 0.05  # Singhose 1994's usual residual at the design frequency (5 %)


@dataclass(frozen=True)
class Shaper:
    name: str  # zv | zvd | ei
    amplitudes: tuple[float, ...]
    times_s: tuple[float, ...]
    frequency_radps: float  # the design mode's natural frequency w_n
    damping_ratio: float

    @property
    def span_s(self) -> float:
        """How much longer than the command the shaped command is: the last impulse's time."""
        return self.times_s[-1]

    @property
    def damped_period_s(self) -> float:
        return damped_period_s(self.frequency_radps, self.damping_ratio)


def damped_period_s(frequency_radps: float, damping_ratio: float) -> float:
    """T_d = 2 pi / (w_n sqrt(1 - zeta^2))."""
    return 2.0 * math.pi / (frequency_radps * math.sqrt(1.0 - damping_ratio**2))


def _check_mode(frequency_radps: float, damping_ratio: float) -> None:
    if not (math.isfinite(frequency_radps) and frequency_radps > 0.0):
        raise ValueError(f"a shaper needs a positive frequency, got {frequency_radps!r} rad/s")
    if not (0.0 <= damping_ratio < 1.0):
        raise ValueError(f"a shaper needs a damping ratio in [0, 1), got {damping_ratio!r}")


def _k(damping_ratio: float) -> float:
    """K = exp(-zeta pi / sqrt(1 - zeta^2)): the mode's decay over half a damped period."""
    return math.exp(-damping_ratio * math.pi / math.sqrt(1.0 - damping_ratio**2))


def zv(frequency_radps: float, damping_ratio: float = 0.0) -> Shaper:
    """Zero vibration: [1, K] / (1 + K) at [0, T_d / 2]."""
    _check_mode(frequency_radps, damping_ratio)
    k, half = _k(damping_ratio), 0.5 * damped_period_s(frequency_radps, damping_ratio)
    return Shaper("zv", (1.0 / (1.0 + k), k / (1.0 + k)), (0.0, half), frequency_radps,
                  damping_ratio)


def zvd(frequency_radps: float, damping_ratio: float = 0.0) -> Shaper:
    """Zero vibration and derivative: [1, 2K, K^2] / (1 + K)^2 at [0, T_d / 2, T_d]."""
    _check_mode(frequency_radps, damping_ratio)
    k, half = _k(damping_ratio), 0.5 * damped_period_s(frequency_radps, damping_ratio)
    d = (1.0 + k) ** 2
    return Shaper("zvd", (1.0 / d, 2.0 * k / d, k * k / d), (0.0, half, 2.0 * half),
                  frequency_radps, damping_ratio)


def _complex_sum(amplitudes, times, w: float, zeta: float) -> tuple[complex, complex]:
    """f(w) = sum A_i exp(w (c t_i - zeta t_N)), c = zeta + j sqrt(1 - zeta^2), and df/dw:
    |f| is the residual V(w, zeta) and d|f|^2/dw = 2 Re(conj(f) df/dw)."""
    a = np.asarray(amplitudes, dtype=float)
    t = np.asarray(times, dtype=float)
    c = complex(zeta, math.sqrt(1.0 - zeta * zeta))
    e = c * t - zeta * t[-1]
    terms = a * np.exp(w * e)
    return complex(terms.sum()), complex((terms * e).sum())


def ei(frequency_radps: float, damping_ratio: float = 0.0,
       tolerance: float = EI_TOLERANCE) -> Shaper:
    """Extra-insensitive: three impulses with the residual `tolerance` at the design mode, that
    residual a maximum in frequency (dV/dw = 0), and V = 0 at two frequencies either side.

    Undamped this is [(1 + V)/4, (1 - V)/2, (1 + V)/4] at [0, T/2, T] (Singhose 1994); damped, the
    same seven conditions are solved numerically (`_ei_unit`), no fitted formula used.
    """
    _check_mode(frequency_radps, damping_ratio)
    if not 0.0 < tolerance < 1.0:
        raise ValueError(f"the EI tolerance must lie in (0, 1), got {tolerance!r}")
    w = frequency_radps
    a, t2, t3 = _ei_unit(float(damping_ratio), float(tolerance))
    return Shaper("ei", a, (0.0, t2 / w, t3 / w), w, damping_ratio)


EI_ZETA_STEP = 0.02  # continuation step in zeta: each solve starts near its solution


@functools.lru_cache(maxsize=64)
def _ei_unit(zeta: float, v: float) -> tuple[tuple[float, float, float], float, float]:
    """EI amplitudes and times t_2, t_3 for a design frequency of 1 rad/s.

    Unknowns A_1..3, t_2, t_3 and the two zero frequencies w_lo < 1 < w_hi; conditions: sum A = 1,
    V(1) = v, dV/dw(1) = 0, Re and Im of the impulse sum zero at w_lo and at w_hi. At zeta = 0
    the solution is symmetric and there the Re and Im conditions coincide (a singular Jacobian),
    so the closed form is used, and damped solutions are reached by continuation in zeta from it
    (Levenberg-Marquardt at each step).
    """
    from scipy.optimize import least_squares

    r = math.acos(-(1.0 - v) / (1.0 + v)) / math.pi  # undamped zeros at w = r and 2 - r
    x = np.array([(1 + v) / 4, (1 - v) / 2, (1 + v) / 4, math.pi, 2 * math.pi, r, 2 - r])
    if zeta == 0.0:
        return (float(x[0]), float(x[1]), float(x[2])), float(x[3]), float(x[4])

    def equations(x: np.ndarray, z: float) -> np.ndarray:
        a, times = x[0:3], (0.0, x[3], x[4])
        f, df = _complex_sum(a, times, 1.0, z)
        lo, _ = _complex_sum(a, times, x[5], z)
        hi, _ = _complex_sum(a, times, x[6], z)
        return np.array([a.sum() - 1.0, abs(f) - v, (f.conjugate() * df).real,
                         lo.real, lo.imag, hi.real, hi.imag])

    steps = max(1, math.ceil(zeta / EI_ZETA_STEP))
    # where no solution exists (high damping) the iterates may wander far: the result is
    # checked below, so overflow on the way is no error
    with np.errstate(over="ignore", invalid="ignore"):
        for z in np.linspace(0.0, zeta, steps + 1)[1:]:
            x = least_squares(equations, x, args=(float(z),), method="lm", xtol=1e-15,
                              ftol=1e-15, gtol=1e-15, max_nfev=2000).x
            # a step that loses the solution (past the damping where none exists) ends the
            # continuation: the steps after it could only wander (seconds each)
            if not (np.all(np.isfinite(x)) and np.abs(equations(x, float(z))).max() < 1e-9):
                break
        ok = (np.all(np.isfinite(x)) and np.abs(equations(x, zeta)).max() < 1e-12
              and np.all(x[0:3] > 0) and 0 < x[3] < x[4] and x[5] < 1.0 < x[6])
    if not ok:
        raise ValueError(f"no extra-insensitive shaper with positive impulses for damping "
                         f"ratio {zeta:g} (use zv or zvd)")
    return (float(x[0]), float(x[1]), float(x[2])), float(x[3]), float(x[4])


def design(name: str, frequency_radps: float, damping_ratio: float = 0.0) -> Shaper:
    """The shaper `name` (zv | zvd | ei) for the mode (w_n, zeta)."""
    makers = {"zv": zv, "zvd": zvd, "ei": ei}
    if name not in makers:
        raise ValueError(f"unknown shaper '{name}' (one of: {', '.join(SHAPERS)})")
    return makers[name](frequency_radps, damping_ratio)


def residual(shaper: Shaper, frequency_radps: float | np.ndarray,
             damping_ratio: float | None = None) -> np.ndarray:
    """V(w, zeta) of the shaper for a mode of natural frequency w (zeta: the shaper's own when
    None), as a fraction of the unshaped residual: the sensitivity curve against w."""
    zeta = shaper.damping_ratio if damping_ratio is None else damping_ratio
    w = np.atleast_1d(np.asarray(frequency_radps, dtype=float))
    out = np.array([abs(_complex_sum(shaper.amplitudes, shaper.times_s, wk, zeta)[0]) for wk in w])
    return out


def sensitivity(shaper: Shaper, ratios: np.ndarray) -> np.ndarray:
    """Residual against the frequency ratio w / w_design (the curve of the docs)."""
    return residual(shaper, np.asarray(ratios, dtype=float) * shaper.frequency_radps)
