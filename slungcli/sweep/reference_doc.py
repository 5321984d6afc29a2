"""`slung sweep --schema`: every key of a sweep file, as `slung mission --schema` gives the
mission's (the values checked by sweep.spec, which this table must name: a test holds them
together)."""

from __future__ import annotations

from slungcli.sweep.spec import (
    DISTRIBUTIONS,
    MAX_RUNS,
    MAX_VALUES,
    METHODS,
    MODES,
    TOP_KEYS,
)

# key, type, meaning, default, allowed
SWEEP_KEYS: tuple[tuple[str, str, str, str, str], ...] = (
    ("mission", "string", "the mission file to vary (a path relative to the sweep file)",
     "one of mission, scenario", "a mission file"),
    ("scenario", "int", "or the paper's scenario N shipped with slung",
     "one of mission, scenario", "1, 2, 3"),
    ("method", "string", "how the runs are drawn", "`random`", ", ".join(METHODS)),
    ("runs", "int", "how many runs (a grid: the product of its values, may be left out; sobol: "
     "a power of 2)", "required but for a grid", f"1 .. {MAX_RUNS}"),
    ("seed", "int", "master seed: run k's sim.seed and draws come from its child k", "`0`",
     "0 .. 2^63 - 1"),
    ("vary", "map", "dotted mission key -> one distribution: `{uniform: [lo, hi]}`, "
     "`{normal: [mean, std]}`, `{values: [...]}`, `{range: [start, stop, count]}`; "
     "`sim.seed: {values: [0, 5, 19]}` lists the runs' seeds instead", "required",
     f"{', '.join(DISTRIBUTIONS)}; at most {MAX_VALUES} values; a grid takes values, range"),
    ("criteria", "map", "limits added to the mission's own, `{metric: {max: v, min: v}}` as "
     "`slung analyze` takes them", "none", "metric names of `slung analyze --list-metrics`"),
    ("require", "map", "`{pass_rate: FRACTION}`: exit 1 below it", "none", "0 .. 1"),
    ("mode", "string", "`sim` flies every run; `check` computes the hover stability only "
     "(`slung check`)", "`sim`", ", ".join(MODES)),
)
assert tuple(k for k, *_ in SWEEP_KEYS) == TOP_KEYS


def sweep_reference() -> str:
    """The sweep file's keys as a Markdown table."""
    lines = ["| key | type | meaning | default | allowed |", "|---|---|---|---|---|"]
    lines += [f"| `{k}` | {t} | {m} | {d} | {a} |" for k, t, m, d, a in SWEEP_KEYS]
    return "\n".join(lines)
