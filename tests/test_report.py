"""Criteria parsing and merging, the verdict, and the table / JSON / JUnit / comparison outputs."""

from __future__ import annotations

import io
import json
import math
import xml.etree.ElementTree as ET

import pytest
from rich.console import Console
from synthetic_runs import mission_json, waypoint_run

from slungcli.analysis.criteria import (
    DEFAULT_LIMITS,
    STATUS_CRITERION,
    CriteriaError,
    Limit,
    criteria_from_mission,
    merge_criteria,
    parse_criteria,
    parse_criteria_yaml,
    parse_limit_options,
)
from slungcli.analysis.documents import (
    analysis_document,
    junit_report,
    junit_xml,
    run_document,
    to_json,
)
from slungcli.analysis.metrics import METRICS
from slungcli.analysis.params import AnalysisParams, params_from_mission
from slungcli.analysis.run_metrics import compute_metrics
from slungcli.analysis.tables import (
    comparison_table,
    metrics_table,
    mission_diff_table,
    mission_differences,
    render_report,
)
from slungcli.analysis.verdict import evaluate, verdict_line

METRICS_OK = {"tracking.final_m": 0.004, "swing.settling_time_s": 3.2, "tension.min_n": 0.5,
              "swing.damping_ratio": None, "tension.slack_count": 0}
META = {"mission": "scenario-2", "version": "0.1.0", "status": "ok"}


def render(renderable) -> str:
    console = Console(file=io.StringIO(), width=140, color_system=None)
    console.print(renderable)
    return console.file.getvalue()


# ---------------------------------------------------------------------------------------------
# Parsing


def test_parse_criteria_mapping_form():
    c = parse_criteria({"tracking.final_m": {"max": 0.01},
                        "thrust.max_to_hover": {"min": 1, "max": 2.5}}, "mission")
    assert c["tracking.final_m"] == Limit("tracking.final_m", None, 0.01, "", "mission")
    assert c["thrust.max_to_hover"].min == 1.0 and c["thrust.max_to_hover"].max == 2.5
    assert parse_criteria(None) == {} and parse_criteria({}) == {}
    assert "tracking.waypoint_2_arrival_s" in parse_criteria(
        {"tracking.waypoint_2_arrival_s": {"max": 30}})


def test_unknown_metric_names_the_nearest_not_fifty():
    """Issue 17 D: the nearest names (at most 3) and where the list is, not every name."""
    with pytest.raises(CriteriaError) as err:
        parse_criteria({"tracking.finl_m": {"max": 0.01}}, "limits.yaml")
    message = str(err.value)
    assert isinstance(err.value, ValueError)
    assert "\n" not in message
    assert message.startswith("limits.yaml: unknown metric 'tracking.finl_m'")
    assert "did you mean 'tracking.final_m'?" in message
    assert "slung analyze --list-metrics" in message
    named = [m.name for m in METRICS if m.name in message]
    assert 1 <= len(named) <= 3, named
    assert len(message) < 250
    with pytest.raises(CriteriaError) as err:
        parse_criteria({"tracking.waypoint_2_arival_s": {"max": 1}}, "limits.yaml")
    assert "did you mean 'tracking.waypoint_<k>_arrival_s'?" in str(err.value)


@pytest.mark.parametrize(("data", "fragment"), [
    (["tracking.final_m"], "must be a mapping"),
    ({"tracking.final_m": 0.01}, "must be a mapping with 'max' and / or 'min'"),
    ({"tracking.final_m": {}}, "must be a mapping with 'max'"),
    ({"tracking.final_m": {"maximum": 0.01}}, "unknown limit key 'maximum'"),
    ({"tracking.final_m": {"max": "small"}}, "must be a number"),
    ({"tracking.final_m": {"max": True}}, "must be a number"),
    ({"tracking.final_m": {"max": math.nan}}, "finite"),
    ({"tracking.final_m": {"min": 2, "max": 1}}, "min 2 is above max 1"),
    ({"max": {"tracking.final_m": 0.01}}, "unknown metric 'max'"),  # the flat form is refused
    ({STATUS_CRITERION: {"max": 1}}, "always checked"),
    ({3: {"max": 1}}, "must be strings"),
])
def test_parser_is_strict(data, fragment):
    with pytest.raises(CriteriaError, match=None) as err:
        parse_criteria(data, "f.yaml")
    assert fragment in str(err.value)
    assert "\n" not in str(err.value)


def test_criteria_yaml_file_with_or_without_a_criteria_key():
    plain = parse_criteria_yaml("tracking.final_m: {max: 0.01}\n", "a.yaml")
    nested = parse_criteria_yaml("criteria:\n  tracking.final_m:\n    max: 0.01\n", "b.yaml")
    assert plain["tracking.final_m"].max == nested["tracking.final_m"].max == 0.01
    assert nested["tracking.final_m"].max_source == "b.yaml"
    assert parse_criteria_yaml("", "empty.yaml") == {}
    with pytest.raises(CriteriaError, match=r"c\.yaml: not valid YAML"):
        parse_criteria_yaml("a: [1, 2\n", "c.yaml")


def test_limit_options():
    c = parse_limit_options(["tracking.final_m=0.01", "swing.peak_deg = 30"],
                            ["tension.min_n=0"])
    assert c["tracking.final_m"].max == 0.01
    assert c["swing.peak_deg"].max == 30.0
    assert c["tension.min_n"].min == 0.0 and c["tension.min_n"].min_source == "command line"
    assert parse_limit_options(["tracking.final_m=1", "tracking.final_m=2"])[
        "tracking.final_m"].max == 2.0  # the later one wins
    for bad, fragment in (("tracking.final_m", "expected NAME=VALUE"),
                          ("tracking.final_m=", "expected NAME=VALUE"),
                          ("tracking.final_m=abc", "'abc' is not a number"),
                          ("tracking.final_m=inf", "finite"),
                          ("swing.peek_deg=3", "did you mean 'swing.peak_deg'?")):
        with pytest.raises(CriteriaError) as err:
            parse_limit_options([bad])
        assert fragment in str(err.value)
    with pytest.raises(CriteriaError, match="min 3 is above max 1"):
        parse_limit_options(["swing.peak_deg=1"], ["swing.peak_deg=3"])


def test_merge_order_command_line_over_file_over_mission():
    mission = parse_criteria({"tracking.final_m": {"max": 0.1, "min": 0.0},
                              "swing.peak_deg": {"max": 40}}, "mission")
    file = parse_criteria({"tracking.final_m": {"max": 0.05}, "tension.min_n": {"min": 0.1}},
                          "limits.yaml")
    cli = parse_limit_options(["tracking.final_m=0.02"])
    merged = merge_criteria(mission, file, cli)
    final = merged["tracking.final_m"]
    assert (final.max, final.max_source) == (0.02, "command line")
    assert (final.min, final.min_source) == (0.0, "mission")  # the other bound is kept
    assert merged["swing.peak_deg"].max == 40 and merged["tension.min_n"].min == 0.1
    # the reverse order gives the mission's limit
    assert merge_criteria(cli, file, mission)["tracking.final_m"].max == 0.1
    with pytest.raises(CriteriaError, match="above max"):
        merge_criteria(mission, parse_limit_options([], ["tracking.final_m=0.5"]))


def test_criteria_from_the_stored_mission():
    c = criteria_from_mission(mission_json(criteria={"swing.settling_time_s": {"max": 4}}))
    assert c["swing.settling_time_s"].max == 4 and c["swing.settling_time_s"].max_source == \
        "mission"
    assert criteria_from_mission("") == {}
    with pytest.raises(CriteriaError, match="unknown metric"):
        criteria_from_mission(json.dumps({"criteria": {"max_final_position_error_m": 0.05}}))


# ---------------------------------------------------------------------------------------------
# Verdict


def test_limits_are_inclusive_and_failures_say_why():
    c = parse_criteria({"tracking.final_m": {"max": 0.004}, "tension.min_n": {"min": 0.6}})
    v = evaluate(METRICS_OK, c, META, defaults=False)
    results = {r.name: r for r in v.results}
    assert results["tracking.final_m"].passed  # equal to the limit passes
    assert not results["tension.min_n"].passed
    assert "tension.min_n = 0.5 N < min 0.6 N" in results["tension.min_n"].message
    assert not v.passed and [r.name for r in v.failures] == ["tension.min_n"]
    assert verdict_line(v).startswith("FAIL: 1 of 3 criteria failed: tension.min_n")


def test_a_none_metric_fails_and_says_why():
    v = evaluate(METRICS_OK, parse_criteria({"swing.damping_ratio": {"min": 0.1}}), META)
    (result,) = [r for r in v.results if r.name == "swing.damping_ratio"]
    assert not result.passed and not v.passed
    assert "not defined for this run" in result.message
    assert "fewer than 3 decaying swing peaks" in result.message


def test_a_waypoint_the_run_lacks_fails():
    v = evaluate(METRICS_OK, parse_criteria({"tracking.waypoint_4_arrival_s": {"max": 50}}), META)
    assert not v.passed
    assert "waypoint 4 was never reached" in v.failures[0].message


def test_a_diverged_run_fails_regardless():
    c = parse_criteria({"tracking.final_m": {"max": 1.0}})
    v = evaluate(METRICS_OK, c, {**META, "status": "diverged"})
    assert not v.passed
    assert [r.name for r in v.failures] == [STATUS_CRITERION]
    assert "diverged" in verdict_line(v)
    ok = evaluate(METRICS_OK, {}, META, defaults=False)
    assert ok.passed and [r.name for r in ok.results] == [STATUS_CRITERION]
    crashed = evaluate(METRICS_OK, {}, {**META, "status": "crashed"})
    assert not crashed.passed and "the run crashed" in crashed.failures[0].message


@pytest.mark.parametrize(("status", "words"), [
    (None, "no run status (metadata 'status' missing)"),
    ("", "no run status"),
    ("finished", "unknown run status 'finished' (known: ok, diverged, crashed"),
    ("OKAY", "unknown run status 'OKAY'"),
])
def test_a_missing_or_unknown_status_fails(status, words):
    """Issue 8 A.4: only a log that says its run completed ('ok') passes run.status."""
    meta = {k: v for k, v in META.items() if k != "status"}
    if status is not None:
        meta["status"] = status
    v = evaluate(METRICS_OK, {}, meta)
    assert not v.passed
    [failure] = v.failures
    assert failure.name == STATUS_CRITERION and words in failure.message
    assert evaluate(METRICS_OK, {}, {**META, "status": "ok"}).passed


# ---------------------------------------------------------------------------------------------
# Default limits: unstable at hover or a growing swing fails unless the criteria say otherwise

STABLE = {"stability.max_real_part_1ps": -0.087, "swing.growth_rate_1ps": -0.3,
          "reference.completed": True}


def test_defaults_pass_a_stable_decaying_run_and_appear_in_the_verdict():
    v = evaluate(STABLE, {}, META)
    assert v.passed
    assert [r.name for r in v.results] == [STATUS_CRITERION, "stability.max_real_part_1ps",
                                           "swing.growth_rate_1ps", "reference.completed"]
    assert all(r.source == "default" for r in v.results[1:])
    assert verdict_line(v) == ("PASS: run status ok, stable at hover, swing not growing, "
                               "reference completed; no limits set")
    # the limits: check's margin (stability.STABLE_MARGIN) and zero growth
    from slungcli.sim.stability import STABLE_MARGIN

    limits = {lim.metric: lim for lim, _ in DEFAULT_LIMITS}
    assert limits["stability.max_real_part_1ps"].max == -STABLE_MARGIN
    assert limits["swing.growth_rate_1ps"].max == 0.0


@pytest.mark.parametrize(("metric", "value", "words"), [
    ("stability.max_real_part_1ps", 0.0215, "unstable at hover fails"),
    ("stability.max_real_part_1ps", -1e-8, "unstable at hover fails"),  # check: not stable
    ("swing.growth_rate_1ps", 0.0059, "the swing grows fails"),
    ("reference.completed", False, "the run ends before its reference does fails"),
])
def test_unstable_or_growing_fails_without_criteria(metric, value, words):
    v = evaluate({**STABLE, metric: value}, {}, META)
    assert not v.passed
    [failure] = v.failures
    assert failure.name == metric and words in failure.message
    assert f"a limit on {metric} in the criteria replaces this one" in failure.message
    assert verdict_line(v).startswith(f"FAIL: 1 of 4 criteria failed: {metric} = ")


def test_a_limit_of_its_own_replaces_the_default_whole():
    growing = {**STABLE, "swing.growth_rate_1ps": 0.03, "stability.max_real_part_1ps": 0.02}
    relaxed = parse_criteria({"swing.growth_rate_1ps": {"max": 0.05},
                              "stability.max_real_part_1ps": {"min": -10.0}}, "mission")
    v = evaluate(growing, relaxed, META)
    assert v.passed, verdict_line(v)
    by_name = {r.name: r for r in v.results}
    assert by_name["swing.growth_rate_1ps"].source == "mission"
    assert by_name["stability.max_real_part_1ps"].max is None  # a min only: no default max
    assert [r.name for r in v.results].count("swing.growth_rate_1ps") == 1
    # the same run without the mission's limits fails both
    assert len(evaluate(growing, {}, META).failures) == 2


def test_defaults_are_not_applied_to_undefined_metrics():
    """An old log without the stability result, a swing without peaks: nothing to hold against
    the run (a criterion the user sets on them still fails, with the reason)."""
    reasons = {"swing.growth_rate_1ps": "0 swing peaks above the noise floor 0.001 from t = 3 s "
               "to the end (3 needed)"}
    v = evaluate({"stability.max_real_part_1ps": None, "swing.growth_rate_1ps": None}, {},
                 META, reasons=reasons)
    assert v.passed
    growth = next(r for r in v.results if r.name == "swing.growth_rate_1ps")
    assert "0 swing peaks above the noise floor" in growth.message
    assert "default limit is not applied" in growth.message
    stab = next(r for r in v.results if r.name == "stability.max_real_part_1ps")
    assert "no hover stability result" in stab.message
    assert "stability.max_real_part_1ps n/a" in verdict_line(v)
    user = evaluate({"swing.growth_rate_1ps": None},
                    parse_criteria({"swing.growth_rate_1ps": {"max": 0.0}}), META,
                    reasons=reasons)
    assert not user.passed and "0 swing peaks above the noise floor" in user.failures[0].message


def test_a_default_not_applied_is_skipped_not_met():
    """Issue 17 A.4: `swing.growth_rate_1ps n/a (default: n/a)` is SKIP in the table, not counted
    among the criteria met, `<skipped/>` in JUnit and `skipped` in JSON."""
    metrics = {**METRICS_OK, "stability.max_real_part_1ps": -0.5, "swing.growth_rate_1ps": None,
               "reference.completed": True}
    c = parse_criteria({"tracking.final_m": {"max": 0.01}})
    v = evaluate(metrics, c, META)
    assert v.passed and not v.failures
    growth = next(r for r in v.results if r.name == "swing.growth_rate_1ps")
    assert growth.skipped and not growth.passed and growth.outcome == "skipped"
    assert [r.name for r in v.skipped] == ["swing.growth_rate_1ps"]
    line = verdict_line(v)
    assert line.startswith("PASS: all 4 criteria met, 1 skipped"), line
    assert "swing.growth_rate_1ps n/a" in line
    row = next(x for x in render(render_report(metrics, v, META)).splitlines()
               if "swing.growth_rate_1ps" in x)
    assert "SKIP" in row and "PASS" not in row
    case = next(c for c in ET.fromstring(junit_xml(v, META).encode()).iter("testcase")
                if c.get("name") == "swing.growth_rate_1ps")
    assert case.find("skipped") is not None and case.find("failure") is None
    root = ET.fromstring(junit_xml(v, META).encode())
    assert root.get("skipped") == "1" and root.find("testsuite").get("skipped") == "1"
    doc = run_document(metrics, c, v, META)
    entry = next(e for e in doc["criteria"] if e["name"] == "swing.growth_rate_1ps")
    assert entry["result"] == "skipped" and entry["skipped"] is True
    assert entry["passed"] is None  # neither met nor failed
    assert next(e for e in doc["criteria"] if e["name"] == "tracking.final_m")["result"] == "pass"
    # a skipped default does not rescue a failing run, nor hide among its failures
    bad = evaluate({**metrics, "tracking.final_m": 0.5}, c, META)
    assert not bad.passed and [r.name for r in bad.failures] == ["tracking.final_m"]
    assert verdict_line(bad).startswith("FAIL: 1 of 4 criteria failed, 1 skipped")


def test_a_none_metric_fails_with_the_reason_computed_for_the_run():
    """Issue 8 A.3: the real reason, not a generic message."""
    c = parse_criteria({"swing.settling_time_s": {"max": 4}, "swing.decay_peak_count": {"min": 3}})
    v = evaluate({"swing.settling_time_s": None, "swing.decay_peak_count": None}, c, META,
                 reasons={"swing.settling_time_s": "never settled: 15.3 deg at t = 400 s"},
                 defaults=False)
    messages = {r.name: r.message for r in v.failures}
    assert "(never settled: 15.3 deg at t = 400 s)" in messages["swing.settling_time_s"]
    # no reason given and no undefined_when: still not a bare 'no value'
    assert "(not computed for this run)" in messages["swing.decay_peak_count"]


# ---------------------------------------------------------------------------------------------
# Outputs


def test_table_groups_by_heading_and_shows_limits_and_results():
    c = parse_criteria({"tracking.final_m": {"max": 0.01}, "tension.min_n": {"min": 0.6}})
    text = render(render_report(METRICS_OK, evaluate(METRICS_OK, c, META, defaults=False), META))
    assert "slung analyze: scenario-2" in text
    lines = text.splitlines()
    order = [next(i for i, line in enumerate(lines) if heading in line)
             for heading in ("Run", "Swing", "Cable tension", "Tracking")]
    assert order == sorted(order)
    final_row = next(line for line in lines if "tracking.final_m" in line)
    assert "0.004" in final_row and "<= 0.01" in final_row and "PASS" in final_row
    min_row = next(line for line in lines if "tension.min_n" in line)
    assert ">= 0.6" in min_row and "FAIL" in min_row
    assert "n/a" in next(line for line in lines if "swing.damping_ratio" in line)
    assert lines[-1].startswith("FAIL: 1 of 3 criteria failed")
    assert "Thrust and attitude" not in text  # no rows, no heading
    assert "Result" in render(metrics_table(METRICS_OK))


def test_json_document_round_trips_and_has_no_nan():
    metrics = {**METRICS_OK, "tension.max_n": math.nan}
    c = parse_criteria({"tracking.final_m": {"max": 0.01}})
    v = evaluate(metrics, c, META, defaults=False)
    entry = run_document(metrics, c, v, META, source="run.mcap", label="run",
                         params=AnalysisParams(load_mass_kg=0.146))
    doc = analysis_document([entry], [json.dumps({"k": 1})])
    text = to_json(doc)
    assert "NaN" not in text
    top = json.loads(text)
    # a single run is a comparison of one: the same shape as several runs
    assert top["format"] == "slung.analysis" and top["format_version"] == 2
    assert top["passed"] is True and top["verdict"] == "pass"
    assert top["labels"] == ["run"] and top["differences"] == {}
    assert top["mission_differences"] == []
    assert top["window"] == {"from_s": None, "to_s": None}
    [back] = top["runs"]
    assert back["metrics"]["tension.max_n"] is None
    assert back["metrics"]["tracking.final_m"] == 0.004
    assert back["verdict"] == "pass" and back["passed"] is True
    assert back["run"] == {"mission": "scenario-2", "slung_version": "0.1.0", "status": "ok",
                           "source": "run.mcap", "metadata": META}
    assert back["limits"]["tracking.final_m"] == {"min": None, "max": 0.01, "min_source": None,
                                                  "max_source": "criteria"}
    assert [r["name"] for r in back["criteria"]] == [STATUS_CRITERION, "tracking.final_m"]
    assert back["units"]["tracking.final_m"] == "m"
    assert back["parameters"]["load_mass_kg"] == 0.146
    assert back["parameters"]["swing_threshold_deg"] == 2.0
    # the round trip is exact: the document is plain JSON data already
    assert json.loads(to_json(top)) == top
    assert top == json.loads(json.dumps(doc))
    with pytest.raises(ValueError):
        to_json({"x": math.inf})


def test_junit_has_one_case_per_criterion_and_parses():
    c = parse_criteria({"tracking.final_m": {"max": 0.001}, "swing.settling_time_s": {"max": 4},
                        "swing.damping_ratio": {"min": 0.1}})
    v = evaluate(METRICS_OK, c, META, defaults=False)
    xml = junit_xml(v, META)
    root = ET.fromstring(xml.encode())
    assert root.tag == "testsuites"
    (suite,) = root.findall("testsuite")
    cases = suite.findall("testcase")
    assert [case.get("name") for case in cases] == [STATUS_CRITERION, "tracking.final_m",
                                                    "swing.settling_time_s",
                                                    "swing.damping_ratio"]
    assert suite.get("tests") == "4" and suite.get("failures") == "2"
    assert root.get("tests") == "4" and root.get("failures") == "2"
    failed = {case.get("name"): case.find("failure") for case in cases}
    assert failed["swing.settling_time_s"] is None and failed[STATUS_CRITERION] is None
    assert "> max 0.001 m" in failed["tracking.final_m"].get("message")
    assert "not defined" in failed["swing.damping_ratio"].get("message")
    assert all(case.get("classname") == "slung.scenario-2" for case in cases)


def test_junit_of_several_runs_has_the_same_shape_and_the_totals():
    ok = evaluate(METRICS_OK, {}, META, defaults=False)
    bad = evaluate(METRICS_OK, parse_criteria({"tension.min_n": {"min": 1}}), META,
                   defaults=False)
    root = ET.fromstring(junit_report([(ok, META, "slung analyze A"),
                                       (bad, META, "slung analyze B")]).encode())
    assert root.tag == "testsuites"
    assert [x.get("name") for x in root.findall("testsuite")] == ["slung analyze A",
                                                                 "slung analyze B"]
    assert root.get("tests") == "3" and root.get("failures") == "1"
    single = ET.fromstring(junit_xml(ok, META).encode())
    assert single.tag == "testsuites" and single.get("tests") == "1"
    assert [x.tag for x in single] == ["testsuite"]


def test_junit_escapes_markup_in_messages():
    v = evaluate({"tracking.final_m": 0.5}, parse_criteria({"tracking.final_m": {"max": 0.1}}),
                 {"mission": "a<b>&\"c\"", "status": "ok"})
    root = ET.fromstring(junit_xml(v, {"mission": "a<b>&\"c\""}).encode())
    assert root.find("testsuite").get("name") == 'slung analyze a<b>&"c"'


# ---------------------------------------------------------------------------------------------
# Comparison


def test_mission_differences_flatten_and_list_changed_keys():
    a = {"name": "s2", "controller": {"k_swing": -2.0, "kp": [-1.75, -1.75, -4.0]},
         "vehicle": {"load_mass_kg": 0.146}}
    b = {"name": "s2", "controller": {"k_swing": -3.0, "kp": [-1.75, -1.75, -4.0]},
         "vehicle": {"load_mass_kg": 0.146, "extra": 1}}
    diffs = mission_differences([json.dumps(a), b])
    assert diffs == [("controller.k_swing", [-2.0, -3.0]), ("vehicle.extra", [None, 1])]
    assert mission_differences([a, a]) == []
    text = render(mission_diff_table(diffs, ["A", "B"]))
    assert "controller.k_swing" in text and "(absent)" in text


def test_comparison_table_and_document():
    a = {"swing.settling_time_s": 3.0, "tracking.final_m": 0.01, "tension.slack_count": 2,
         "swing.damping_ratio": None}
    b = {"swing.settling_time_s": 4.5, "tracking.final_m": 0.008, "tension.slack_count": 0,
         "swing.damping_ratio": 0.2}
    text = render(comparison_table([a, b], ["A", "B"]))
    row = next(line for line in text.splitlines() if "swing.settling_time_s" in line)
    assert "3" in row and "4.5" in row and "+1.5" in row
    assert "B - A" in text
    va = evaluate(a, {}, META, defaults=False)
    vb = evaluate(b, parse_criteria({"tracking.final_m": {"max": 0.001}}), META, defaults=False)
    doc = analysis_document([run_document(a, {}, va, META, label="A"),
                             run_document(b, {}, vb, META, label="B")],
                            missions=[{"k": 1}, {"k": 2}])
    back = json.loads(to_json(doc))
    assert back["passed"] is False and back["verdict"] == "fail"
    assert [r["verdict"] for r in back["runs"]] == ["pass", "fail"]
    assert back["differences"]["B - A"]["swing.settling_time_s"] == pytest.approx(1.5)
    assert back["differences"]["B - A"]["tension.slack_count"] == -2
    assert back["differences"]["B - A"]["swing.damping_ratio"] is None
    assert back["mission_differences"] == [{"key": "k", "values": [1, 2]}]
    assert [r["label"] for r in back["runs"]] == ["A", "B"]


def test_whole_chain_on_a_synthetic_waypoint_run():
    rec = waypoint_run()
    m = compute_metrics(rec, params_from_mission(rec.mission_json))
    c = merge_criteria(criteria_from_mission(rec.mission_json),
                       parse_limit_options(["swing.settling_time_s=4"]))
    v = evaluate(m, c, rec.metadata)
    assert not v.passed  # the synthetic swing settles after 36 s
    doc = json.loads(to_json(analysis_document([run_document(m, c, v, rec.metadata)])))
    assert set(doc["runs"][0]["metrics"]) == set(m)
    ET.fromstring(junit_xml(v, rec.metadata).encode())
