"""The sweep file (`slung sweep SWEEP.yaml`): read safely, every key and value validated.

```yaml
mission: missions/delivery.yaml      # or scenario: 3 (a path is relative to the sweep file)
method: random                       # grid | random | latin-hypercube | sobol
runs: 1000                           # grid: the product of the values instead
seed: 1                              # master seed: each run's sim.seed comes from it by run index
                                     # (or list them: vary: {sim.seed: {values: [0, 5, 19]}})
vary:
  vehicle.load_mass_kg: {uniform: [0.1, 0.4]}
  vehicle.cable_length_m: {values: [0.5, 1.0, 1.5]}
  controller.k_rate: {range: [0.2, 3.0, 15]}          # start, stop, count
  controller.kp[0]: {normal: [-1.75, 0.1]}            # mean, standard deviation
criteria: {swing.peak_deg: {max: 15}}                  # added to the mission's own
require: {pass_rate: 0.95}                             # exit 1 below it
mode: sim                                              # sim, or check (hover stability only)
```

The file goes through the mission reader (`read_mission_file`: a regular UTF-8 file of at most
1 MiB) and its YAML loader (bounded depth, aliases and integers, duplicate keys refused). Every
error is a `MissionError` naming the sweep file and the key: the CLI prints it as one line and
exits 2.
"""

from __future__ import annotations

import hashlib
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from slungcli.mission import Mission, MissionError

METHODS = ("grid", "random", "latin-hypercube", "sobol")
MODES = ("sim", "check")
DISTRIBUTIONS = ("uniform", "normal", "values", "range")
TOP_KEYS = ("mission", "scenario", "method", "runs", "seed", "vary", "criteria", "require",
            "mode")
# top-level keys of a mission file: a mission given as a sweep is said to be one
MISSION_KEYS = frozenset({"vehicle", "controller", "reference", "initial_state", "sim"})
MAX_RUNS = 1_000_000  # a sweep row is ~1 kB in memory; a million runs is a day of CPU anyway
MAX_VALUES = 10_000  # items of one `values` list or points of one `range`
SEED_MAX = 2**63 - 1
# mode: check computes only these metrics (slung check's numbers)
CHECK_METRICS = ("stability.max_real_part_1ps", "stability.swing_frequency_radps",
                 "stability.swing_damping_ratio")


@dataclass(frozen=True)
class Vary:
    """One varied mission key and its distribution."""

    key: str  # dotted mission key, e.g. vehicle.load_mass_kg or controller.kp[0]
    kind: str  # uniform | normal | values | range
    args: tuple  # uniform (lo, hi); normal (mean, std); values (v, ...); range (start, stop, n)

    @property
    def points(self) -> tuple:
        """The discrete values of `values` and `range` (empty for the continuous kinds)."""
        if self.kind == "values":
            return self.args
        if self.kind == "range":
            start, stop, count = self.args
            if count == 1:
                return (float(start),)
            # to 12 significant digits: 0.1 .. 0.4 in 7 gives 0.15, not 0.15000000000000002
            return tuple(float(f"{start + (stop - start) * (j / (count - 1)):.12g}")
                         for j in range(count))
        return ()


@dataclass(frozen=True)
class SweepSpec:
    source: str  # the sweep file, as given
    mission: Mission  # the base mission
    mission_label: str  # "missions/x.yaml" or "scenario 3"
    method: str
    runs: int
    seed: int
    vary: tuple[Vary, ...]
    criteria: dict[str, Any] = field(default_factory=dict)  # {metric: {max/min: v}}
    pass_rate: float | None = None  # require.pass_rate
    mode: str = "sim"
    digest: str = ""  # sha256 of the sweep text and the mission text (for --resume)

    @property
    def keys(self) -> tuple[str, ...]:
        """The varied mission keys, the table's columns after run and seed (a listed sim.seed
        is the seed column)."""
        return tuple(v.key for v in self.vary if v.key != "sim.seed")


def _fail(source: str, key: str, message: str) -> MissionError:
    return MissionError(source, key, message)


def _number(raw: Any) -> bool:
    return (not isinstance(raw, bool) and isinstance(raw, int | float)
            and math.isfinite(float(raw)))


def _int(raw: Any) -> bool:
    return isinstance(raw, int) and not isinstance(raw, bool)


def _parse_yaml(text: str, source: str) -> Any:
    """The mission loader's YAML parsing (files._UniqueKeyLoader) and its error lines."""
    import yaml

    from slungcli.mission.files import _UniqueKeyLoader, _YamlLimitError
    from slungcli.mission.text import _one_line

    try:
        return yaml.load(text, Loader=_UniqueKeyLoader)
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark or exc.context_mark
        where = f"line {mark.line + 1}, column {mark.column + 1}: " if mark else ""
        problem = _one_line(exc.problem or exc.context or "invalid YAML")
        what = "refused" if isinstance(exc, _YamlLimitError) else "YAML syntax error"
        raise _fail(source, "", f"{where}{what}: {problem}") from None
    except yaml.reader.ReaderError as exc:
        raise _fail(source, "", f"not a text file (a sweep is YAML): {_one_line(exc.reason)} "
                    f"at character {exc.position}") from None
    except yaml.YAMLError as exc:
        raise _fail(source, "", f"YAML error: {_one_line(str(exc))}") from None
    except (ValueError, OverflowError, RecursionError) as exc:
        raise _fail(source, "", f"YAML value error: {_one_line(str(exc))}") from None


def load_sweep_file(path: str | Path) -> SweepSpec:
    """Read and validate a sweep file (and its mission); MissionError naming file and key."""
    from slungcli.mission import read_mission_file

    source = str(path)
    text = read_mission_file(path)
    return sweep_from_text(text, source, base_dir=Path(path).parent)


def sweep_from_text(text: str, source: str, base_dir: Path = Path(".")) -> SweepSpec:
    """Parse and validate sweep YAML text (`source` names it in messages)."""
    import difflib

    from slungcli.mission import load_mission_file, scenario_path

    data = _parse_yaml(text, source)
    if data is None:
        raise _fail(source, "", "empty file (a sweep needs mission or scenario, method and vary)")
    if not isinstance(data, dict):
        raise _fail(source, "", f"not a sweep: the top level must be a mapping of keys "
                    f"({', '.join(TOP_KEYS)}), got {type(data).__name__}")
    if MISSION_KEYS & set(data) and "vary" not in data:
        raise _fail(source, "", "this is a mission file; a sweep file needs mission: (the "
                    "mission file's path) or scenario: N, and vary: {KEY: distribution} "
                    "(see `slung sweep --schema`)")
    for name in data:
        if name not in TOP_KEYS:
            near = difflib.get_close_matches(str(name), TOP_KEYS, n=1, cutoff=0.5)
            hint = f"; did you mean '{near[0]}'?" if near else ""
            raise _fail(source, str(name), f"unknown key{hint} (allowed: {', '.join(TOP_KEYS)})")

    # the mission
    has_m, has_s = data.get("mission") is not None, data.get("scenario") is not None
    if has_m == has_s:
        raise _fail(source, "mission", "give exactly one of mission (a mission file) or "
                    "scenario (1, 2 or 3)" + (", not both" if has_m else ""))
    mission_text = ""
    if has_m:
        raw = data["mission"]
        if not isinstance(raw, str) or not raw.strip():
            raise _fail(source, "mission", f"must be the path of a mission file, got {raw!r}")
        path = Path(raw) if Path(raw).is_absolute() else base_dir / raw
        try:
            mission = load_mission_file(path)
        except MissionError as exc:
            raise _fail(source, "mission", str(exc)) from None
        label = str(path)
    else:
        raw = data["scenario"]
        if not _int(raw):
            raise _fail(source, "scenario", f"must be a scenario number (1, 2 or 3), got {raw!r}")
        try:
            mission = load_mission_file(scenario_path(raw))
        except MissionError as exc:
            raise _fail(source, "scenario", exc.message) from None
        label = f"scenario {raw}"
    mission_text = mission.yaml_text

    method = data.get("method", "random")
    if method not in METHODS:
        raise _fail(source, "method", f"unknown method {method!r} (allowed: {', '.join(METHODS)})")
    mode = data.get("mode", "sim")
    if mode not in MODES:
        raise _fail(source, "mode", f"unknown mode {mode!r} (allowed: sim, check)")
    seed = data.get("seed", 0)
    if not _int(seed) or not 0 <= seed <= SEED_MAX:
        raise _fail(source, "seed", f"must be an integer 0 .. 2^63-1, got {seed!r}")

    vary = _vary(data.get("vary"), source, method)
    runs = _runs(data.get("runs"), source, method, vary)
    criteria = _criteria(data.get("criteria"), source, mode)
    pass_rate = _require(data.get("require"), source)
    digest = hashlib.sha256(text.encode() + b"\0" + mission_text.encode()).hexdigest()
    return SweepSpec(source, mission, label, method, runs, seed, vary, criteria, pass_rate,
                     mode, digest)


def _vary(raw: Any, source: str, method: str) -> tuple[Vary, ...]:
    from slungcli.mission.overrides import _DOTTED_KEY

    if not isinstance(raw, dict) or not raw:
        raise _fail(source, "vary", "must be a mapping of dotted mission keys to a distribution, "
                    "e.g. vehicle.load_mass_kg: {uniform: [0.1, 0.4]}")
    out = []
    for key, dist in raw.items():
        where = f"vary.{key}"
        if not isinstance(key, str) or not _DOTTED_KEY.fullmatch(key):
            raise _fail(source, f"vary.{key}", "not a dotted mission key (allowed: section.key, "
                        "section.key[i], e.g. vehicle.load_mass_kg or controller.kp[2])")
        if key == "sim.seed":
            out.append(_seeds(dist, source, where))
            continue
        if key.startswith("criteria"):
            raise _fail(source, where, "criteria are not varied: set limits under criteria:")
        if not isinstance(dist, dict) or len(dist) != 1:
            raise _fail(source, where, f"must be one of {{uniform: [lo, hi]}}, {{normal: [mean, "
                        f"std]}}, {{values: [...]}}, {{range: [start, stop, count]}}, got "
                        f"{dist!r}")
        (kind, args), = dist.items()
        if kind not in DISTRIBUTIONS:
            raise _fail(source, f"{where}.{kind}", f"unknown distribution (allowed: "
                        f"{', '.join(DISTRIBUTIONS)})")
        out.append(_distribution(key, kind, args, source, f"{where}.{kind}"))
        if method == "grid" and kind in ("uniform", "normal"):
            raise _fail(source, f"{where}.{kind}", "a grid takes values or range (a uniform or "
                        "normal distribution has no grid points)")
    return tuple(out)


def _seeds(dist: Any, source: str, where: str) -> Vary:
    """`sim.seed: {values: [0, 5, 19]}`: the runs' seeds listed (a claim "holds for seeds
    0-19" checked as such); without it each run's seed comes from the master seed."""
    args = dist.get("values") if isinstance(dist, dict) and len(dist) == 1 else None
    if not isinstance(args, list) or not args:
        raise _fail(source, where, f"sim.seed takes {{values: [seed, ...]}} (integers), got "
                    f"{dist!r}; leave it out for a seed per run from the master seed (seed:)")
    if len(args) > MAX_VALUES:
        raise _fail(source, where, f"{len(args)} values (allowed: at most {MAX_VALUES})")
    for j, v in enumerate(args):
        if not _int(v) or not 0 <= v <= SEED_MAX:
            raise _fail(source, f"{where}.values[{j}]", f"must be an integer 0 .. 2^63-1, "
                        f"got {v!r}")
    return Vary("sim.seed", "values", tuple(args))


def _distribution(key: str, kind: str, args: Any, source: str, where: str) -> Vary:
    if kind in ("uniform", "normal"):
        if (not isinstance(args, list) or len(args) != 2
                or not all(_number(a) for a in args)):
            what = "[lo, hi]" if kind == "uniform" else "[mean, std]"
            raise _fail(source, where, f"must be two finite numbers {what}, got {args!r}")
        a, b = float(args[0]), float(args[1])
        if kind == "uniform" and not a < b:
            raise _fail(source, where, f"lo {a:g} must be below hi {b:g}")
        if kind == "normal" and not b > 0:
            raise _fail(source, where, f"the standard deviation must be > 0, got {b:g}")
        return Vary(key, kind, (a, b))
    if kind == "values":
        if not isinstance(args, list) or not args:
            raise _fail(source, where, f"must be a non-empty list of values, got {args!r}")
        if len(args) > MAX_VALUES:
            raise _fail(source, where, f"{len(args)} values (allowed: at most {MAX_VALUES})")
        for j, v in enumerate(args):
            if not (_number(v) or isinstance(v, str | bool)):
                raise _fail(source, f"{where}[{j}]", f"must be a number, string or boolean, "
                            f"got {v!r}")
        return Vary(key, kind, tuple(float(v) if _number(v) and not _int(v) else v
                                     for v in args))
    # range
    if (not isinstance(args, list) or len(args) != 3 or not _number(args[0])
            or not _number(args[1]) or not _int(args[2])):
        raise _fail(source, where, f"must be [start, stop, count] (count an integer), got "
                    f"{args!r}")
    if not 1 <= args[2] <= MAX_VALUES:
        raise _fail(source, where, f"count must be 1 .. {MAX_VALUES}, got {args[2]}")
    return Vary(key, kind, (float(args[0]), float(args[1]), int(args[2])))


def _runs(raw: Any, source: str, method: str, vary: tuple[Vary, ...]) -> int:
    if method == "grid":
        product = math.prod(len(v.points) for v in vary)
        if product > MAX_RUNS:
            raise _fail(source, "vary", f"the grid has {product} points (allowed: at most "
                        f"{MAX_RUNS})")
        if raw is not None and raw != product:
            raise _fail(source, "runs", f"a grid runs the product of its values ({product}); "
                        f"leave runs out or give {product}, got {raw!r}")
        return product
    if raw is None:
        raise _fail(source, "runs", f"missing: how many runs the {method} sweep makes")
    if not _int(raw) or not 1 <= raw <= MAX_RUNS:
        raise _fail(source, "runs", f"must be an integer 1 .. {MAX_RUNS}, got {raw!r}")
    if method == "sobol" and raw & (raw - 1):
        raise _fail(source, "runs", f"a Sobol sweep keeps its balance with a power of 2 runs "
                    f"(e.g. {1 << (raw.bit_length() - 1)} or {1 << raw.bit_length()}), got {raw}")
    return raw


def _criteria(raw: Any, source: str, mode: str) -> dict[str, Any]:
    from slungcli.analysis.criteria import CriteriaError, parse_criteria

    if raw is None:
        return {}
    try:
        parse_criteria(raw, f"{source}: criteria")
    except CriteriaError as exc:
        raise _fail(source, "criteria", str(exc).removeprefix(f"{source}: criteria: ")) from None
    if mode == "check":
        for name in raw:
            if name not in CHECK_METRICS:
                raise _fail(source, f"criteria.{name}", f"mode check computes only "
                            f"{', '.join(CHECK_METRICS)}")
    return {str(k): dict(v) for k, v in raw.items()}


def _require(raw: Any, source: str) -> float | None:
    if raw is None:
        return None
    if not isinstance(raw, dict) or set(raw) - {"pass_rate"}:
        extra = sorted(str(k) for k in raw) if isinstance(raw, dict) else []
        bad = next((k for k in extra if k != "pass_rate"), "")
        raise _fail(source, f"require{'.' + bad if bad else ''}",
                    "must be {pass_rate: FRACTION} (the only requirement)")
    rate = raw.get("pass_rate")
    if not _number(rate) or not 0.0 <= float(rate) <= 1.0:
        raise _fail(source, "require.pass_rate", f"must be a fraction 0 .. 1, got {rate!r}")
    return float(rate)
