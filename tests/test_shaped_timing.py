"""The shaped timing (issue 18): the mission keys, the planned reference, `slung plan`, the log's
metadata, and the closed loop flown on scenario 3's path."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

import slungcli as slung
from slungcli.mission import MissionError
from slungcli.planning import shaping
from slungcli.planning.path import plan_path
from slungcli.sim.shaped_mode import resolved

FAST = {"reference.timing.speed_mps": 2.0, "reference.timing.max_accel_mps2": 1.0}


def _timing(profile: str, **keys) -> dict:
    return {"reference.timing.profile": profile, **FAST,
            **{f"reference.timing.{k}": v for k, v in keys.items()}}


@pytest.fixture(scope="module")
def s3():
    # the load starts at the path's start, so that only the reference moves it
    return slung.scenario(3).with_values({"initial_state.load_position_m": [0.0, 0.0, 0.0],
                                          "sim.duration_s": 40.0})


def test_default_shaper_and_mode_come_from_the_hover_check(s3):
    m = s3.with_values(_timing("shaped"))
    assert m.reference.timing.swing_mode is None  # the loader cannot run the hover check
    timing = resolved(m).reference.timing
    swing = slung.check(m).report.swing_mode
    assert timing.shaper == "zvd"
    assert timing.swing_mode.frequency_radps == swing.frequency_radps
    assert timing.swing_mode.damping_ratio == swing.damping_ratio
    assert timing.swing_mode.source == "hover check"
    assert 6.1 < swing.frequency_radps < 6.2 and 0.2 < swing.damping_ratio < 0.21
    # the resolved mission keeps the keys as written: a log's mission loads to the same plan
    doc = m.to_dict()["reference"]["timing"]
    assert doc == {"profile": "shaped", "speed_mps": 2.0, "max_accel_mps2": 1.0, "shaper": "zvd"}
    assert m.with_values({}) == m and resolved(m).digest() == m.digest()
    # the default duration: the smooth profile's and 60 s (the shaper's span inside the margin)
    smooth = s3.with_values(_timing("smooth"))
    fresh = slung.Mission.with_values(m, {"sim.duration_s": None})
    assert fresh.sim.duration_s == slung.plan(smooth).duration_s + 60.0


def test_given_keys_are_used_and_named(s3):
    m = s3.with_values(_timing("shaped", shaper="zv", swing_frequency_radps=5.0))
    mode = resolved(m).reference.timing.swing_mode
    assert (mode.frequency_radps, mode.frequency_from, mode.damping_from) == (
        5.0, "mission", "hover check")
    assert mode.source == "frequency: mission, damping: hover check"


def test_a_mode_no_shaper_fits_is_refused_when_planned(s3, tmp_path, call_slung):
    """EI has no positive impulses at a damping ratio near 0.7 and above: given as keys, the loader
    says so; from the hover check (a very damped swing), planning does, naming the key."""
    import yaml

    with pytest.raises(MissionError, match="no extra-insensitive") as info:
        s3.with_values(_timing("shaped", shaper="ei", swing_frequency_radps=6.0,
                               swing_damping_ratio=0.8))
    assert info.value.key == "reference.timing.shaper"
    damped = s3.with_values({**_timing("shaped", shaper="ei"), "controller.k_swing": -5.0})
    zeta = slung.check(damped).report.swing_mode.damping_ratio
    assert zeta > 0.9
    with pytest.raises(MissionError, match="no extra-insensitive"):
        slung.plan(damped)
    path = tmp_path / "damped.yaml"
    path.write_text(yaml.safe_dump(json.loads(damped.to_json())))
    code, _, err = call_slung("plan", path)
    assert code == 2 and "reference.timing.shaper" in err and err.count("\n") == 1, err


@pytest.mark.parametrize(("profile", "key", "value", "match"), [
    ("smooth", "shaper", "zv", "only the shaped profile"),
    ("constant-speed", "swing_frequency_radps", 6.0, "only the shaped profile"),
    ("shaped", "shaper", "zz", "not allowed"),
    ("shaped", "swing_damping_ratio", 0.95, "must be <= 0.9"),
    ("shaped", "swing_frequency_radps", 0.0, "must be"),
])
def test_bad_keys_name_the_key(s3, profile, key, value, match):
    values = _timing(profile, **{key: value})
    if profile == "constant-speed":
        values.pop("reference.timing.max_accel_mps2")
    with pytest.raises(MissionError, match=match) as info:
        s3.with_values(values)
    assert info.value.key == f"reference.timing.{key}"


def test_the_shaped_reference_is_the_smooth_one_convolved(s3):
    smooth = plan_path(s3.with_values(_timing("smooth")).reference)
    m = resolved(s3.with_values(_timing("shaped")))
    traj = plan_path(m.reference)
    sh = traj.shaper
    assert traj.base_duration_s == smooth.duration_s
    assert traj.duration_s == pytest.approx(smooth.duration_s + sh.damped_period_s, rel=1e-12)
    t = np.linspace(-1.0, traj.duration_s + 2.0, 4001)
    s, ds, _ = traj.s_of_t(t)
    expected = sum(a * smooth.s_of_t(t - ti)[0]
                   for a, ti in zip(sh.amplitudes, sh.times_s, strict=True))
    assert np.abs(s - expected).max() < 1e-12 * traj.length_s_m
    assert np.all(np.diff(s) >= 0) and np.all(ds >= 0)  # forward along the path only
    p, v, a = traj.evaluate(t)
    # on the path (the planned geometry of its own s) and at rest at the final point after
    on_path, _, _ = traj.geometry(s)
    assert np.array_equal(p, on_path)
    end = t >= traj.duration_s
    assert np.array_equal(p[end], np.broadcast_to(traj.final_m, p[end].shape))
    assert np.abs(v[end]).max() == 0.0 and np.abs(a[end]).max() == 0.0
    # the velocity is the position's derivative (the formula, not a second copy of it)
    h = 1e-5
    mid = np.linspace(0.5, traj.duration_s - 0.5, 50)
    fd = (traj.evaluate(mid + h)[0] - traj.evaluate(mid - h)[0]) / (2 * h)
    assert np.abs(fd - traj.evaluate(mid)[1]).max() < 1e-6


def test_slung_plan_shows_the_shaper(s3, tmp_path, call_slung):
    import yaml

    data = json.loads(s3.with_values(_timing("shaped", shaper="ei")).to_json())
    path = tmp_path / "shaped.yaml"
    path.write_text(yaml.safe_dump(data))
    code, out, err = call_slung("plan", path)
    assert code == 0, err
    assert "EI: 3 impulses" in out and "slung check" in out and "6.148 rad/s" in out
    code, out, err = call_slung("plan", path, "--json")
    doc = json.loads(out)
    assert doc["timing"]["shaper"]["name"] == "ei"
    assert doc["timing"]["shaper"]["source"] == "hover check"
    assert doc["duration_s"] == pytest.approx(
        doc["timing"]["smooth_duration_s"] + doc["timing"]["shaper"]["times_s"][-1])


def test_the_log_records_the_shaper(s3):
    run = slung.simulate(s3.with_values(_timing("shaped", shaper="zv")))
    md = run.metadata
    assert md["shaper"] == "zv" and md["shaper_source"] == "hover check"
    assert float(md["shaper_frequency_radps"]) == float(md["stability_swing_frequency_radps"])
    assert float(md["shaper_damping_ratio"]) == float(md["stability_swing_damping_ratio"])
    assert "shaper" not in slung.simulate(s3.with_values(_timing("smooth"))).metadata


# ---------------------------------------------------------------------------------------------
# Closed loop on scenario 3's path: the swing left after the reference ends


def _residual_deg(m) -> tuple[float, float]:
    """(largest swing angle after the reference ends, the reference's duration)."""
    run = slung.simulate(m)
    duration = slung.plan(m).duration_s
    return float(run.swing_angle_deg[run.t >= duration].max()), duration


def _tracking_mode(m):
    """slung check's least-damped mode: the load's position loop (0.99 rad/s, zeta 0.37)."""
    mode = slung.check(m).report.modes[0]
    assert mode.eigenvalue.imag != 0 and 0.9 < mode.frequency_radps < 1.1
    return mode


def test_closed_loop_swing_mode_shaping_at_a_fast_delivery(s3):
    """The closed loop's swing mode (6.15 rad/s) is what the default shapes. At 2 m/s and
    1 m/s^2 the smooth profile hardly excites it: the swing left after the reference is in the
    0.99 rad/s position mode, which this shaper leaves (the finding the issue's premise misses;
    see the report); at 8 m/s and 8 m/s^2, where it is excited, ZVD halves the residual."""
    smooth, t_smooth = _residual_deg(s3.with_values(_timing("smooth")))
    shaped, t_shaped = _residual_deg(s3.with_values(_timing("shaped")))
    period = shaping.damped_period_s(6.1483, 0.2047)
    assert t_shaped - t_smooth <= period * (1 + 1e-3)
    assert 0.8 * smooth < shaped < smooth
    fast = {"reference.timing.speed_mps": 8.0, "reference.timing.max_accel_mps2": 8.0}
    smooth8, _ = _residual_deg(s3.with_values({**_timing("smooth"), **fast}))
    shaped8, _ = _residual_deg(s3.with_values({**_timing("shaped"), **fast}))
    assert shaped8 <= 0.5 * smooth8


def test_closed_loop_shaping_the_mode_that_swings(s3):
    """The shaper on the mode that leaves the swing (slung check's 0.99 rad/s mode, as keys):
    the residual swing after the reference is at most 1/5 of smooth's (measured: 1/70), the
    duration one period of that mode longer; with the cable 10 % longer than the model the
    shaper was made for, ZVD's residual is at most half of ZV's."""
    mode = _tracking_mode(s3)
    keys = {"swing_frequency_radps": mode.frequency_radps,
            "swing_damping_ratio": mode.damping_ratio}
    smooth, t_smooth = _residual_deg(s3.with_values(_timing("smooth")))
    shaped, t_shaped = _residual_deg(s3.with_values(_timing("shaped", **keys)))
    assert shaped <= smooth / 5
    period = shaping.damped_period_s(mode.frequency_radps, mode.damping_ratio)
    assert t_shaped - t_smooth == pytest.approx(period, rel=1e-9)
    longer = {"vehicle.cable_length_m": 1.1 * s3.vehicle.cable_length_m}
    zv, _ = _residual_deg(s3.with_values({**_timing("shaped", shaper="zv", **keys), **longer}))
    zvd, _ = _residual_deg(s3.with_values({**_timing("shaped", shaper="zvd", **keys), **longer}))
    assert zvd <= 0.5 * zv
    assert math.isfinite(zv) and zv > 0
