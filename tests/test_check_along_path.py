"""`slung check --along-path` (issue 18): the closed loop linearised at samples of the planned
reference, frozen at its velocity and acceleration, about its trim."""

from __future__ import annotations

import json

import numpy as np
import pytest

import slungcli as slung
from slungcli.sim import stability, stability_path

FAST = {"reference.timing.profile": "smooth", "reference.timing.speed_mps": 8.0,
        "reference.timing.max_accel_mps2": 8.0}


@pytest.fixture(scope="module")
def fast():
    return slung.scenario(3).with_values(FAST)


def test_at_rest_it_is_the_hover_check(fast):
    """The path's ends (v = a = 0 at the final point) are the hover check's linearisation."""
    report = stability_path.check_along_path(fast, 3)
    hover = stability.check_hover(fast)
    end = report.points[-1]
    assert end.speed_mps == 0.0 and end.accel_mps2 == 0.0
    assert end.max_real_part == pytest.approx(hover.max_real_part, abs=1e-7)
    assert end.swing_mode.frequency_radps == pytest.approx(hover.swing_mode.frequency_radps,
                                                           abs=1e-7)
    assert end.swing_mode.damping_ratio == pytest.approx(hover.swing_mode.damping_ratio, abs=1e-7)


def test_the_trim_is_the_loads_own_equilibrium(fast):
    """Only gravity and the cable act on the load, so at the trim of an acceleration a the cable
    hangs exactly along -(a + g e3): a physical fact the trim search does not assume (it starts
    there, and the tilted vehicle and the controller's errors are what it solves for)."""
    from slungcli.planning.path import plan_path

    traj = plan_path(fast.reference)
    g = fast.vehicle.gravity_mps2
    for t in (0.6, 1.5, 2.4, 4.0):
        p, v, a = traj.evaluate(np.array([t]))
        ref = np.concatenate([p[0], v[0], a[0]])
        f = stability_path.frozen_loop(fast, ref)
        d = stability_path._trim(f, ref, g)
        assert np.abs(f(d)).max() < stability_path.TRIM_TOLERANCE
        x = stability_path._state(ref, d)
        lift = a[0] + np.array([0.0, 0.0, g])
        assert np.abs(x[6:9] + lift / np.linalg.norm(lift)).max() < 1e-7
        assert np.linalg.norm(lift) > g * 0.05 and np.degrees(np.arccos(-x[8])) > 1.0


def test_a_loop_stable_at_hover_unstable_along_a_fast_path(fast, call_slung, tmp_path):
    """k_rate 3.05 is inside the hover check's stable range (up to 3.13) but the attitude loop
    tilted at 8 m/s^2 is not: the check warns with the spans and exits 1."""
    import yaml

    m = fast.with_values({"controller.k_rate": 3.05})
    assert stability.check_hover(m).stable
    report = stability_path.check_along_path(m, 13)
    assert not report.stable and len(report.unstable_spans_s) == 2
    path = tmp_path / "fast.yaml"
    path.write_text(yaml.safe_dump(json.loads(m.to_json())))
    code, out, err = call_slung("check", path, "--along-path", "--samples", 13, "--plot",
                                tmp_path / "along.png")
    assert code == 1, err
    assert out.count("warning: the frozen-time linearisation is unstable at t =") == 2
    assert "verdict: UNSTABLE along the path" in out
    assert (tmp_path / "along.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    code, out, err = call_slung("check", path, "--along-path", "--samples", 13, "--json")
    doc = json.loads(out)
    assert code == 1 and doc["stable"] is False and len(doc["points"]) == 13
    assert len(doc["unstable_spans_s"]) == 2 and "unstable" in err


@pytest.mark.parametrize(("args", "match"), [
    (("--samples", "1"), "--samples: must be 2"),
    (("--plot", "x.svg"), "--plot must end in .png"),
])
def test_bad_options_exit_2(call_slung, args, match):
    code, _out, err = call_slung("check", "--scenario", "3", "--along-path", *args)
    assert code == 2 and match in err and err.count("\n") == 1, err


def test_needs_a_path_and_the_flag(call_slung):
    code, _, err = call_slung("check", "--scenario", "1", "--along-path")
    assert code == 2 and "no planned path" in err, err
    code, _, err = call_slung("check", "--scenario", "3", "--samples", "5")
    assert code == 2 and "go with --along-path" in err, err
