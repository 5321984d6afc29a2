"""Pass/fail criteria: limits on metrics from the mission, a criteria file and the command line,
merged in that order, and the defaults checked when none is given.

Pass/fail criteria, the verdict, and the outputs of `slung analyze`: a rich table, a JSON
document, JUnit XML, and the comparison of several runs. Pure functions: they return strings,
dicts or rich renderables; the CLI writes them.

Criteria format (one form, everywhere: the mission's `criteria` section, a `--criteria FILE.yaml`
and the command line). A mapping from a metric's dotted name to its limits, `max` and / or `min`,
both inclusive (a value equal to its limit passes)::

    tracking.final_m: {max: 0.01}
    swing.settling_time_s: {max: 4}
    tension.min_n: {min: 0.0}
    thrust.max_to_hover: {min: 1.0, max: 2.5}

A criteria file holds that mapping, or the same mapping under a single top-level `criteria:` key
(so a mission's section can be pasted as is). `--max NAME=VALUE` and `--min NAME=VALUE` set one
bound each. Merge rule, bound by bound: command line over file over mission (a `--max` replaces
the mission's max of that metric and keeps its min). Anything else is a `CriteriaError`: an
unknown metric name (the message names the nearest few and points to
`slung analyze --list-metrics`), a limit key
other than min / max, a value that is not a finite number, min above max.

Verdict: a criterion fails when its metric is outside the limits or is not defined for the run
(None: the message gives the reason computed for this run). Every verdict also holds:

- `run.status`, from the run metadata: passes only for the status `ok`; `diverged` and
  `crashed` fail, and so does a log whose status is missing or unknown (nothing says the run
  completed).
- The default limits `DEFAULT_LIMITS`: `stability.max_real_part_1ps <= -1e-7` (the hover
  equilibrium is stable, with the margin `slung check` uses), `swing.growth_rate_1ps <= 0`
  (the swing envelope does not grow over the end of the run) and `reference.completed` true
  (the run did not end before its reference did: the path's end or the last waypoint).
  A default is checked only when its metric is defined (an old log without the stability
  result, or a swing without peaks, skips it) and only when the criteria give no limit on
  that metric: any limit on one of these metrics (mission, --criteria or --max/--min)
  replaces the default whole. That is how a mission relaxes it, e.g.
  `swing.growth_rate_1ps: {max: 0.05}` for a run that ends while the swing is still driven.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace
from typing import Any

from slungcli.analysis.metrics import (
    BOOLEAN_METRICS,
    format_value,
    metric_info,
    metric_names,
)

MetricValue = float | int | None
STATUS_CRITERION = "run.status"
KNOWN_STATUSES = ("ok", "diverged", "crashed")  # only "ok" passes
# `stability.STABLE_MARGIN`: eigenvalues with real part above -margin count as not stable
# (kept here, so that reading a verdict does not import the linearisation)
STABLE_MARGIN_1PS = 1e-7
DEFAULT_SOURCE = "default"
FORMAT_NAME = "slung.analysis"
FORMAT_VERSION = 2  # 2: one shape for one run and for a comparison (runs: [...])


class CriteriaError(ValueError):
    """A criteria mapping, file or option that cannot be used; the message is one line."""


# ---------------------------------------------------------------------------------------------
# Criteria


@dataclass(frozen=True)
class Limit:
    """Inclusive bounds on one metric, and where each bound came from."""

    metric: str
    min: float | None = None
    max: float | None = None
    min_source: str = ""
    max_source: str = ""

    def describe(self, unit: str = "") -> str:
        """'<= 0.01 m', '>= 1', '0.5 .. 2 s'."""
        u = f" {unit}" if unit else ""
        if self.metric in BOOLEAN_METRICS:
            lo = self.min if self.min is not None else 0.0
            hi = self.max if self.max is not None else 1.0
            return "true" if lo >= 1 else "false" if hi < 1 else "true or false"
        if self.min is not None and self.max is not None:
            return f"{format_value(self.min)} .. {format_value(self.max)}{u}"
        if self.max is not None:
            return f"<= {format_value(self.max)}{u}"
        if self.min is not None:
            return f">= {format_value(self.min)}{u}"
        return ""


Criteria = dict[str, Limit]

# Checked when the criteria give no limit on the metric (see the module docstring)
DEFAULT_LIMITS: tuple[tuple[Limit, str], ...] = (
    (Limit("stability.max_real_part_1ps", max=-STABLE_MARGIN_1PS, max_source=DEFAULT_SOURCE),
     "unstable at hover"),
    (Limit("swing.growth_rate_1ps", max=0.0, max_source=DEFAULT_SOURCE), "the swing grows"),
    # issue 19: only for a delivery (the metrics are None otherwise, and then left out)
    (Limit("delivery.touched_down", min=1.0, min_source=DEFAULT_SOURCE),
     "a delivery that never touches down"),
    (Limit("delivery.released", min=1.0, min_source=DEFAULT_SOURCE),
     "a delivery that never releases its load"),
    # a run that ends before its reference does is not judged on a goal it never flew to
    (Limit("reference.completed", min=1.0, min_source=DEFAULT_SOURCE),
     "the run ends before its reference does"),
)
# defaults that are left out of the verdict (not reported as "not applied") where undefined
QUIET_DEFAULTS = ("delivery.touched_down", "delivery.released")


def nearest_metric_names(name: str, n: int = 3) -> list[str]:
    """The metric names nearest `name` (the waypoint patterns among them), best first; a name
    with a known prefix (`swing.`) and nothing near gets that group's first names."""
    import difflib

    names = list(metric_names())
    close = difflib.get_close_matches(name, names, n=n, cutoff=0.6)
    if not close:
        prefix = name.split(".", 1)[0] + "."
        close = [m for m in names if m.startswith(prefix)][:n] or difflib.get_close_matches(
            name, names, n=n, cutoff=0.3)
    return close


def _unknown_metric(name: str, source: str) -> CriteriaError:
    # the nearest few, not the fifty names: `slung analyze --list-metrics` lists them all
    close = nearest_metric_names(name)
    if close and close[0] != name:
        hint = f" (did you mean '{close[0]}'?" + (
            f" nearest also: {', '.join(close[1:])})" if len(close) > 1 else ")")
    else:
        hint = ""
    return CriteriaError(f"{source}: unknown metric '{name}'{hint}; `slung analyze "
                         f"--list-metrics` names every metric")


def _limit_value(raw: Any, where: str) -> float:
    if isinstance(raw, bool) or not isinstance(raw, int | float):
        raise CriteriaError(f"{where}: must be a number, got {raw!r}")
    value = float(raw)
    if not math.isfinite(value):
        raise CriteriaError(f"{where}: must be a finite number, got {raw!r}")
    return value


def _check_known(name: Any, source: str) -> str:
    if not isinstance(name, str):
        raise CriteriaError(f"{source}: metric names must be strings, got {name!r}")
    if name == STATUS_CRITERION:
        raise CriteriaError(f"{source}: '{STATUS_CRITERION}' is always checked (a diverged run "
                            "fails) and takes no limits")
    if metric_info(name) is None:
        raise _unknown_metric(name, source)
    return name


def _check_order(limit: Limit, where: str) -> None:
    if limit.min is not None and limit.max is not None and limit.min > limit.max:
        raise CriteriaError(f"{where}: {limit.metric}: min {format_value(limit.min)} is above max "
                            f"{format_value(limit.max)}")


def parse_criteria(data: Any, source: str = "criteria") -> Criteria:
    """Criteria from a mapping {metric: {max: v, min: v}} (see the module docstring).
    None or an empty mapping is no criteria. `source` names it in messages and in each bound."""
    if data is None:
        return {}
    if not isinstance(data, Mapping):
        raise CriteriaError(f"{source}: criteria must be a mapping of metric name to "
                            f"{{max: VALUE, min: VALUE}}, got {type(data).__name__}")
    out: Criteria = {}
    for name, bounds in data.items():
        name = _check_known(name, source)
        where = f"{source}: {name}"
        if not isinstance(bounds, Mapping) or not bounds:
            raise CriteriaError(f"{where}: must be a mapping with 'max' and / or 'min', e.g. "
                                f"{{max: 0.01}}, got {bounds!r}")
        extra = sorted(str(k) for k in bounds if k not in ("min", "max"))
        if extra:
            raise CriteriaError(f"{where}: unknown limit key '{extra[0]}' (allowed: max, min)")
        lo = _limit_value(bounds["min"], f"{where}.min") if "min" in bounds else None
        hi = _limit_value(bounds["max"], f"{where}.max") if "max" in bounds else None
        limit = Limit(name, lo, hi, source if lo is not None else "",
                      source if hi is not None else "")
        _check_order(limit, source)
        out[name] = limit
    return out


def parse_criteria_yaml(text: str, source: str) -> Criteria:
    """Criteria from the text of a `--criteria FILE.yaml` (`source`: the file name): the mapping,
    optionally under a single top-level `criteria:` key."""
    import yaml

    from slungcli.mission.text import _one_line

    # the mission and sweep files' loader: duplicate keys refused (not the last one kept
    # silently), aliases, depth and integers bounded
    from slungcli.mission.yaml_loader import _UniqueKeyLoader

    try:
        data = yaml.load(text, Loader=_UniqueKeyLoader)
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark or exc.context_mark
        where = f"line {mark.line + 1}, column {mark.column + 1}: " if mark else ""
        problem = _one_line(exc.problem or exc.context or "invalid YAML")
        raise CriteriaError(f"{source}: not valid YAML: {where}{problem}") from None
    except yaml.YAMLError as exc:
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else "invalid YAML"
        raise CriteriaError(f"{source}: not valid YAML: {_one_line(first)}") from None
    except (ValueError, OverflowError, RecursionError) as exc:
        raise CriteriaError(f"{source}: not valid YAML: {_one_line(str(exc))}") from None
    if isinstance(data, Mapping) and list(data.keys()) == ["criteria"]:
        data = data["criteria"]
    return parse_criteria(data, source)


def criteria_from_mission(mission_json: str | Mapping[str, Any], source: str = "mission"
                          ) -> Criteria:
    """The `criteria` section of the resolved mission stored in the log (JSON text or dict)."""
    if isinstance(mission_json, str):
        if not mission_json.strip():
            return {}
        try:
            data = json.loads(mission_json)
        except ValueError:
            raise CriteriaError(f"{source}: the stored mission is not valid JSON") from None
    else:
        data = mission_json
    if not isinstance(data, Mapping):
        return {}
    return parse_criteria(data.get("criteria"), source)


def parse_limit_options(max_options: Sequence[str] = (), min_options: Sequence[str] = (),
                        source: str = "command line") -> Criteria:
    """Criteria from repeated `--max NAME=VALUE` / `--min NAME=VALUE` strings; a later option
    on the same metric and bound wins."""
    out: Criteria = {}
    for flag, options in (("--max", max_options), ("--min", min_options)):
        for option in options:
            name, sep, raw = option.partition("=")
            name, raw = name.strip(), raw.strip()
            if not sep or not name or not raw:
                raise CriteriaError(f"{flag} {option!r}: expected NAME=VALUE, e.g. "
                                    f"{flag} tracking.final_m=0.01")
            _check_known(name, f"{source} ({flag})")
            try:
                value = float(raw)
            except ValueError:
                raise CriteriaError(f"{flag} {option}: '{raw}' is not a number") from None
            if not math.isfinite(value):
                raise CriteriaError(f"{flag} {option}: the limit must be finite")
            old = out.get(name, Limit(name))
            if flag == "--max":
                out[name] = replace(old, max=value, max_source=source)
            else:
                out[name] = replace(old, min=value, min_source=source)
    for limit in out.values():
        _check_order(limit, source)
    return out


def merge_criteria(*layers: Criteria) -> Criteria:
    """Merge criteria bound by bound, later layers winning: merge_criteria(mission, file, cli)."""
    out: Criteria = {}
    for layer in layers:
        for name, limit in layer.items():
            old = out.get(name, Limit(name))
            if limit.min is not None:
                old = replace(old, min=limit.min, min_source=limit.min_source)
            if limit.max is not None:
                old = replace(old, max=limit.max, max_source=limit.max_source)
            out[name] = old
    for limit in out.values():
        sources = " / ".join(s for s in dict.fromkeys((limit.min_source, limit.max_source)) if s)
        _check_order(limit, f"merged criteria ({sources})")
    return out
