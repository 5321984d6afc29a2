"""The fastest timing of a path within limits on the flown metrics (`slung plan --fastest`,
`slungcli.fastest`, issue 18).

The timing's shape is kept and scaled in time by c: speed_mps / c, max_accel_mps2 / c^2, so the
smooth profile's duration is c T_1 exactly (and a shaped one's c T_1 plus the shaper's span).
Each candidate c is flown in closed loop with every real-flight feature of the mission, once
per seed, and its metrics are computed as `slung analyze` computes them on its log; a
candidate meets the limits when every seed's run ends ok and meets every limit. The search
brackets the shortest such duration by halving c from the mission's own pace (or doubling it
when that pace fails), then bisects in log c until the passing and the failing durations are
within 1 % of the passing one. The time after the path (sim.duration_s - the path's duration)
is kept, so the metrics over the hover that follows are comparable between candidates.

Candidates run on a process pool (`jobs`, the sweep's spawn start method), one batch of runs
per bisection round: the profiles and seeds of a round in parallel.
"""

from __future__ import annotations

import math
import multiprocessing
from collections.abc import Mapping, Sequence
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, field
from typing import Any

from slungcli.mission import Mission, PathReference

PROFILES = ("smooth", "shaped")
TOLERANCE = 0.01  # the passing and failing durations within 1 % of the passing one
MAX_ROUNDS = 40
BRACKET = 4.0  # the bracketing step in c, before the bisection
INTERPOLATE_BELOW = 1.25  # a bracket narrower than this ratio of c is closed by interpolation
# the timing keys' schema bounds (mission/schema.py): the search stays inside them
SPEED_RANGE = (1e-3, 100.0)
ACCEL_RANGE = (1e-3, 1e3)


class FastestError(ValueError):
    """Input `fastest` cannot use (a limit, a profile, a mission without a path); one line."""


@dataclass(frozen=True)
class Limit:
    metric: str
    bound: str  # "max" | "min"
    value: float
    source: str = "command line"

    def margin(self, value: float | None) -> float:
        """How far inside the limit `value` is, as a fraction of |limit| (or of 1 when the
        limit is 0); negative when it breaks it; -inf when the metric is undefined."""
        if value is None or not math.isfinite(value):
            return -math.inf
        room = self.value - value if self.bound == "max" else value - self.value
        return room / (abs(self.value) or 1.0)

    def text(self) -> str:
        return f"{self.metric} {'<=' if self.bound == 'max' else '>='} {self.value:g}"


def default_bound(metric: str) -> str:
    """The bound a `--limit metric=value` sets: min for the least of something (tension.min_n,
    thrust.min_n: `min_` names), max for everything else (peaks, errors, times, counts)."""
    return "min" if metric.rsplit(".", 1)[-1].startswith("min_") else "max"


def parse_limits(options: Sequence[str]) -> tuple[Limit, ...]:
    """`metric=value` (the metric's usual bound), `metric<=value`, `metric>=value`."""
    from slungcli.analysis.criteria import CriteriaError, _check_known

    out: dict[tuple[str, str], Limit] = {}
    for option in options:
        for sep, bound in (("<=", "max"), (">=", "min"), ("=", None)):  # noqa: B007
            name, found, raw = option.partition(sep)
            if found:
                break
        name, raw = name.strip(), raw.strip()
        if not found or not name or not raw:
            raise FastestError(f"--limit {option!r}: expected METRIC=VALUE (or METRIC<=VALUE, "
                               f"METRIC>=VALUE), e.g. --limit swing.peak_deg=5")
        try:
            _check_known(name, "--limit")
        except CriteriaError as exc:
            raise FastestError(str(exc)) from None
        try:
            value = float(raw)
        except ValueError:
            raise FastestError(f"--limit {option}: '{raw}' is not a number") from None
        if not math.isfinite(value):
            raise FastestError(f"--limit {option}: the limit must be finite")
        bound = bound or default_bound(name)
        out[(name, bound)] = Limit(name, bound, value)
    return tuple(out.values())


def limits_of_criteria(criteria: Mapping[str, Any], source: str = "mission criteria"
                       ) -> tuple[Limit, ...]:
    """The limits of a criteria mapping ({metric: {max: v, min: v}}, a mission's)."""
    from slungcli.analysis.criteria import parse_criteria

    out = []
    for name, limit in parse_criteria(dict(criteria), source).items():
        if limit.max is not None:
            out.append(Limit(name, "max", float(limit.max), source))
        if limit.min is not None:
            out.append(Limit(name, "min", float(limit.min), source))
    return tuple(out)


def parse_seeds(text: str) -> tuple[int, ...]:
    """'0-9', '1,4,7', '0-3,8'."""
    seeds: list[int] = []
    for part in text.split(","):
        lo, dash, hi = part.strip().partition("-")
        try:
            first, last = int(lo), int(hi) if dash else int(lo)
        except ValueError:
            raise FastestError(f"--seeds {text!r}: expected seeds like 0-9 or 1,4,7") from None
        if first < 0 or last < first or last - first > 10_000:
            raise FastestError(f"--seeds {text!r}: a range is LOW-HIGH with 0 <= LOW <= HIGH")
        seeds.extend(range(first, last + 1))
    return tuple(dict.fromkeys(seeds))


# ---------------------------------------------------------------------------------------------
# Candidates


@dataclass(frozen=True)
class Candidate:
    profile: str
    scale: float  # c
    speed_mps: float
    accel_mps2: float
    duration_s: float  # the planned reference's
    values: dict[str, float | None]  # each limited metric, the worst over the seeds
    statuses: tuple[str, ...]  # each seed's run status
    margins: dict[str, float]  # Limit.text() -> margin (negative: broken)

    @property
    def passed(self) -> bool:
        return all(s == "ok" for s in self.statuses) and all(m >= 0 for m in self.margins.values())

    @property
    def margin(self) -> float:
        """The smallest margin (the binding limit's); -inf when a run did not end ok."""
        if any(s != "ok" for s in self.statuses):
            return -math.inf
        return min(self.margins.values())

    @property
    def failing(self) -> list[str]:
        out = [t for t, m in self.margins.items() if m < 0]
        if any(s != "ok" for s in self.statuses):
            out.insert(0, "run.status: " + ", ".join(sorted(set(self.statuses) - {"ok"})))
        return out


@dataclass(frozen=True)
class FastestReport:
    met: bool
    limits: tuple[Limit, ...]
    seeds: tuple[int, ...]
    chosen: Candidate  # the fastest that meets every limit, or the closest when none does
    binding: str  # the limit that binds (fails just faster), or the one the closest breaks
    faster: Candidate | None  # the failing candidate just faster than the chosen one
    candidates: tuple[Candidate, ...]  # every candidate flown, by profile and duration
    best_by_profile: dict[str, Candidate] = field(default_factory=dict)
    swing_mode: tuple[float, float, str] | None = None  # a shaped timing's (w, zeta, source)
    mission_duration_s: float | None = None  # the mission's own timing's, for comparison
    runs: int = 0

    def to_json(self) -> dict[str, Any]:
        def cand(c: Candidate | None) -> dict[str, Any] | None:
            if c is None:
                return None
            return {"profile": c.profile, "scale": c.scale, "speed_mps": c.speed_mps,
                    "max_accel_mps2": c.accel_mps2, "duration_s": c.duration_s,
                    "passed": c.passed, "metrics": c.values, "margins": c.margins,
                    "statuses": list(c.statuses), "failing": c.failing}

        return {
            "met": self.met, "binding": self.binding, "seeds": list(self.seeds),
            "limits": [{"metric": x.metric, "bound": x.bound, "value": x.value,
                        "source": x.source} for x in self.limits],
            "chosen": cand(self.chosen), "faster": cand(self.faster),
            "best_by_profile": {p: cand(c) for p, c in self.best_by_profile.items()},
            "candidates": [cand(c) for c in self.candidates], "runs": self.runs,
        }


def _base_timing(mission: Mission, profile: str) -> tuple[float, float, dict[str, Any]]:
    """(v_1, a_1, shaped keys) of the timing scaled: the mission's own smooth or shaped speed
    and acceleration; for a constant-speed mission, its speed with the acceleration that binds
    at the same time as it (the minimum-jerk shape limited by both at once)."""
    from slungcli.planning.summary import plan_mission
    from slungcli.sim.shaped_mode import resolved

    timing = resolved(mission).reference.timing
    extra: dict[str, Any] = {}
    if profile == "shaped":
        if timing.profile == "shaped":
            mode = timing.swing_mode
            extra = {"shaper": timing.shaper, "swing_frequency_radps": mode.frequency_radps,
                     "swing_damping_ratio": mode.damping_ratio}
        else:
            probe = mission.with_values(_keys("shaped", timing.speed_mps,
                                              timing.max_accel_mps2 or 1.0, {}))
            mode = resolved(probe).reference.timing.swing_mode
            extra = {"shaper": "zvd", "swing_frequency_radps": mode.frequency_radps,
                     "swing_damping_ratio": mode.damping_ratio}
    if timing.max_accel_mps2 is not None:
        return timing.speed_mps, timing.max_accel_mps2, extra
    loose = mission.with_values(_keys("smooth", timing.speed_mps, ACCEL_RANGE[1], {}))
    return timing.speed_mps, plan_mission(loose).max_accel_mps2 * (1 + 1e-9), extra


def _keys(profile: str, speed: float, accel: float, extra: Mapping[str, Any]) -> dict[str, Any]:
    keys = {"reference.timing.profile": profile, "reference.timing.speed_mps": speed,
            "reference.timing.max_accel_mps2": accel}
    for name in ("shaper", "swing_frequency_radps", "swing_damping_ratio"):
        keys[f"reference.timing.{name}"] = extra.get(name)
    return keys


@dataclass
class _Profile:
    """One profile's search: its base timing and the candidates flown so far by scale."""

    name: str
    v1: float
    a1: float
    extra: dict[str, Any]
    c_lo: float  # the fastest scale the timing's bounds allow
    c_hi: float  # the slowest
    c_start: float  # the mission's own pace
    flown: dict[float, Candidate] = field(default_factory=dict)
    done: bool = False

    def mission(self, base: Mission, c: float, margin_s: float) -> Mission:
        from slungcli.planning.path import plan_path

        keys = _keys(self.name, self.v1 / c, self.a1 / (c * c), self.extra)
        m = base.with_values({**keys, "sim.duration_s": 1.0})
        duration = plan_path(m.reference, m.vehicle).duration_s
        return m.with_values({"sim.duration_s": duration + margin_s})

    def next_scale(self) -> float | None:
        """The next c to fly, None when the search is over."""
        if self.done:
            return None
        if not self.flown:
            return min(max(self.c_start, self.c_lo), self.c_hi)
        ok = sorted(c for c, k in self.flown.items() if k.passed)
        bad = sorted(c for c, k in self.flown.items() if not k.passed)
        if not ok:  # slower until one passes
            c = min(bad[-1] * BRACKET, self.c_hi)
            return None if c in self.flown else c
        faster = [c for c in bad if c < ok[0]]
        if not faster:  # faster until one fails
            c = max(ok[0] / BRACKET, self.c_lo)
            return None if c in self.flown else c
        lo, hi = faster[-1], ok[0]
        d_lo, d_hi = self.flown[lo].duration_s, self.flown[hi].duration_s
        if d_hi - d_lo <= TOLERANCE * d_hi:
            return None
        # the duration is linear in c (c T_1, plus a shaper's span): the c of a duration
        slope = (d_hi - d_lo) / (hi - lo)

        def scale_of(duration: float) -> float:
            return lo + (duration - d_lo) / slope

        # where the binding margin crosses 0, by linear interpolation in c (the margins are
        # smooth in c; an undefined metric or a failed run gives no slope: bisection)
        m_lo, m_hi = self.flown[lo].margin, self.flown[hi].margin
        if hi / lo > INTERPOLATE_BELOW:  # too wide for a line through the margins: bisection
            return math.sqrt(lo * hi)
        if math.isfinite(m_lo) and math.isfinite(m_hi) and m_hi > m_lo:
            root = lo + (hi - lo) * (-m_lo) / (m_hi - m_lo)
        else:
            root = math.sqrt(lo * hi)
        # close in from the passing side: when the root is within the tolerance of the passing
        # end, try just inside the tolerance (the search ends if it fails); otherwise aim a
        # little past the root, inside the bracket (regula falsi's stalled end is avoided)
        if d_hi - (slope * (root - lo) + d_lo) <= TOLERANCE * d_hi:
            return scale_of(d_hi * (1.0 - 0.999 * TOLERANCE))
        width = hi - lo
        return min(max(root - 0.1 * width * 0.5, lo + 0.1 * width), hi - 0.1 * width)


def _scale_bounds(v1: float, a1: float) -> tuple[float, float]:
    """c such that speed v1 / c and acceleration a1 / c^2 stay inside the schema's ranges."""
    lo = max(v1 / SPEED_RANGE[1], math.sqrt(a1 / ACCEL_RANGE[1]))
    hi = min(v1 / SPEED_RANGE[0], math.sqrt(a1 / ACCEL_RANGE[0]))
    return lo, hi


def fastest(mission: Mission, limits: Sequence[Limit] | Mapping[str, Any] | None = None,
            profile: str | None = None, seeds: Sequence[int] | None = None, jobs: int = 1
            ) -> tuple[Mission, FastestReport]:
    """The mission with the fastest timing of its path that meets every limit, and the report.

    `limits`: `Limit`s, or a criteria mapping ({metric: {max: v}}); None: the mission's
    criteria. `profile`: "smooth", "shaped" or None (both; the shorter duration wins).
    `seeds`: every seed's run must meet the limits (None: the mission's own seed). When no
    duration within the timing's bounds meets them, the mission returned is the closest
    candidate's and `report.met` is False.
    """
    if not isinstance(mission.reference, PathReference):
        raise FastestError(f"--fastest: a '{mission.reference.kind}' mission has no path to "
                           f"time (a path reference only)")
    if limits is None:
        limits = limits_of_criteria(mission.criteria)
    elif isinstance(limits, Mapping):
        limits = limits_of_criteria(limits, "limits")
    limits = tuple(limits)
    if not limits:
        raise FastestError("--fastest: no limits: give --limit METRIC=VALUE, or a mission with "
                           "criteria")
    profiles = PROFILES if profile is None else (profile,)
    if any(p not in PROFILES for p in profiles):
        raise FastestError(f"--profile: '{profile}' is not one of {', '.join(PROFILES)}")
    seeds = (mission.sim.seed,) if seeds is None else tuple(seeds)
    if not seeds:
        raise FastestError("--seeds: no seeds")
    from slungcli.planning.path import plan_path
    from slungcli.sim.shaped_mode import resolved

    mission = resolved(mission)  # a shaped timing's swing mode, where its keys leave it out
    own = plan_path(mission.reference, mission.vehicle).duration_s
    margin = mission.sim.duration_s - own
    if margin <= 0:
        raise FastestError(f"--fastest: sim.duration_s ({mission.sim.duration_s:g} s) ends "
                           f"before the path does ({own:.4g} s): the search keeps the time "
                           f"after the path, so the mission needs some")
    searches = []
    for name in profiles:
        v1, a1, extra = _base_timing(mission, name)
        lo, hi = _scale_bounds(v1, a1)
        search = _Profile(name, v1, a1, extra, lo, hi, 1.0)
        if mission.reference.timing.profile == "constant-speed":
            # start from the mission's own duration (the paper's 180 s for scenario 3)
            search.c_start = own / _duration(search.mission(mission, 1.0, margin))
        searches.append(search)
    runs = 0
    with _Runner(jobs) as runner:
        for _ in range(MAX_ROUNDS):
            todo = []
            for s in searches:
                c = s.next_scale()
                if c is None:
                    s.done = True
                else:
                    todo.append((s, c, s.mission(mission, c, margin)))
            if not todo:
                break
            tasks = [(m, seed) for _s, _c, m in todo for seed in seeds]
            results = runner.run(tasks, [x.metric for x in limits])
            runs += len(tasks)
            for k, (s, c, m) in enumerate(todo):
                per_seed = results[k * len(seeds):(k + 1) * len(seeds)]
                s.flown[c] = _candidate(s.name, c, m, per_seed, limits)
    return _report(mission, searches, limits, seeds, margin, own, runs)


def _duration(m: Mission) -> float:
    from slungcli.planning.path import plan_path

    return plan_path(m.reference, m.vehicle).duration_s


def _candidate(profile: str, c: float, m: Mission, per_seed: list[tuple[str, dict]],
               limits: Sequence[Limit]) -> Candidate:
    from slungcli.planning.path import plan_path

    values: dict[str, float | None] = {}
    margins: dict[str, float] = {}
    for lim in limits:
        seen = [v.get(lim.metric) for _status, v in per_seed]
        worst = min((lim.margin(v), v) for v in seen)
        margins[lim.text()] = worst[0]
        values.setdefault(lim.metric, worst[1])
    timing = m.reference.timing
    return Candidate(profile, c, timing.speed_mps, float(timing.max_accel_mps2 or 0.0),
                     plan_path(m.reference, m.vehicle).duration_s, values,
                     tuple(s for s, _v in per_seed), margins)


def _report(mission: Mission, searches: list[_Profile], limits, seeds, margin, own, runs
            ) -> tuple[Mission, FastestReport]:
    best: dict[str, Candidate] = {}
    for s in searches:
        ok = [k for k in s.flown.values() if k.passed]
        if ok:
            best[s.name] = min(ok, key=lambda k: k.duration_s)
    everything = tuple(sorted((k for s in searches for k in s.flown.values()),
                              key=lambda k: (k.profile, k.duration_s)))
    if best:
        chosen = min(best.values(), key=lambda k: k.duration_s)
        search = next(s for s in searches if s.name == chosen.profile)
        quicker = [k for c, k in search.flown.items() if c < chosen.scale and not k.passed]
        faster = max(quicker, key=lambda k: k.scale) if quicker else None
        if faster is None:
            binding = ("the timing's bounds (speed_mps <= 100 m/s, max_accel_mps2 <= 1000 "
                       "m/s^2)")
        else:
            broken = {t: m for t, m in faster.margins.items() if m < 0}
            binding = (min(broken, key=broken.get) if broken else faster.failing[0])
        met = True
    else:
        # the closest: the largest binding margin (a failed run has none), then the shortest
        chosen = max(everything, key=lambda k: (k.margin, -k.duration_s))
        faster = None
        binding = min(chosen.margins, key=chosen.margins.get)
        met = False
    search = next(s for s in searches if s.name == chosen.profile)
    out = search.mission(mission, chosen.scale, margin)
    mode = None
    if chosen.profile == "shaped":
        sm = out.reference.timing.swing_mode
        base_mode = mission.reference.timing.swing_mode if (
            mission.reference.timing.profile == "shaped") else None
        source = base_mode.source if base_mode is not None else "hover check"
        mode = (sm.frequency_radps, sm.damping_ratio, source)
    return out, FastestReport(met, tuple(limits), tuple(seeds), chosen, binding, faster,
                              everything, best, mode, own, runs)


# ---------------------------------------------------------------------------------------------
# Flying the candidates: in this process, or on a pool of the sweep's kind


def fly(mission: Mission, seed: int, metrics: Sequence[str]) -> tuple[str, dict]:
    """One closed-loop run of `mission` with `seed`: its status and the metrics asked for, as
    `slung analyze` computes them on its log (the same numbers: the log holds them exactly)."""
    from slungcli.api.analyses import evaluate_record
    from slungcli.sim import closed_loop

    if seed != mission.sim.seed:
        mission = mission.with_values({"sim.seed": seed})
    result = closed_loop.run_loop(mission)
    analysis = evaluate_record(result.record, "candidate")
    status = result.record.metadata.get("status", "unknown")
    return status, {name: analysis.metrics.get(name) for name in metrics}


def _fly_task(task: tuple[Mission, int, tuple[str, ...]]) -> tuple[str, dict]:
    from slungcli.sim.setup import reusing_hover_checks

    mission, seed, metrics = task
    with reusing_hover_checks():
        return fly(mission, seed, metrics)


def _init_worker() -> None:
    import signal

    from slungcli.sweep.runner import tune_malloc

    signal.signal(signal.SIGINT, signal.SIG_IGN)
    tune_malloc()
    import slungcli.api.analyses
    import slungcli.sim.closed_loop  # noqa: F401


class _Runner:
    """Runs (mission, seed) tasks in order: here for jobs 1, else on a spawn process pool
    (the sweep's start method), started once for the whole search."""

    def __init__(self, jobs: int) -> None:
        self.jobs = max(1, int(jobs))
        self.pool: ProcessPoolExecutor | None = None

    def __enter__(self) -> _Runner:
        if self.jobs > 1:
            from slungcli.sweep.local import START_METHOD

            self.pool = ProcessPoolExecutor(
                max_workers=self.jobs, mp_context=multiprocessing.get_context(START_METHOD),
                initializer=_init_worker)
        return self

    def __exit__(self, kind, value, traceback) -> None:
        if self.pool is None:
            return
        if kind is None:
            self.pool.shutdown(wait=True)
        else:
            from slungcli.sweep.local import _stop

            _stop(self.pool)

    def run(self, tasks: list[tuple[Mission, int]], metrics: Sequence[str]
            ) -> list[tuple[str, dict]]:
        work = [(m, seed, tuple(metrics)) for m, seed in tasks]
        if self.pool is None or len(work) == 1:
            return [_fly_task(t) for t in work]
        return list(self.pool.map(_fly_task, work))
