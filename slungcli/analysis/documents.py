"""Machine-readable reports: the JSON analysis document (`slung.analysis`) and JUnit XML."""

from __future__ import annotations

import dataclasses
import json
import math
from collections.abc import Mapping, Sequence
from typing import Any

from slungcli.analysis.criteria import FORMAT_NAME, FORMAT_VERSION, Criteria, MetricValue
from slungcli.analysis.metrics import metric_info
from slungcli.analysis.tables import _difference, _metric_union, mission_differences
from slungcli.analysis.verdict import Verdict, run_summary

# ---------------------------------------------------------------------------------------------
# JSON


def _json_number(value: Any) -> Any:
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def run_document(metrics: Mapping[str, MetricValue], criteria: Criteria, verdict: Verdict,
                 metadata: Mapping[str, str] | None = None, source: str | None = None,
                 params: Any = None, label: str | None = None,
                 window: Mapping[str, Any] | None = None) -> dict[str, Any]:
    """One run's entry of the JSON document: its label, run metadata (mission name, slung
    version, status, source file and the whole metadata record), its verdict, every metric
    under its stable name with its unit, the limits with their sources, each criterion's result,
    the analysis window and, if given, the analysis parameters (an AnalysisParams). Contains no
    NaN (None instead)."""
    metadata = dict(metadata or {})
    run: dict[str, Any] = dict(run_summary(metadata))
    if source is not None:
        run["source"] = source
    run["metadata"] = metadata
    entry: dict[str, Any] = {
        "label": label if label is not None else (run["mission"] or source or "run"),
        "run": run,
        "verdict": "pass" if verdict.passed else "fail",
        "passed": verdict.passed,
        "window": dict(window) if window else {"from_s": None, "to_s": None},
        "metrics": {k: _json_number(v) for k, v in metrics.items()},
        "units": {k: (metric_info(k).unit if metric_info(k) else "") for k in metrics},
        "limits": {name: {"min": lim.min, "max": lim.max,
                          "min_source": lim.min_source or None,
                          "max_source": lim.max_source or None}
                   for name, lim in criteria.items()},
        "criteria": [{"name": r.name, "passed": None if r.skipped else r.passed,
                      "result": r.outcome,
                      "skipped": r.skipped, "value": _json_number(r.value),
                      "min": r.min, "max": r.max, "unit": r.unit, "source": r.source,
                      "message": r.message} for r in verdict.results],
    }
    if params is not None:
        entry["parameters"] = {k: _json_number(v) for k, v in dataclasses.asdict(params).items()}
    return entry


def analysis_document(runs: Sequence[Mapping[str, Any]],
                      missions: Sequence[str | Mapping[str, Any]] = (),
                      window: Mapping[str, Any] | None = None) -> dict[str, Any]:
    """The JSON document of `--json`, one shape for one run and for a comparison (a single run
    is a comparison of one): the overall `passed` and `verdict` (every run passes), the `runs`
    (`run_document` entries) in order, each run's metric differences from the first
    (`differences["B - A"]`, empty for one run), and the mission parameters that differ
    (`mission_differences`)."""
    labels = [str(r["label"]) for r in runs]
    metrics_list = [r["metrics"] for r in runs]
    names = _metric_union(metrics_list)
    base = metrics_list[0] if metrics_list else {}
    differences = {
        f"{label} - {labels[0]}": {n: _json_number(_difference(base.get(n), m.get(n)))
                                   for n in names}
        for label, m in zip(labels[1:], metrics_list[1:], strict=True)}
    passed = all(bool(r["passed"]) for r in runs)
    return {
        "format": FORMAT_NAME,
        "format_version": FORMAT_VERSION,
        "passed": passed,
        "verdict": "pass" if passed else "fail",
        "window": dict(window) if window else {"from_s": None, "to_s": None},
        "labels": labels,
        "units": {n: (metric_info(n).unit if metric_info(n) else "") for n in names},
        "runs": [dict(r) for r in runs],
        "differences": differences,
        "mission_differences": [{"key": k, "values": v}
                                for k, v in mission_differences(missions)]
        if len(missions) > 1 else [],
    }


def to_json(document: Mapping[str, Any]) -> str:
    """Strict JSON text (NaN and Infinity are errors, not written), indented, newline-terminated."""
    return json.dumps(document, indent=2, allow_nan=False) + "\n"


# ---------------------------------------------------------------------------------------------
# JUnit XML


def junit_report(suites: Sequence[tuple[Verdict, Mapping[str, str] | None, str | None]]) -> str:
    """JUnit XML, one shape for one run and for a comparison: a `testsuites` with the totals
    (tests, failures) holding one `testsuite` per run, given as (verdict, metadata, suite name;
    None: 'slung analyze <mission>'), with one `testcase` per criterion (run.status and the
    default limits included); a failing criterion has a `failure` element with its message."""
    import xml.etree.ElementTree as ET

    n_all = sum(len(v.results) for v, _, _ in suites)
    f_all = sum(len(v.failures) for v, _, _ in suites)
    s_all = sum(len(v.skipped) for v, _, _ in suites)
    root = ET.Element("testsuites", {"name": "slung analyze", "tests": str(n_all),
                                     "failures": str(f_all), "errors": "0",
                                     "skipped": str(s_all),
                                     "time": "0"})
    for verdict, metadata, suite_name in suites:
        run = run_summary(metadata or {})
        mission = run["mission"] or "run"
        name = suite_name or f"slung analyze {mission}"
        n, f = len(verdict.results), len(verdict.failures)
        counts = {"tests": str(n), "failures": str(f), "errors": "0",
                  "skipped": str(len(verdict.skipped)),
                  "time": "0"}
        suite = ET.SubElement(root, "testsuite", {"name": name, **counts})
        props = ET.SubElement(suite, "properties")
        for key, value in run.items():
            ET.SubElement(props, "property", {"name": key, "value": value or ""})
        for r in verdict.results:
            case = ET.SubElement(suite, "testcase",
                                 {"classname": f"slung.{mission}", "name": r.name, "time": "0"})
            if r.skipped:
                ET.SubElement(case, "skipped", {"message": r.message})
            elif r.passed:
                ET.SubElement(case, "system-out").text = r.message
            else:
                failure = ET.SubElement(case, "failure", {"message": r.message,
                                                          "type": "criterion"})
                failure.text = r.message
    ET.indent(root)
    return '<?xml version="1.0" encoding="UTF-8"?>\n' + ET.tostring(root, encoding="unicode") \
        + "\n"


def junit_xml(verdict: Verdict, metadata: Mapping[str, str] | None = None,
              suite_name: str | None = None) -> str:
    """The JUnit report of one run: `junit_report` with one suite."""
    return junit_report([(verdict, metadata, suite_name)])
