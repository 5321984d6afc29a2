"""The real-flight metrics and figures (issue 10), on tests/synthetic_runs.real_flight_record:
its docstring places every slack, snap, saturation, gust and sensor error by hand, and the
expected values below are worked out from those numbers."""

from __future__ import annotations

import dataclasses
import io
import json

import numpy as np
import pytest

from slungcli.analysis.criteria import parse_criteria
from slungcli.analysis.figures.flight import slack_intervals_s
from slungcli.analysis.figures.run import FIGURES, render_plots
from slungcli.analysis.metrics import METRICS, metric_info
from slungcli.analysis.run_metrics import analyze_record, compute_metrics
from slungcli.analysis.verdict import evaluate
from slungcli.log.reader import read_run
from slungcli.log.writer import encode_run
from tests.synthetic_runs import grid, loggable, make_record, real_flight_record

NEW = ("cable.slack_count", "cable.slack_time_s", "cable.max_snap_impulse_ns",
       "cable.energy_lost_j", "motors.saturation_time_s", "motors.max_speed_fraction",
       "wind.max_speed_mps", "sensors.max_estimate_error_m")
# By hand from the record's docstring:
EXPECTED = {
    "cable.slack_count": 4,  # starts at samples 201 and 601, two bounces at 800
    "cable.slack_time_s": 50 * 0.01 + 20 * 0.01 + 0.004,  # 0.704 s
    "cable.max_snap_impulse_ns": 0.45,  # of 0.3, 0.12, 0.45
    "cable.energy_lost_j": 0.05 + 0.01 + 0.03,  # 0.09 J
    "motors.saturation_time_s": 10 * 0.01 + 0.004,  # 0.104 s
    "motors.max_speed_fraction": 1350.0 / 1500.0,  # 0.9
    "wind.max_speed_mps": 6.0,  # |(0, 0, -6)| at the load beats |(3, 4, 0)| = 5
    "sensors.max_estimate_error_m": 0.005,  # |(0.003, 0.004, 0)|
}


def test_the_metrics_have_the_values_worked_out_by_hand() -> None:
    m = compute_metrics(real_flight_record())
    for name, value in EXPECTED.items():
        assert m[name] == pytest.approx(value, rel=1e-12, abs=1e-15), name
    assert type(m["cable.slack_count"]) is int


def test_the_metrics_are_the_same_after_the_log() -> None:
    record = real_flight_record()
    back = read_run(io.BytesIO(encode_run(loggable(record))))
    m = compute_metrics(back)
    for name, value in EXPECTED.items():
        assert m[name] == pytest.approx(value, rel=1e-9, abs=1e-12), name


def test_registered_with_units_headings_and_before_effort() -> None:
    names = [x.name for x in METRICS]
    for name in NEW:
        info = metric_info(name)
        assert info is not None and info.description and info.undefined_when, name
    assert {metric_info(n).unit for n in NEW} == {"", "s", "N s", "J", "m/s", "m"}
    assert names[-1] == "effort.thrust_impulse_ns"
    m = compute_metrics(real_flight_record())
    assert list(m)[-1] == "effort.thrust_impulse_ns"
    json.dumps(m, allow_nan=False)


@pytest.mark.parametrize(("feature", "metrics", "words"), [
    ("hybrid_cable", NEW[:4], "the cable is not the hybrid model"),
    ("motors", NEW[4:6], "no rotors in the mission"),
    ("wind", NEW[6:7], "no wind in the mission"),
    ("measured", NEW[7:], "no sensors in the mission"),
])
def test_a_feature_that_is_off_gives_n_a_and_a_criterion_on_it_fails(
        feature: str, metrics: tuple[str, ...], words: str) -> None:
    others = tuple(f for f in ("hybrid_cable", "motors", "wind", "measured") if f != feature)
    result = analyze_record(real_flight_record(others))
    for name in metrics:
        assert result.values[name] is None
        assert words in result.reasons[name]
    for name in set(NEW) - set(metrics):
        assert result.values[name] is not None, name
    criteria = parse_criteria({name: {"max": 1e9} for name in metrics})
    verdict = evaluate(result.values, criteria, {"status": "ok"}, result.reasons,
                       defaults=False)
    assert not verdict.passed and verdict.results[0].passed  # the status passes
    assert len(verdict.results) == 1 + len(metrics)
    for r in verdict.results[1:]:
        assert not r.passed and words in r.message and "is not defined for this run" in r.message


def test_a_plain_run_has_all_of_them_n_a_with_reasons() -> None:
    result = analyze_record(make_record(grid(2.0)))
    for name in NEW:
        assert result.values[name] is None and result.reasons[name], name


def test_motors_without_a_speed_limit_in_the_mission() -> None:
    record = real_flight_record(("motors",))
    mission = json.loads(record.mission_json)
    del mission["vehicle"]["rotors"]
    result = analyze_record(dataclasses.replace(record, mission_json=json.dumps(mission)))
    assert result.values["motors.saturation_time_s"] == pytest.approx(0.104, rel=1e-12)
    assert result.values["motors.max_speed_fraction"] is None
    assert "max_speed_radps" in result.reasons["motors.max_speed_fraction"]


@pytest.mark.parametrize(("status", "passed"), [("ok", True), ("crashed", False)])
def test_a_crashed_run_fails_run_status(status: str, passed: bool) -> None:
    result = analyze_record(real_flight_record())
    verdict = evaluate(result.values, {}, {"status": status}, result.reasons, defaults=False)
    assert verdict.results[0].name == "run.status"
    assert verdict.results[0].passed is passed
    assert verdict.passed is passed
    if not passed:
        assert "crashed" in verdict.results[0].message


def test_slack_intervals_from_the_hybrid_cable() -> None:
    intervals = slack_intervals_s(real_flight_record(("hybrid_cable",)))
    # [t(201) - 0.01, t(250) + slack of sample 251 (0)], [6.0, 6.2], the bounces before 8.0
    np.testing.assert_allclose(np.array(intervals), [[2.0, 2.5], [6.0, 6.2], [7.996, 8.0]],
                               atol=1e-12)


def test_figures_only_for_the_features_that_are_on() -> None:
    record = real_flight_record()
    pngs = render_plots(record, compute_metrics(record))
    assert list(pngs) == [f"{f}.png" for f in (*FIGURES, "motors", "wind")]
    assert all(data.startswith(b"\x89PNG") for data in pngs.values())
    motors_only = real_flight_record(("motors",))
    assert list(render_plots(motors_only, compute_metrics(motors_only)))[-1] == "motors.png"
    plain = make_record(grid(2.0))
    assert list(render_plots(plain, compute_metrics(plain))) == [f"{f}.png" for f in FIGURES]


def test_the_table_leaves_out_features_the_run_does_not_have_unless_asked() -> None:
    from rich.console import Console

    from slungcli.analysis.criteria import Limit
    from slungcli.analysis.tables import metrics_table
    from slungcli.analysis.verdict import evaluate

    metrics = {"swing.peak_deg": 12.0, "motors.saturation_time_s": None,
               "wind.max_speed_mps": None, "cable.slack_count": 2}

    def text(verdict=None) -> str:
        console = Console(width=200, record=True)
        console.print(metrics_table(metrics, verdict))
        return console.export_text()

    plain = text()
    assert "swing.peak_deg" in plain and "cable.slack_count" in plain
    assert "motors." not in plain and "wind." not in plain and "Motors" not in plain
    asked = text(evaluate(metrics, {"motors.saturation_time_s":
                                    Limit("motors.saturation_time_s", None, 1.0)}))
    assert "motors.saturation_time_s" in asked and "FAIL" in asked
