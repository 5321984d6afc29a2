"""Wind (issue 10): MIL-F-8785C low-altitude Dryden turbulence and 1-cosine gusts.

Expected numbers come from the standard's formulas (realism.md, Wind), evaluated here in feet
as the standard writes them, and from the Dryden spectra |H(j omega)|^2 of realism.md; never from
the module's own output.
"""

from __future__ import annotations

import ctypes
import importlib.util
import math
import re
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest
from scipy import signal

import slungcli as slung
from slungcli.sim import flight, kernel, wind
from slungcli.sim.flight import FP_TURB_LENGTH, FP_TURB_SIGMA, FP_TURB_W20, N_FP, N_WORK

FT, KT = 0.3048, 1852.0 / 3600.0
TURB_OUT = flight.W_TURB_OUT


def _fp_w20(intensity: str = "moderate") -> np.ndarray:
    fp = np.zeros(N_FP)
    fp[FP_TURB_W20] = wind.w20_mps(intensity)
    return fp


def _fp_sigma(sigma_mps: float, length_m: float) -> np.ndarray:
    fp = np.zeros(N_FP)
    fp[FP_TURB_SIGMA], fp[FP_TURB_LENGTH] = sigma_mps, length_m
    return fp


def _stationary_work(rng: np.random.Generator) -> np.ndarray:
    """A work vector whose filter state is drawn from its stationary law (unit normals)."""
    work = np.zeros(N_WORK)
    work[flight.W_TURB] = rng.standard_normal(5)
    return work


# ---------------------------------------------------------------------------------------------
# the compiled twin, when built

def _c_series():
    if not kernel.COMPILED:
        return None
    lib = ctypes.CDLL(importlib.util.find_spec("slungcli._ckernel").origin)
    f = lib.slung_turbulence_series
    dp, dbl = ctypes.POINTER(ctypes.c_double), ctypes.c_double
    f.restype = None
    f.argtypes = [dp, dp, ctypes.c_int64, dbl, dbl, dp, dbl, dp]

    def series(work: np.ndarray, noise: np.ndarray, h_m: float, airspeed_mps: float,
               fp: np.ndarray, dt: float) -> np.ndarray:
        for a in (work, noise, fp):
            assert a.dtype == np.float64 and a.flags.c_contiguous
        out = np.empty((noise.shape[0], 3))
        f(work.ctypes.data_as(dp), noise.ctypes.data_as(dp), noise.shape[0], h_m, airspeed_mps,
          fp.ctypes.data_as(dp), dt, out.ctypes.data_as(dp))
        return out

    return series


C_SERIES = _c_series()
needs_c = pytest.mark.skipif(C_SERIES is None, reason="the compiled kernel is not loaded")


# ---------------------------------------------------------------------------------------------
# the model's numbers

def _standard(h_ft: float, w20_kt: float) -> tuple[float, ...]:
    """MIL-F-8785C low altitude in the standard's units (ft, kt); converted to m and m/s."""
    lw_ft = h_ft
    lu_ft = h_ft / (0.177 + 0.000823 * h_ft) ** 1.2
    sigma_w_kt = 0.1 * w20_kt
    sigma_u_kt = sigma_w_kt / (0.177 + 0.000823 * h_ft) ** 0.4
    return (lu_ft * FT, lu_ft * FT, lw_ft * FT, sigma_u_kt * KT, sigma_u_kt * KT, sigma_w_kt * KT)


@pytest.mark.fallback
def test_w20_of_the_intensities():
    assert wind.w20_mps("light") == pytest.approx(7.7167, abs=1e-4)  # 15 kt
    assert wind.w20_mps("moderate") == pytest.approx(15.4333, abs=1e-4)  # 30 kt
    assert wind.w20_mps("severe") == pytest.approx(23.15, abs=1e-4)  # 45 kt
    with pytest.raises(ValueError, match="light, moderate, severe"):
        wind.w20_mps("extreme")


@pytest.mark.fallback
@pytest.mark.parametrize(("h_m", "expected"), [
    # hand-computed, moderate (W20 = 30 kt): h = 50 m = 164.04 ft, 0.177 + 0.000823 h = 0.31201;
    # ^1.2 = 0.24717 -> L_u = 663.67 ft; ^0.4 = 0.62758 -> sigma_u = 3.0 kt / 0.62758
    (50.0, (202.29, 202.29, 50.0, 2.4592, 2.4592, 1.5433)),
    # h = 100 ft: 0.2593; ^1.2 = 0.19799 -> L_u = 505.17 ft; ^0.4 = 0.58274
    (100 * FT, (153.98, 153.98, 30.48, 2.6481, 2.6481, 1.5433)),
])
def test_dryden_scales_match_the_standard(h_m, expected):
    got = wind.dryden_scales(h_m, _fp_w20("moderate"))
    assert got == pytest.approx(expected, rel=2e-4)
    assert got == pytest.approx(_standard(h_m / FT, 30.0), rel=1e-13)
    # the public ports' typos would show: 0.00823 for 0.000823, exponent 0.2 for 0.4
    h_ft = h_m / FT
    assert got[3] != pytest.approx(0.1 * 30 * KT / (0.177 + 0.00823 * h_ft) ** 0.4, rel=0.05)
    assert got[3] != pytest.approx(0.1 * 30 * KT / (0.177 + 0.000823 * h_ft) ** 0.2, rel=0.05)


@pytest.mark.fallback
def test_dryden_scales_clamp_the_altitude_to_10_to_1000_ft():
    fp = _fp_w20("severe")
    low = _standard(10.0, 45.0)
    high = _standard(1000.0, 45.0)
    for h_m in (0.0, -5.0, 1.0, 9.99 * FT, math.nan):
        assert wind.dryden_scales(h_m, fp) == pytest.approx(low, rel=1e-13)
    for h_m in (1000.01 * FT, 2000.0, 1e9):
        assert wind.dryden_scales(h_m, fp) == pytest.approx(high, rel=1e-13)
    assert wind.dryden_scales(10.0 * FT, fp) == pytest.approx(low, rel=1e-13)
    assert wind.dryden_scales(500.0 * FT, fp) == pytest.approx(_standard(500.0, 45.0), rel=1e-13)


@pytest.mark.fallback
def test_given_sigma_and_length_apply_to_all_three():
    assert wind.dryden_scales(40.0, _fp_sigma(0.8, 25.0)) == (25.0, 25.0, 25.0, 0.8, 0.8, 0.8)


# ---------------------------------------------------------------------------------------------
# the filters against the Dryden spectra

def _psd_per_hz(f_hz: np.ndarray, second_order: bool, sigma: float, length_m: float,
                v_mps: float) -> np.ndarray:
    """One-sided PSD per Hz of the Dryden filters driven by unit white noise:
    |H(j omega)|^2 (realism.md, per rad/s over 0..inf, integral sigma^2) times 2 pi."""
    tau = length_m / v_mps
    x = tau * 2.0 * math.pi * f_hz
    if second_order:  # H_v, H_w: sigma sqrt(L/(pi V)) (1 + sqrt(3) tau s)/(1 + tau s)^2
        h2 = sigma**2 * tau / math.pi * (1.0 + 3.0 * x**2) / (1.0 + x**2) ** 2
    else:  # H_u: sigma sqrt(2 L/(pi V)) / (1 + tau s)
        h2 = sigma**2 * 2.0 * tau / math.pi / (1.0 + x**2)
    return 2.0 * math.pi * h2


def _check_spectrum(out: np.ndarray, scales: tuple[float, ...], v_mps: float, dt: float,
                    nperseg: int) -> list[tuple[str, float, list[float]]]:
    """Each component's std / sigma and its mean PSD ratio (measured / model) over bands around
    its corner frequency V / (2 pi L), within the resolved frequencies: from 4 bins above 0 to
    fs / 20 (aliasing of the 1/f^2 tail below 1%)."""
    fs = 1.0 / dt
    f, pxx = signal.welch(out, fs=fs, nperseg=nperseg, axis=0)
    lo_ok, hi_ok = 4.0 * fs / nperseg, fs / 20.0
    figures = []
    for i, name in enumerate("uvw"):
        length, sigma = scales[i], scales[3 + i]
        ratio_std = float(out[:, i].std() / sigma)
        model = _psd_per_hz(f, i > 0, sigma, length, v_mps)
        corner = v_mps / (2.0 * math.pi * length)
        ratios = []
        for lo, hi in ((corner / 2, 2 * corner), (2 * corner, 20 * corner),
                       (20 * corner, 200 * corner)):
            band = (f >= max(lo, lo_ok)) & (f <= min(hi, hi_ok))
            if band.sum() >= 5:
                ratios.append(float(np.mean(pxx[band, i] / model[band])))
        assert len(ratios) >= 2, (name, corner)
        figures.append((name, ratio_std, ratios))
    return figures


def _assert_within(figures, tol: float) -> None:
    for name, ratio_std, ratios in figures:
        assert abs(ratio_std - 1.0) < tol, (name, ratio_std)
        for r in ratios:
            assert abs(r - 1.0) < tol, (name, ratios)


@needs_c
def test_long_c_run_matches_the_dryden_std_and_spectrum():
    """Issue 10, Must show: 2e6 steps at dt 0.01 s (5.6 h of flight), moderate at 50 m, 20 m/s:
    each component's std within 10% of sigma and its spectrum within 10% of the Dryden PSD."""
    rng = np.random.default_rng(20240610)
    fp, h_m, v_mps, dt = _fp_w20("moderate"), 50.0, 20.0, 0.01
    noise = rng.standard_normal((2_000_000, 3))
    out = C_SERIES(_stationary_work(rng), noise, h_m, v_mps, fp, dt)
    figures = _check_spectrum(out, _standard(h_m / FT, 30.0), v_mps, dt, 2**15)
    print(figures)
    _assert_within(figures, 0.10)


@pytest.mark.fallback
def test_python_run_matches_the_dryden_std_and_spectrum():
    """The reference on a shorter run: 2e5 steps of dt 0.01 s, sigma 1.2 m/s, L 5 m, V 8 m/s
    (corner 0.25 Hz, 3200 correlation times)."""
    rng = np.random.default_rng(7)
    fp, v_mps, dt = _fp_sigma(1.2, 5.0), 8.0, 0.01
    out = wind.turbulence_series(_stationary_work(rng), rng.standard_normal((200_000, 3)), 30.0,
                                 v_mps, fp, dt)
    figures = _check_spectrum(out, (5.0, 5.0, 5.0, 1.2, 1.2, 1.2), v_mps, dt, 2**12)
    print(figures)
    _assert_within(figures, 0.10)


@needs_c
def test_sampled_autocovariance_is_the_dryden_one_at_every_lag():
    """The discretisation is exact at the samples: a coarse step (a = V dt / L = 0.5) keeps the
    continuous autocovariances, sigma^2 exp(-k a) for u and sigma^2 (1 - k a / 2) exp(-k a) for
    v and w (the Fourier pair of |H_v|^2), where a small-step scheme would not."""
    rng = np.random.default_rng(3)
    sigma, length, v_mps, dt = 1.0, 2.0, 10.0, 0.1
    out = C_SERIES(_stationary_work(rng), rng.standard_normal((1_000_000, 3)), 10.0, v_mps,
                   _fp_sigma(sigma, length), dt)
    a = v_mps * dt / length
    for k in range(5):
        lagged = np.mean(out[: out.shape[0] - k] * out[k:], axis=0)
        expect_u = math.exp(-k * a)
        expect_vw = (1.0 - k * a / 2.0) * math.exp(-k * a)
        assert lagged == pytest.approx([expect_u, expect_vw, expect_vw], abs=0.006), k


# ---------------------------------------------------------------------------------------------
# determinism, the twins, changing airspeed and altitude

@pytest.mark.fallback
def test_same_seed_same_output_other_seed_other_output():
    def run(seed: int) -> np.ndarray:
        rng = np.random.default_rng(seed)
        return wind.turbulence_series(_stationary_work(rng), rng.standard_normal((500, 3)), 20.0,
                                      3.0, _fp_w20("light"), 0.001)

    assert np.array_equal(run(11), run(11))
    assert not np.array_equal(run(11), run(12))


@needs_c
def test_c_and_python_are_bit_identical():
    rng = np.random.default_rng(5)
    noise = rng.standard_normal((3000, 3))
    # constant h and V, both fp forms
    for fp in (_fp_w20("severe"), _fp_sigma(0.7, 12.0)):
        start = _stationary_work(rng)
        wc, wp = start.copy(), start.copy()
        c = C_SERIES(wc, noise, 42.0, 6.5, fp, 0.002)
        p = wind.turbulence_series(wp, noise, 42.0, 6.5, fp, 0.002)
        assert np.array_equal(c, p) and np.array_equal(wc, wp)
    # h and V changing at every step, across the clamps and the airspeed floor
    fp = _fp_w20("moderate")
    wc, wp = _stationary_work(rng), None
    wp = wc.copy()
    hs = np.concatenate([[0.0, -1.0, math.nan], rng.uniform(0.0, 400.0, 297)])
    vs = np.concatenate([[0.0, math.nan, 0.5], rng.uniform(0.0, 40.0, 297)])
    for k in range(300):
        n = np.ascontiguousarray(noise[k:k + 1])
        c = C_SERIES(wc, n, float(hs[k]), float(vs[k]), fp, 0.001)
        wind.turbulence_step(wp, *noise[k], float(hs[k]), float(vs[k]), fp, 0.001)
        assert np.array_equal(c[0], wp[TURB_OUT]) and np.array_equal(wc, wp), k


def _switching_run(series, rng, fp, segments, dt):
    """Segments of (h, V, steps) one after the other on the same filter state; the outputs
    divided by the sigma of their segment."""
    work, parts = _stationary_work(rng), []
    for h_m, v_mps, steps in segments:
        out = series(work, rng.standard_normal((steps, 3)), h_m, v_mps, fp, dt)
        assert np.all(np.isfinite(out))
        parts.append(out / np.array(wind.dryden_scales(h_m, fp)[3:]))
    return np.concatenate(parts)


@pytest.mark.fallback
def test_variance_stays_right_when_airspeed_and_altitude_jump():
    """V jumping every 200 steps over 0 (floored) .. 1e6 m/s and h over 1 .. 500 m: the
    normalised output keeps unit variance (the state's covariance stays the identity)."""
    rng = np.random.default_rng(9)
    speeds = [0.0, 30.0, 2.0, 1e6, 0.3, 12.0]
    heights = [1.0, 120.0, 7.0, 500.0, 40.0]
    segments = [(heights[k % 5], speeds[k % 6], 200) for k in range(1000)]
    series = C_SERIES or wind.turbulence_series
    y = _switching_run(series, rng, _fp_sigma(1.0, 3.0), segments, 0.01)
    assert y.std(axis=0) == pytest.approx([1.0, 1.0, 1.0], abs=0.03)
    y = _switching_run(series, rng, _fp_w20("moderate"), segments, 0.01)
    assert np.all(np.abs(y.std(axis=0) - 1.0) < 0.10)


@pytest.mark.fallback
def test_airspeed_floor_hover_is_one_mps():
    """Below V_MIN_MPS (1 m/s) the filters advance as at 1 m/s; above it V counts."""
    fp = _fp_sigma(1.0, 10.0)
    noise = np.random.default_rng(2).standard_normal((50, 3))

    def run(v: float) -> np.ndarray:
        return wind.turbulence_series(np.zeros(N_WORK), noise, 20.0, v, fp, 0.01)

    assert np.array_equal(run(0.0), run(1.0))
    assert np.array_equal(run(-3.0), run(1.0))
    assert not np.array_equal(run(1.5), run(1.0))
    # u at rest, one step: sigma sqrt(1 - exp(-2 V dt / L)) n0 with V = 1 m/s
    assert run(0.0)[0, 0] == pytest.approx(math.sqrt(1 - math.exp(-2 * 0.01 / 10.0)) * noise[0, 0],
                                           rel=1e-12)


# ---------------------------------------------------------------------------------------------
# 1-cosine gusts

def _wind(mean, *gusts):
    return SimpleNamespace(mean_mps=mean, gusts=tuple(
        SimpleNamespace(start_s=s, duration_s=d, peak_mps=p) for s, d, p in gusts))


@pytest.mark.fallback
def test_gust_shape():
    w = _wind((3.0, 0.0, -0.5), (10.0, 2.0, (4.0, -2.0, 1.0)))
    t = np.linspace(0.0, 20.0, 20001)  # 1 ms
    out = wind.gust_wind(t, w)
    assert out.shape == (t.size, 3)
    outside = (t < 10.0) | (t > 12.0)
    assert np.array_equal(out[outside], np.broadcast_to([3.0, 0.0, -0.5], out[outside].shape))
    peak = int(np.argmax(out[:, 0]))
    assert t[peak] == pytest.approx(11.0, abs=1e-9)  # t0 + d / 2
    assert out[peak] == pytest.approx([7.0, -2.0, 0.5], abs=1e-12)  # mean + peak
    # continuous: zero value at both ends and no jump between 1 ms samples bigger than the
    # largest slope (pi peak / d) times the step
    ends = wind.gust_wind(np.array([10.0, 12.0]), w)
    assert np.allclose(ends, [[3.0, 0.0, -0.5]] * 2, rtol=0.0, atol=1e-12)
    assert np.max(np.abs(np.diff(out[:, 0]))) <= math.pi * 4.0 / 2.0 * 1e-3 * (1 + 1e-9)
    # a quarter of the way: (peak / 2)(1 - cos(pi / 2)) = peak / 2
    assert wind.gust_wind(np.array([10.5]), w)[0] == pytest.approx([5.0, -1.0, 0.0], abs=1e-12)


@pytest.mark.fallback
def test_gusts_add_and_no_wind_is_zero():
    w = _wind((0.0, 0.0, 0.0), (1.0, 2.0, (2.0, 0.0, 0.0)), (1.5, 1.0, (0.0, 0.0, 3.0)),
              (1.5, 1.0, (1.0, 0.0, 0.0)))
    out = wind.gust_wind(np.array([0.0, 2.0, 5.0]), w)
    # at t = 2: the first at its middle (2.0), the two others at theirs (+1.0 x, 3.0 z)
    assert np.allclose(out, [[0, 0, 0], [3.0, 0, 3.0], [0, 0, 0]], rtol=0.0, atol=1e-12)
    assert np.array_equal(wind.gust_wind(np.arange(3.0), _wind((0.0, 0.0, 0.0))),
                          np.zeros((3, 3)))
    with pytest.raises(ValueError, match="duration_s"):
        wind.gust_wind(np.arange(3.0), _wind((0.0, 0.0, 0.0), (1.0, 0.0, (1.0, 0.0, 0.0))))


def test_the_along_wind_component_has_us_correlation_and_the_cross_wind_vs():
    """Issue 17: u along the mean wind. turbulence_series (C and Python) with flight_setup's
    direction of a mean wind at 120 deg: over 400 000 steps the
    correlation at a lag of L / V is exp(-1) along the wind (u's first-order form) and
    exp(-1) / 2 across it (v's second-order form), within 0.04 (about 3 standard errors); the
    two Python and C series are the same bits."""
    from slungcli.sim.flight_setup import flight_parameters

    heading = math.radians(120.0)
    along = np.array([math.cos(heading), math.sin(heading)])
    across = np.array([-math.sin(heading), math.cos(heading)])
    m = slung.scenario(3).with_values({"environment": {"wind": {
        "mean_mps": [*(5.0 * along), 0.0],
        "turbulence": {"model": "dryden", "sigma_mps": 1.0, "length_scale_m": 10.0}}}})
    fp = flight_parameters(m)
    v, dt, n = 5.0, 0.01, 400_000
    noise = np.random.default_rng(11).standard_normal((n, 3))
    out = (C_SERIES or wind.turbulence_series)(np.zeros(N_WORK), noise, 20.0, v, fp, dt)
    np.testing.assert_array_equal(
        wind.turbulence_series(np.zeros(N_WORK), noise[:2000], 20.0, v, fp, dt), out[:2000])
    lag = round(10.0 / v / dt)

    def correlation(x: np.ndarray) -> float:
        x = x - x.mean()
        return float(x[:-lag] @ x[lag:] / (x @ x))

    u, w_cross = out[:, :2] @ along, out[:, :2] @ across
    assert correlation(u) == pytest.approx(math.exp(-1.0), abs=0.04)
    assert correlation(w_cross) == pytest.approx(math.exp(-1.0) / 2.0, abs=0.04)
    np.testing.assert_allclose([u.std(), w_cross.std()], 1.0, atol=0.05)


@pytest.mark.fallback
def test_c_header_slots_are_flight_py_slots():
    """_cwind.h names sim/flight.py's slots under its own names: the numbers must agree."""
    header = (Path(wind.__file__).parent / "_cwind.h").read_text()
    slots = {name: int(value) for name, value in re.findall(r"(WIND_\w+) = (\d+)", header)}
    assert slots == {"WIND_FP_W20": flight.FP_TURB_W20, "WIND_FP_SIGMA": flight.FP_TURB_SIGMA,
                     "WIND_FP_LENGTH": flight.FP_TURB_LENGTH,
                     "WIND_FP_DIR_X": flight.FP_TURB_DIR_X, "WIND_FP_DIR_Y": flight.FP_TURB_DIR_Y,
                     "WIND_W_TURB0": flight.W_TURB.start,
                     "WIND_W_OUT0": flight.W_TURB_OUT.start}
    assert flight.W_TURB.stop - flight.W_TURB.start == 5
    assert flight.W_TURB_OUT.stop - flight.W_TURB_OUT.start == 3
