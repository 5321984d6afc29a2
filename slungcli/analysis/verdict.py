"""The verdict: every criterion checked against the metrics and the run's status, one line."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, replace

from slungcli.analysis.criteria import (
    DEFAULT_LIMITS,
    DEFAULT_SOURCE,
    KNOWN_STATUSES,
    QUIET_DEFAULTS,
    STATUS_CRITERION,
    Criteria,
    Limit,
    MetricValue,
)
from slungcli.analysis.metrics import format_value, metric_info

# ---------------------------------------------------------------------------------------------
# Verdict


@dataclass(frozen=True)
class CriterionResult:
    """The outcome of one criterion (or of the run status check)."""

    name: str  # metric name, or "run.status"
    passed: bool
    message: str  # one line, says why
    value: float | int | str | None = None
    min: float | None = None
    max: float | None = None
    unit: str = ""
    source: str = ""  # where the limits came from
    # a default limit on a metric this run does not define: neither met nor failed (SKIP in
    # the table, <skipped/> in JUnit, "skipped" in JSON); `passed` is then False
    skipped: bool = False

    @property
    def outcome(self) -> str:
        """'pass', 'fail' or 'skipped'."""
        return "skipped" if self.skipped else ("pass" if self.passed else "fail")


@dataclass(frozen=True)
class Verdict:
    passed: bool
    results: tuple[CriterionResult, ...]

    @property
    def failures(self) -> tuple[CriterionResult, ...]:
        return tuple(r for r in self.results if not r.passed and not r.skipped)

    @property
    def skipped(self) -> tuple[CriterionResult, ...]:
        return tuple(r for r in self.results if r.skipped)


def run_summary(metadata: Mapping[str, str]) -> dict[str, str | None]:
    """Mission name, slung version and status from the `slung.run` metadata (None if absent)."""

    def pick(*keys: str) -> str | None:
        for key in keys:
            if metadata.get(key) not in (None, ""):
                return str(metadata[key])
        return None

    return {"mission": pick("mission", "mission_name", "name"),
            "slung_version": pick("slung_version", "version"),
            "status": pick("status")}


def _status_result(metadata: Mapping[str, str]) -> CriterionResult:
    status = run_summary(metadata)["status"]
    key = status.strip().lower() if status is not None else None
    if key == "ok":
        return CriterionResult(STATUS_CRITERION, True, "run status 'ok' (completed)", status,
                               source="run metadata")
    if key in ("diverged", "crashed"):
        return CriterionResult(STATUS_CRITERION, False, f"the run {key} (metadata status "
                               f"'{key}'); metrics cover the run up to where it stopped",
                               status, source="run metadata")
    if status is None:
        return CriterionResult(STATUS_CRITERION, False, "the log has no run status (metadata "
                               "'status' missing): nothing says the run completed", "missing",
                               source="run metadata")
    return CriterionResult(STATUS_CRITERION, False, f"unknown run status {status[:40]!r} "
                           f"(known: {', '.join(KNOWN_STATUSES)}; only 'ok' passes)", status,
                           source="run metadata")


def _check(name: str, value: MetricValue, limit: Limit, present: bool, reason: str | None = None
           ) -> CriterionResult:
    info = metric_info(name)
    unit = info.unit if info else ""
    u = f" {unit}" if unit else ""
    sources = " / ".join(s for s in dict.fromkeys((limit.min_source, limit.max_source)) if s)
    base = CriterionResult(name, False, "", value, limit.min, limit.max, unit, sources)
    if value is None:
        why = reason or (info.undefined_when if info and info.undefined_when else "")
        if not why:
            why = "not computed for this run" + ("" if present else " (no such metric here)")
        return replace(base, message=f"{name} is not defined for this run ({why}); a limit "
                       f"({limit.describe(unit)}) on it fails")
    shown = f"{name} = {format_value(value)}{u}"
    if isinstance(value, bool):  # a yes / no metric: a min of 1 means "must be true"
        ok = (limit.min is None or value >= limit.min) and (limit.max is None
                                                             or value <= limit.max)
        want = "true" if limit.min is not None and limit.min >= 1 else "false"
        if not ok:
            why = f": {reason}" if reason else ""
            return replace(base, message=f"{shown}, must be {want}{why} ({sources})")
        return replace(base, passed=True, message=f"{shown} ({want} required)")
    if limit.max is not None and value > limit.max:
        return replace(base, message=f"{shown} > max {format_value(limit.max)}{u} ({sources})")
    if limit.min is not None and value < limit.min:
        return replace(base, message=f"{shown} < min {format_value(limit.min)}{u} ({sources})")
    return replace(base, passed=True, message=f"{shown} within {limit.describe(unit)}")


def _default_result(limit: Limit, what: str, value: MetricValue, reason: str | None
                    ) -> CriterionResult:
    name = limit.metric
    info = metric_info(name)
    unit = info.unit if info else ""
    if value is None:
        why = reason or (info.undefined_when if info else "") or "no value"
        return CriterionResult(name, False, f"{name} is not defined for this run ({why}); the "
                               "default limit is not applied (skipped)", None, limit.min,
                               limit.max, unit, DEFAULT_SOURCE, skipped=True)
    result = _check(name, value, limit, True, reason)
    if not result.passed:
        result = replace(result, message=f"{result.message[:-len('(default)')]}(default: "
                         f"{what} fails; a limit on {name} in the criteria replaces this one)")
    return result


def evaluate(metrics: Mapping[str, MetricValue], criteria: Criteria,
             metadata: Mapping[str, str] | None = None,
             reasons: Mapping[str, str] | None = None, defaults: bool = True) -> Verdict:
    """Check every criterion against the metrics, plus the run status and (with `defaults`)
    the default limits on the metrics the criteria leave alone (see the module docstring). The
    run passes iff all pass. A criterion on a metric that is None, or absent (a waypoint the run
    does not have), fails with `reasons[name]` (analysis.RunMetrics.reasons) or else the
    metric's `undefined_when`."""
    reasons = reasons or {}
    results = [_status_result(metadata or {})]
    if defaults:
        for limit, what in DEFAULT_LIMITS:
            if limit.metric in QUIET_DEFAULTS and metrics.get(limit.metric) is None:
                continue  # not a delivery: nothing to say
            if limit.metric not in criteria:
                results.append(_default_result(limit, what, metrics.get(limit.metric),
                                               reasons.get(limit.metric)))
    for name, limit in criteria.items():
        results.append(_check(name, metrics.get(name), limit, name in metrics,
                              reasons.get(name)))
    return Verdict(all(r.passed or r.skipped for r in results), tuple(results))


def verdict_line(verdict: Verdict) -> str:
    """'PASS: 3 criteria met' / 'FAIL: 1 of 3 criteria failed: tracking.final_m = ... > max ...';
    a skipped default is not counted among those met ('PASS: all 3 criteria met, 1 skipped
    (swing.growth_rate_1ps n/a)')."""
    skipped = verdict.skipped
    n = len(verdict.results) - len(skipped)
    skip = (f", {len(skipped)} skipped ({', '.join(f'{r.name} n/a' for r in skipped)})"
            if skipped else "")
    if verdict.passed:
        if all(r.name == STATUS_CRITERION or r.source == DEFAULT_SOURCE for r in verdict.results):
            said = {"stability.max_real_part_1ps": "stable at hover",
                    "swing.growth_rate_1ps": "swing not growing",
                    "delivery.touched_down": "touched down", "delivery.released": "released",
                    "reference.completed": "reference completed"}
            parts = ["run status ok"] + [
                said.get(r.name, r.name) if r.value is not None else f"{r.name} n/a"
                for r in verdict.results if r.source == DEFAULT_SOURCE]
            return "PASS: " + ", ".join(parts) + "; no limits set"
        return f"PASS: all {n} criteria met{skip}"
    fails = verdict.failures
    return (f"FAIL: {len(fails)} of {n} criteria failed{skip}: "
            + "; ".join(r.message for r in fails))
