"""Issue 17 B.3: turbulence where the frozen-field form does not hold is said, and u is along the
mean wind (the in-loop statistics along and across the wind: tests/test_flight_physics.py).

Dryden's forms are a frozen field swept past the vehicle at the airspeed V (Taylor's
hypothesis); they need sigma_u / V well below 1. At rest the airspeed is the mean wind's, so a
mission with turbulence and a mean wind below sigma_u gets a warning that names both numbers.
sigma_u is computed here from MIL-F-8785C's low-altitude formula (realism.md), not from slung.
"""

from __future__ import annotations

import pytest

import slungcli as slung
from slungcli.sim.flight import FP_TURB_DIR_X, FP_TURB_DIR_Y
from slungcli.sim.flight_setup import flight_parameters

L_CABLE = 0.65  # scenario 3's cable


def _sigma_u_moderate(h_m: float) -> float:
    h_ft = min(max(h_m / 0.3048, 10.0), 1000.0)
    return 0.1 * 30.0 * 1852.0 / 3600.0 / (0.177 + 0.000823 * h_ft) ** 0.4


def _hover(mean_mps, turbulence) -> slung.Mission:
    return slung.scenario(3).with_values({
        "reference": {"kind": "hover", "position_m": [0.0, 0.0, 20.0]},
        "initial_state": {"load_position_m": [0.0, 0.0, 20.0]},
        "environment": {"wind": {"mean_mps": list(mean_mps), "turbulence": turbulence}}})


def _turbulence_warnings(m: slung.Mission) -> list[str]:
    return [w for w in m.warnings if w.startswith("environment.wind.turbulence")]


def test_moderate_turbulence_at_hover_in_still_air_is_warned_with_its_sigma_over_v():
    """Still air, moderate turbulence, the quadrotor 20.65 m up: sigma_u = 2.8 m/s, V at the
    1 m/s floor: one warning, saying sigma_u / V and the wind that would make it 1."""
    m = _hover((0.0, 0.0, 0.0), {"model": "dryden", "intensity": "moderate"})
    (warning,) = _turbulence_warnings(m)
    sigma_u = _sigma_u_moderate(20.0 + L_CABLE)
    assert f"sigma_u / V = {sigma_u:.3g} at V = 1 m/s" in warning
    assert f"at least {sigma_u:.3g} m/s" in warning
    assert "frozen turbulence does not hold" in warning


@pytest.mark.parametrize(("mean", "sigma", "warned"), [
    ((4.0, 3.0, 0.0), 5.1, True),  # 5 m/s of mean wind against sigma_u 5.1 m/s
    ((4.0, 3.0, 0.0), 4.9, False),
    ((0.6, 0.8, 0.0), 0.5, False),  # 1 m/s
    ((0.3, 0.4, 0.0), 0.1, True),  # 0.5 m/s: the filters would run at the 1 m/s floor
])
def test_the_floor_is_a_mean_wind_of_sigma_u_and_at_least_1_mps(mean, sigma, warned):
    """With sigma_mps given: warned iff the mean wind's speed (the airspeed at rest) is below
    sigma_u (sigma_u / V < 1), or below the filters' 1 m/s floor."""
    m = _hover(mean, {"model": "dryden", "sigma_mps": sigma, "length_scale_m": 50.0})
    assert bool(_turbulence_warnings(m)) == warned


def test_no_turbulence_no_warning():
    m = _hover((0.0, 0.0, 0.0), None)
    assert _turbulence_warnings(m) == []


@pytest.mark.parametrize(("mean", "direction"), [
    ((3.0, 4.0, 1.0), (0.6, 0.8)), ((-2.0, 0.0, 0.0), (-1.0, 0.0)), ((0.0, 0.0, 2.0), (0.0, 0.0)),
])
def test_u_is_laid_along_the_mean_winds_horizontal_direction(mean, direction):
    """flight_parameters: the unit horizontal direction of the mean wind ((0, 0): along x)."""
    fp = flight_parameters(_hover(mean, {"model": "dryden", "intensity": "light"}))
    assert (fp[FP_TURB_DIR_X], fp[FP_TURB_DIR_Y]) == pytest.approx(direction, abs=1e-15)
