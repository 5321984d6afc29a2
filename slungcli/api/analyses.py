"""The API's analysis: analyze and Analysis, the code path `slung analyze` shares."""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

from slungcli.api.runs import (
    ANALYZE_TOPICS,
    DEFAULT_RESIDUAL_WINDOW_S,
    DEFAULT_SWING_THRESHOLD_DEG,
    DEFAULT_TRACKING_TOLERANCE_M,
    Run,
    read_record,
)

if TYPE_CHECKING:

    from slungcli.analysis.criteria import Criteria
    from slungcli.analysis.params import AnalysisParams
    from slungcli.analysis.verdict import CriterionResult, Verdict
    from slungcli.log.record import RunRecord

PathLike = str | os.PathLike

# ---------------------------------------------------------------------------------------------
# Analyze


@dataclass(frozen=True)
class Analysis:
    """The metrics and verdict of one run (`slung analyze`).

    `metrics`: every metric by its dotted name (`slung analyze --list-metrics`), a float, an
    int (counts) or None (not defined for this run; `reasons` says why); `passed`: every
    criterion passed (the run status, the default stability and swing-growth limits, the
    mission's criteria and those given); `failures`: the failed criteria (name, value, limits,
    one-line message); `verdict`: the verdict line `slung analyze` prints ("PASS: ..." /
    "FAIL: ..."); `results`: every criterion's result; `criteria`: the limits checked, with
    their sources; `params`, `record` (the analysed part of the run), `source`, `window`.
    """

    metrics: dict[str, float | int | None]
    reasons: dict[str, str] = field(repr=False)
    criteria: Criteria = field(repr=False)
    evaluation: Verdict = field(repr=False)
    params: AnalysisParams = field(repr=False)
    record: RunRecord = field(repr=False)
    source: str = ""
    window: dict[str, float | None] = field(default_factory=lambda: {"from_s": None,
                                                                     "to_s": None})

    @property
    def passed(self) -> bool:
        """Whether every criterion passed."""
        return bool(self.evaluation.passed)

    @property
    def failures(self) -> list[CriterionResult]:
        """The failed criteria, each with its `name`, `value`, `min`, `max` and `message`."""
        return list(self.evaluation.failures)

    @property
    def results(self) -> tuple[CriterionResult, ...]:
        """Every criterion's result, the run status first."""
        return self.evaluation.results

    @property
    def verdict(self) -> str:
        """The verdict line `slung analyze` prints."""
        from slungcli.analysis.verdict import verdict_line

        return verdict_line(self.evaluation)

    def to_dict(self) -> dict[str, Any]:
        """This run's entry of `slung analyze --json` (metrics, limits, criteria, verdict)."""
        from slungcli.analysis import documents

        t = self.record.time_s
        window = {**self.window, "start_s": float(t[0]) if t.shape[0] else None,
                  "end_s": float(t[-1]) if t.shape[0] else None}
        return documents.run_document(self.metrics, self.criteria, self.evaluation,
                                   self.record.metadata, source=self.source, params=self.params,
                                   window=window)


def evaluate_record(record: RunRecord, source: str, criteria: Sequence[Criteria] = (),
                    residual_window_s: float = DEFAULT_RESIDUAL_WINDOW_S,
                    swing_threshold_deg: float = DEFAULT_SWING_THRESHOLD_DEG,
                    tracking_tolerance_m: float = DEFAULT_TRACKING_TOLERANCE_M,
                    window: Mapping[str, float | None] | None = None) -> Analysis:
    """The metrics and verdict of a (windowed) record, exactly as `slung analyze` computes
    them: the metrics with the mission's parameters, the criteria merged bound by bound (the
    mission's, then each of `criteria` in order, the later winning), the verdict. `source`
    names the run in messages. `window` is only recorded (window the record first with
    `analysis.window_record`). Raises CriteriaError for the mission's criteria."""
    from slungcli.analysis.criteria import criteria_from_mission, merge_criteria
    from slungcli.analysis.params import params_from_mission
    from slungcli.analysis.run_metrics import analyze_record
    from slungcli.analysis.verdict import evaluate

    params = params_from_mission(record.mission_json, residual_window_s=residual_window_s,
                                 swing_threshold_deg=swing_threshold_deg,
                                 tracking_tolerance_m=tracking_tolerance_m)
    computed = analyze_record(record, params)
    merged = merge_criteria(
        criteria_from_mission(record.mission_json, f"{source} (mission criteria)"), *criteria)
    evaluation = evaluate(computed.values, merged, record.metadata, reasons=computed.reasons)
    return Analysis(computed.values, computed.reasons, merged, evaluation, params, record, source,
                    dict(window) if window else {"from_s": None, "to_s": None})


def analyze(run_or_path: Run | PathLike, criteria: Mapping[str, Any] | None = None,
            window: tuple[float | None, float | None] | Mapping[str, float | None] | None = None,
            *, residual_window_s: float = DEFAULT_RESIDUAL_WINDOW_S,
            swing_threshold_deg: float = DEFAULT_SWING_THRESHOLD_DEG,
            tracking_tolerance_m: float = DEFAULT_TRACKING_TOLERANCE_M) -> Analysis:
    """The metrics and verdict of a run or a log (`slung analyze`): see `Analysis`.

    `criteria`: limits `{metric: {"max": v, "min": v}}`, merged bound by bound over the
    mission's own (as `--criteria FILE` is); validated like a criteria file: an unknown metric,
    a limit key other than min / max, a value that is not a finite number or min above max
    raises `CriteriaError`. `window`: `(from_s, to_s)` or `{"from_s": .., "to_s": ..}` (None:
    the run's start or end), as `--from` / `--to`; ValueError when it is not a pair of times
    >= 0 s in order or holds fewer than 2 samples. The keyword arguments are `slung analyze`'s
    --residual-window, --swing-threshold and --tolerance.

    A path is read as `slung analyze` reads it (LogError, with its message, for a bad log). A
    simulated `Run` gives the answers of `slung analyze` on the file `run.write` writes, to the
    last bit: the log holds every number as computed.
    """
    import math

    from slungcli.analysis.criteria import parse_criteria
    from slungcli.analysis.window import window_record

    layers = [parse_criteria(criteria, "criteria")] if criteria is not None else []
    from_s, to_s = _window(window)
    for value, name in ((residual_window_s, "residual_window_s"),
                        (swing_threshold_deg, "swing_threshold_deg"),
                        (tracking_tolerance_m, "tracking_tolerance_m")):
        if isinstance(value, bool) or not isinstance(value, int | float) or not (
                math.isfinite(value) and value > 0):
            raise ValueError(f"{name}: must be a positive number, got {value!r}")
    if isinstance(run_or_path, Run):
        run = run_or_path
        source = run.source or f"run of {run.metadata.get('mission_name', 'a mission')}"
        record = run.record
    else:
        source = str(run_or_path)
        record = read_record(run_or_path, ANALYZE_TOPICS)
    if from_s is not None or to_s is not None:
        try:
            record = window_record(record, from_s, to_s)
        except ValueError as exc:
            raise ValueError(f"{source}: window: {exc}") from None
    return evaluate_record(record, source, layers, residual_window_s, swing_threshold_deg,
                           tracking_tolerance_m, window={"from_s": from_s, "to_s": to_s})


def _window(window: Any) -> tuple[float | None, float | None]:
    import math

    if window is None:
        return None, None
    if isinstance(window, Mapping):
        extra = sorted(set(window) - {"from_s", "to_s"})
        if extra:
            raise ValueError(f"window: unknown key '{extra[0]}' (allowed: from_s, to_s)")
        pair = (window.get("from_s"), window.get("to_s"))
    else:
        try:
            pair = tuple(window)
        except TypeError:
            raise ValueError(f"window: must be (from_s, to_s) or a mapping, got "
                             f"{type(window).__name__}") from None
        if len(pair) != 2:
            raise ValueError(f"window: must be (from_s, to_s), got {len(pair)} values")
    out = []
    for value, name in zip(pair, ("from_s", "to_s"), strict=True):
        if value is not None and (isinstance(value, bool) or not isinstance(value, int | float)
                                  or not (math.isfinite(value) and value >= 0)):
            raise ValueError(f"window: {name} must be a time >= 0 s or None, got {value!r}")
        out.append(None if value is None else float(value))
    if out[0] is not None and out[1] is not None and not out[0] < out[1]:
        raise ValueError(f"window: from_s {out[0]:g} must be before to_s {out[1]:g}")
    return out[0], out[1]
