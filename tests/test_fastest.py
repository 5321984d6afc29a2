"""`slung plan --fastest` and `slungcli.fastest` (issue 18): the written mission flown meets every
limit, and the same mission 3 % shorter breaks the binding one."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
import yaml

import slungcli as slung
from slungcli.sweep import fastest as search
from slungcli.sweep.fastest_outputs import written_mission_yaml

S3_LIMITS = ("swing.peak_deg=8", "tracking.after_path_max_m=0.1")


def _shorter(m: slung.Mission, fraction: float) -> slung.Mission:
    """`m` with its reference's duration `fraction` shorter, the shape and the time after the
    path kept (the search's own scaling, computed here from the plan, not from its code)."""
    timing = m.reference.timing
    duration = slung.plan(m).duration_s
    after = m.sim.duration_s - duration
    span = duration - slung.plan(m.with_values({"reference.timing.profile": "smooth",
                                                **_shaper_off(m)})).duration_s
    # smooth part scales with c; a shaper's span stays
    c = ((1 - fraction) * duration - span) / (duration - span)
    out = m.with_values({"reference.timing.speed_mps": timing.speed_mps / c,
                         "reference.timing.max_accel_mps2": timing.max_accel_mps2 / c**2})
    assert slung.plan(out).duration_s == pytest.approx((1 - fraction) * duration, rel=1e-6)
    return out.with_values({"sim.duration_s": slung.plan(out).duration_s + after})


def _shaper_off(m: slung.Mission) -> dict:
    return {f"reference.timing.{k}": None
            for k in ("shaper", "swing_frequency_radps", "swing_damping_ratio")}


def _metrics(m: slung.Mission, seed: int, names) -> tuple[str, dict]:
    run = slung.simulate(m.with_values({"sim.seed": seed}))
    analysis = slung.analyze(run)  # through the log, as `slung analyze` of the file
    return run.status, {n: analysis.metrics[n] for n in names}


def test_scenario3_fastest_meets_the_limits_and_3_percent_shorter_does_not(
        call_slung, tmp_path: Path):
    out = tmp_path / "fast.yaml"
    code, stdout, err = call_slung("plan", "--scenario", "3", "--fastest",
                                   *(a for lim in S3_LIMITS for a in ("--limit", lim)),
                                   "-o", out, "--json")
    assert code == 0, err
    doc = json.loads(stdout)
    assert doc["met"] is True and doc["binding"] in {"swing.peak_deg <= 8",
                                                     "tracking.after_path_max_m <= 0.1"}
    chosen = doc["chosen"]
    # the bracket closed to 1 % of the duration, the failing side just faster
    assert doc["faster"]["duration_s"] >= 0.99 * chosen["duration_s"]
    assert doc["faster"]["passed"] is False
    # the shaped timing beats the smooth one here (12.8 s against 16.3 s)
    assert chosen["profile"] == "shaped"
    assert doc["best_by_profile"]["smooth"]["duration_s"] > chosen["duration_s"]
    # the written mission, flown by `slung sim`, meets every limit
    log = tmp_path / "fast.mcap"
    code, _, err = call_slung("sim", out, "-o", log)
    assert code == 0, err
    code, _, err = call_slung("analyze", log, "--max", "swing.peak_deg=8",
                              "--max", "tracking.after_path_max_m=0.1")
    assert code == 0, err
    written = slung.load_mission(out)
    assert slung.plan(written).duration_s == pytest.approx(chosen["duration_s"], rel=1e-12)
    timing = written.reference.timing
    assert timing.profile == "shaped" and timing.swing_frequency_radps is not None
    # 3 % shorter breaks the binding limit
    metric, _, value = doc["binding"].partition(" <= ")
    status, values = _metrics(_shorter(written, 0.03), written.sim.seed, [metric])
    assert status == "ok" and values[metric] > float(value)


def test_delivery_with_wind_and_seeds():
    """missions/delivery.yaml (rotors, drag, 5 m/s wind and Dryden turbulence, sensor noise and
    delay): every seed's run meets the limit at the found timing; 3 % shorter, one does not."""
    m = slung.load_mission(Path(__file__).parents[1] / "missions" / "delivery.yaml")
    chosen, report = slung.fastest(m, ["tension.max_n=12"], profile="smooth", seeds="1-2")
    assert report.met and report.binding == "tension.max_n <= 12"
    assert report.seeds == (1, 2)
    assert report.faster.duration_s >= 0.99 * report.chosen.duration_s
    assert report.chosen.duration_s < slung.plan(m).duration_s  # faster than the mission's
    for seed in (1, 2):
        status, values = _metrics(chosen, seed, ["tension.max_n"])
        assert status == "ok" and values["tension.max_n"] <= 12
    broken = [_metrics(_shorter(chosen, 0.03), seed, ["tension.max_n"])[1]["tension.max_n"]
              for seed in (1, 2)]
    assert max(broken) > 12


def test_no_timing_meets_the_limits_exit_1(call_slung):
    """Scenario 3's load starts 2.2 m off the path: its 6.5 deg swing peak is the start's, so
    no timing keeps it under 5 deg; the closest candidate and the failing metric are given."""
    code, out, err = call_slung("plan", "--scenario", "3", "--fastest", "--limit",
                                "swing.peak_deg=5", "--profile", "smooth", "-j", "1")
    assert code == 1, err
    assert "NO timing" in out and "fails: swing.peak_deg <= 5" in out


@pytest.mark.parametrize(("args", "match"), [
    (("--limit", "swing.peek_deg=5"), "swing.peak_deg"),
    (("--limit", "swing.peak_deg"), "expected METRIC=VALUE"),
    (("--limit", "swing.peak_deg=abc"), "is not a number"),
    (("--limit", "swing.peak_deg=5", "--seeds", "3-1"), "--seeds"),
    (("--limit", "swing.peak_deg=5", "--profile", "fast"), "--profile"),
    (("--limit", "swing.peak_deg=5", "-o", "fast.csv"), "must end in .yaml"),
    (("--limit", "swing.peak_deg=5", "-j", "0"), "-j 0"),
])
def test_bad_input_exits_2(call_slung, args, match):
    code, _, err = call_slung("plan", "--scenario", "3", "--fastest", *args)
    assert code == 2 and match in err and err.count("\n") == 1, err


def test_options_need_fastest(call_slung):
    code, _, err = call_slung("plan", "--scenario", "3", "--limit", "swing.peak_deg=5")
    assert code == 2 and "--limit goes with --fastest" in err, err


def test_limits_take_the_metrics_bound():
    limits = search.parse_limits(["tension.min_n=0.5", "swing.peak_deg=5", "thrust.max_n>=3"])
    assert [(x.metric, x.bound) for x in limits] == [
        ("tension.min_n", "min"), ("swing.peak_deg", "max"), ("thrust.max_n", "min")]
    assert limits[0].margin(0.6) == pytest.approx(0.2) and limits[1].margin(6.0) < 0
    assert search.parse_seeds("0-3,8") == (0, 1, 2, 3, 8)


def test_written_mission_is_the_candidate(tmp_path: Path):
    """-o's YAML loads to the mission the search flew (the same digest)."""
    m = slung.scenario(3)
    chosen, report = slung.fastest(m, {"tracking.after_path_max_m": {"max": 0.2}},
                                   profile="smooth")
    text = written_mission_yaml(chosen, report)
    assert text.startswith("# slung plan --fastest: smooth timing")
    path = tmp_path / "w.yaml"
    path.write_text(text)
    assert slung.load_mission(path).digest() == chosen.digest()
    assert yaml.safe_load(text)["reference"]["timing"]["profile"] == "smooth"


def test_shipped_fast_delivery_is_the_fastest_shaped_timing_within_5_deg(run_slung,
                                                                          tmp_path: Path):
    """missions/fast-delivery.yaml: its shaped timing flown by the real commands keeps the
    swing within 5 deg and passes its criteria; 3 % shorter, the swing goes past 5 deg."""
    path = Path(__file__).parents[1] / "missions" / "fast-delivery.yaml"
    code, _, err = run_slung("sim", path, "-o", tmp_path / "fd.mcap", "--quiet")
    assert code == 0, err
    code, out, err = run_slung("analyze", tmp_path / "fd.mcap")
    assert code == 0 and "PASS" in out, out[-2000:] + err
    m = slung.load_mission(path)
    assert m.reference.timing.profile == "shaped" and m.reference.timing.shaper == "zvd"
    # the mode written out is the hover check's (slung check at the final point)
    swing = slung.check(m).report.swing_mode
    assert m.reference.timing.swing_frequency_radps == swing.frequency_radps
    assert m.reference.timing.swing_damping_ratio == swing.damping_ratio
    status, values = _metrics(_shorter(m, 0.03), m.sim.seed, ["swing.peak_deg"])
    assert status == "ok" and values["swing.peak_deg"] > 5.0
    assert slung.plan(m).duration_s < 180.28 / 10  # the paper's constant-speed plan: 180.28 s
