"""`slung.fastest`: the shortest timing of a mission's path within limits on the flown metrics
(`slung plan --fastest`; the search is slungcli/sweep/fastest.py)."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

from slungcli.mission import Mission
from slungcli.sweep.fastest import FastestError, FastestReport, Limit, parse_limits
from slungcli.sweep.fastest import fastest as _search

__all__ = ["FastestError", "FastestReport", "Limit", "fastest"]


def fastest(mission: Mission,
            limits: Sequence[str | Limit] | Mapping[str, Any] | None = None, *,
            profile: str | None = None, seeds: Sequence[int] | str | None = None,
            jobs: int = 1) -> tuple[Mission, FastestReport]:
    """The mission with the fastest timing of its path that meets every limit, and the report.

    `limits`: strings as `--limit` takes them (``"swing.peak_deg=5"``: the metric's usual
    bound, max unless the metric is a minimum like ``tension.min_n``; ``"x<=v"``, ``"x>=v"``),
    `Limit`s, or a criteria mapping ``{"swing.peak_deg": {"max": 5}}``; None: the mission's own
    criteria. `profile`: "smooth", "shaped" or None (both: the shorter wins). `seeds`: every
    seed's run must meet the limits (a sequence, or "0-9"; None: the mission's seed). `jobs`:
    worker processes. `report.met` is False when no duration within the timing's bounds meets
    them: the mission returned is then the closest candidate's. Raises FastestError (a
    ValueError, one line) for unusable input.

        m, report = slung.fastest(slung.scenario(3), ["swing.peak_deg=8",
                                                      "tracking.after_path_max_m=0.1"])
        report.chosen.duration_s, report.binding
    """
    if isinstance(limits, Sequence) and not isinstance(limits, str):
        texts = [x for x in limits if isinstance(x, str)]
        limits = (*parse_limits(texts), *(x for x in limits if isinstance(x, Limit)))
    elif isinstance(limits, str):
        limits = parse_limits([limits])
    if isinstance(seeds, str):
        from slungcli.sweep.fastest import parse_seeds

        seeds = parse_seeds(seeds)
    return _search(mission, limits, profile=profile, seeds=seeds, jobs=jobs)
