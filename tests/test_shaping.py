"""Input shapers (issue 18) against their closed forms and an oscillator they do not share code
with: a second-order mode's exact step response, superposed over the shaper's impulses."""

from __future__ import annotations

import math

import numpy as np
import pytest

from slungcli.planning import shaping

W = 6.15  # scenario 3's closed-loop swing mode, rad/s


def _step_response(t: np.ndarray, w: float, zeta: float) -> tuple[np.ndarray, np.ndarray]:
    """x'' + 2 zeta w x' + w^2 x = w^2 u for a unit step u at t = 0: x and x' (closed form)."""
    wd = w * math.sqrt(1.0 - zeta * zeta)
    tp = np.clip(t, 0.0, None)
    decay = np.exp(-zeta * w * tp)
    x = 1.0 - decay * (np.cos(wd * tp) + zeta / math.sqrt(1.0 - zeta * zeta) * np.sin(wd * tp))
    v = w / math.sqrt(1.0 - zeta * zeta) * decay * np.sin(wd * tp)
    return np.where(t >= 0, x, 0.0), np.where(t >= 0, v, 0.0)


def _oscillator_residual(sh: shaping.Shaper, w: float, zeta: float) -> float:
    """The mode's oscillation left after the shaped step (sum of A_i x(t - t_i)), as a fraction
    of what an unshaped step at the last impulse's time t_N leaves (Singer and Seering's
    normalisation: both commands complete at t_N): e = x - 1 is C e^{-zeta w t} cos(w_d t +
    phi) after t_N, with the amplitude sqrt(e^2 + ((e' + zeta w e) / w_d)^2)."""
    wd = w * math.sqrt(1.0 - zeta * zeta)
    t = np.array([sh.times_s[-1] + 0.37, sh.times_s[-1] + 1.1])
    x = np.zeros_like(t)
    v = np.zeros_like(t)
    for a, ti in zip(sh.amplitudes, sh.times_s, strict=True):
        xi, vi = _step_response(t - ti, w, zeta)
        x += a * xi
        v += a * vi
    e = x - 1.0
    shaped = np.sqrt(e**2 + ((v + zeta * w * e) / wd) ** 2)
    x0, v0 = _step_response(t - sh.times_s[-1], w, zeta)
    e0 = x0 - 1.0
    unshaped = np.sqrt(e0**2 + ((v0 + zeta * w * e0) / wd) ** 2)
    ratio = shaped / unshaped
    assert abs(ratio[0] - ratio[1]) < 1e-9  # a free damped oscillation: the ratio is constant
    return float(ratio[0])


@pytest.mark.parametrize("name", shaping.SHAPERS)
@pytest.mark.parametrize("zeta", [0.0, 0.05, 0.205, 0.4])
def test_amplitudes_sum_to_one_and_are_positive(name, zeta):
    sh = shaping.design(name, W, zeta)
    assert abs(sum(sh.amplitudes) - 1.0) < 1e-12
    assert all(a > 0 for a in sh.amplitudes)
    assert sh.times_s[0] == 0.0 and all(np.diff(sh.times_s) > 0)


@pytest.mark.parametrize("name", ["zv", "zvd"])
@pytest.mark.parametrize("zeta", [0.0, 0.205])
def test_zero_residual_at_the_design_mode(name, zeta):
    sh = shaping.design(name, W, zeta)
    assert _oscillator_residual(sh, W, zeta) < 1e-12
    # and a mode the shaper was not designed for is not cancelled: the test can fail
    assert _oscillator_residual(sh, 0.8 * W, zeta) > 1e-3


def test_closed_forms_and_spans():
    zeta = 0.205
    k = math.exp(-zeta * math.pi / math.sqrt(1 - zeta**2))
    td = 2 * math.pi / (W * math.sqrt(1 - zeta**2))
    zv = shaping.zv(W, zeta)
    assert zv.amplitudes == pytest.approx((1 / (1 + k), k / (1 + k)), abs=1e-15)
    assert zv.span_s == pytest.approx(td / 2, rel=1e-15)
    zvd = shaping.zvd(W, zeta)
    assert zvd.amplitudes == pytest.approx(
        (1 / (1 + k) ** 2, 2 * k / (1 + k) ** 2, k * k / (1 + k) ** 2), abs=1e-15)
    assert zvd.span_s == pytest.approx(td, rel=1e-15)
    v = shaping.EI_TOLERANCE
    ei0 = shaping.ei(W, 0.0)
    assert ei0.amplitudes == pytest.approx(((1 + v) / 4, (1 - v) / 2, (1 + v) / 4), abs=1e-15)
    assert ei0.times_s == pytest.approx((0.0, math.pi / W, 2 * math.pi / W), rel=1e-15)


@pytest.mark.parametrize("zeta", [0.0, 0.05, 0.205, 0.4])
def test_ei_meets_its_conditions(zeta):
    """EI: the tolerance at the design mode, a maximum there, and two zeros either side (found
    here by bisection on the oscillator, not from the solver's own unknowns)."""
    sh = shaping.ei(W, zeta)
    assert abs(_oscillator_residual(sh, W, zeta) - shaping.EI_TOLERANCE) < 1e-11
    h = 1e-4
    assert _oscillator_residual(sh, W * (1 + h), zeta) < shaping.EI_TOLERANCE
    assert _oscillator_residual(sh, W * (1 - h), zeta) < shaping.EI_TOLERANCE
    grid = np.linspace(0.6, 1.4, 161)
    curve = np.array([_oscillator_residual(sh, W * r, zeta) for r in grid])
    minima = [i for i in range(1, len(grid) - 1) if curve[i] <= curve[i - 1]
              and curve[i] <= curve[i + 1]]
    assert len(minima) == 2 and grid[minima[0]] < 1.0 < grid[minima[1]]
    assert all(curve[i] < 2e-3 for i in minima)  # zeros, to the grid's resolution
    # over +-10 %: no more than the tolerance (the band EI is made for)
    band = np.array([_oscillator_residual(sh, W * r, zeta) for r in np.linspace(0.9, 1.1, 41)])
    assert band.max() <= shaping.EI_TOLERANCE + 1e-12


def test_sensitivity_at_ten_percent_matches_the_textbook():
    """Singer and Seering 1990: at a 10 % frequency error an undamped mode keeps 15.6 % (ZV) and
    2.4 % (ZVD) of the unshaped residual; cos(0.45 pi) and its square exactly."""
    c = math.cos(0.45 * math.pi)
    for name, expected in (("zv", c), ("zvd", c * c)):
        sh = shaping.design(name, W, 0.0)
        curve = shaping.sensitivity(sh, np.array([0.9, 1.1]))
        assert curve == pytest.approx([expected, expected], abs=1e-12)
        assert round(100 * curve[0], 1) == {"zv": 15.6, "zvd": 2.4}[name]
        for r in (0.9, 1.1):
            assert _oscillator_residual(sh, r * W, 0.0) == pytest.approx(expected, abs=1e-10)


@pytest.mark.parametrize("name", shaping.SHAPERS)
def test_sensitivity_curve_is_the_oscillators(name):
    """The residual formula against the superposed step responses, damped, off design."""
    sh = shaping.design(name, W, 0.205)
    for r in (0.7, 0.95, 1.2):
        assert shaping.residual(sh, r * W)[0] == pytest.approx(
            _oscillator_residual(sh, r * W, 0.205), abs=1e-10)


def test_bad_modes_are_refused():
    with pytest.raises(ValueError, match="damping ratio"):
        shaping.zvd(W, 1.0)
    with pytest.raises(ValueError, match="positive frequency"):
        shaping.zv(0.0)
    with pytest.raises(ValueError, match="unknown shaper"):
        shaping.design("zvdd", W)
    with pytest.raises(ValueError, match="no extra-insensitive"):
        shaping.ei(W, 0.8)
