"""One run of a sweep, as a worker executes it: the run's mission, its flight (or its hover
check), its metrics and verdict, one row of the results table.

sim mode: `Mission.with_values` (the varied keys, `sim.seed`, the sweep's criteria as the
mission's `criteria.<metric>.max|min`, so that `slung analyze` of the run's log gives the same
verdict) -> `sim.closed_loop.run_loop` in memory (no log unless asked) -> the record (the very
numbers its log would hold) -> `api.analyses.evaluate_record`, the code of `slung analyze`.

check mode: `sim.stability.check_hover` only; the metrics `stability.*` and the verdict over
them (status "ok"; the default stability limit unless the criteria set one).
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from slungcli.mission import Mission, MissionError
from slungcli.sweep.spec import CHECK_METRICS, SweepSpec

STATUS_ERROR = "error"  # the run raised: a bug, or a mission the simulation refused


@dataclass(frozen=True)
class Task:
    """What a worker needs to make run `index`: its seed and varied values."""

    index: int
    seed: int
    values: tuple[tuple[str, Any], ...]


def tasks(spec: SweepSpec, only: set[int] | None = None) -> list[Task]:
    """Every run's task in run-index order (`only`: just those indices)."""
    from slungcli.sweep.sampling import run_seed, sample_values

    out = []
    for k, values in enumerate(sample_values(spec)):
        if only is None or k in only:
            # a listed seed (vary: sim.seed) is the run's seed column, not a varied key too
            seed = values.pop("sim.seed", None)
            out.append(Task(k, run_seed(spec.seed, k) if seed is None else int(seed),
                            tuple(values.items())))
    return out


def _criteria_values(spec: SweepSpec) -> dict[str, float]:
    return {f"criteria.{name}.{bound}": float(v) for name, limits in spec.criteria.items()
            for bound, v in limits.items()}


def task_mission(spec: SweepSpec, task: Task) -> Mission:
    """Run `task.index`'s mission, validated (MissionError naming the sweep file and the run)."""
    values = {**dict(task.values), "sim.seed": task.seed, **_criteria_values(spec)}
    try:
        return spec.mission.with_values(values)
    except MissionError as exc:
        shown = ", ".join(f"{k}={v!r}" for k, v in task.values)
        what = f"{exc.key}: {exc.message}" if exc.key else exc.message
        raise MissionError(spec.source, "vary", f"run {task.index} ({shown}): {what}") from None


def validate_all(spec: SweepSpec, all_tasks: list[Task]) -> None:
    """Validate every run's mission before anything runs (the first bad one raises)."""
    for task in all_tasks:
        task_mission(spec, task)


def log_name(index: int, runs: int) -> str:
    """The log file of run `index` under --logs DIR."""
    return f"run-{index:0{max(4, len(str(runs - 1)))}d}.mcap"


def _failed(results: Any) -> str:
    return ";".join(r.name for r in results if not r.passed and not r.skipped)


def execute(spec: SweepSpec, task: Task, logs_dir: str | None = None) -> dict[str, Any]:
    """Run one task: its row {run, seed, key..., metric..., status, passed, failed_criteria,
    wall_s}. An exception inside the run makes a row with status "error" (and the message
    under failed_criteria) rather than stopping the sweep."""
    start = time.perf_counter()
    row: dict[str, Any] = {"run": task.index, "seed": task.seed, **dict(task.values)}
    try:
        mission = task_mission(spec, task)
        if spec.mode == "check":
            metrics, passed, failed, status = _check(mission)
        else:
            metrics, passed, failed, status = _sim(spec, mission, task, logs_dir)
    except MissionError as exc:
        metrics, passed, failed, status = {}, False, f"error: {exc}", STATUS_ERROR
    except (ValueError, ArithmeticError, RuntimeError) as exc:
        metrics, passed, failed, status = ({}, False, f"error: {type(exc).__name__}: {exc}",
                                           STATUS_ERROR)
    row["metrics"] = metrics
    row.update(status=status, passed=passed, failed_criteria=failed,
               wall_s=time.perf_counter() - start)
    return row


def _sim(spec: SweepSpec, mission: Mission, task: Task, logs_dir: str | None):
    from slungcli.api.analyses import evaluate_record
    from slungcli.sim import closed_loop

    result = closed_loop.run_loop(mission, mission_yaml=mission.yaml_text)
    if logs_dir is not None:
        from slungcli.log.atomic import atomic_output
        from slungcli.log.writer import encode_run

        with atomic_output(Path(logs_dir) / log_name(task.index, spec.runs)) as handle:
            handle.write(encode_run(result.record))
    analysis = evaluate_record(result.record, f"run {task.index}")
    return (dict(analysis.metrics), analysis.passed, _failed(analysis.results),
            result.record.metadata.get("status", "unknown"))


def check_metrics(mission: Mission) -> dict[str, float]:
    """The stability metrics of mode check (`slung check`'s numbers)."""
    from slungcli.sim.stability import check_hover

    report = check_hover(mission)
    swing = report.swing_mode
    return dict(zip(CHECK_METRICS, (float(report.max_real_part), float(swing.frequency_radps),
                                    float(swing.damping_ratio)), strict=True))


def run_criteria(mode: str, mission: Mission) -> dict[str, Any]:
    """The criteria a run is judged by: its mission's (the sweep's merged in by `task_mission`);
    mode check judges only the metrics it computes."""
    from slungcli.analysis.criteria import criteria_from_mission

    criteria = criteria_from_mission(mission.to_dict(), "mission criteria")
    if mode == "check":
        criteria = {k: v for k, v in criteria.items() if k in CHECK_METRICS}
    return criteria


def _check(mission: Mission):
    from slungcli.analysis.verdict import evaluate

    metrics = check_metrics(mission)
    criteria = run_criteria("check", mission)
    verdict = evaluate(metrics, criteria, {"status": "ok"})
    return metrics, verdict.passed, _failed(verdict.results), "ok"


def rejudge(spec: SweepSpec, task: Task, row: dict[str, Any], where: str) -> dict[str, Any]:
    """A row read back for --resume, judged again from its own metrics, status and the sweep's
    criteria: its `passed` and `failed_criteria` cells are not trusted (an edited table must
    not turn a FAIL into a PASS). ValueError naming `where` and the column for a metric that is
    not a number (a boolean metric: not true or false). A row of a run that raised (status
    error) stays failed."""
    from slungcli.analysis.metrics import BOOLEAN_METRICS
    from slungcli.analysis.verdict import evaluate

    if row.get("status") == STATUS_ERROR:
        return {**row, "passed": False}
    metrics = row.get("metrics")
    if not isinstance(metrics, dict):
        raise ValueError(f"{where}: no metrics: remove it or run without --resume")
    for name, value in metrics.items():
        if value is not None and (isinstance(value, bool) != (name in BOOLEAN_METRICS)
                                  or not isinstance(value, int | float)):
            raise ValueError(f"{where}, column {name}: {str(value)[:40]!r} is not a number: "
                             f"remove it or run without --resume")
    verdict = evaluate(metrics, run_criteria(spec.mode, task_mission(spec, task)),
                       {"status": str(row.get("status"))})
    return {**row, "passed": verdict.passed, "failed_criteria": _failed(verdict.results)}


def write_run_log(spec: SweepSpec, index: int, path: str | Path) -> None:
    """`slung sweep FILE --run K -o PATH`: run K's full log, streamed (the bytes --logs writes:
    `run_loop_to_file` writes those of `encode_run(run_loop(m).record)`)."""
    from slungcli.sim import closed_loop

    task = tasks(spec, only={index})[0]
    mission = task_mission(spec, task)
    closed_loop.run_loop_to_file(mission, path, mission_yaml=mission.yaml_text)


# ---------------------------------------------------------------------------------------------
# Worker state: the spec is sent once per worker process (initializer), not with every task

_TUNED: list[bool] = []
# glibc mallopt parameters
_M_TRIM_THRESHOLD, _M_MMAP_THRESHOLD = -1, -3


def tune_malloc() -> None:
    """Keep a run's big arrays in the heap of this worker, so that the next run reuses their
    pages instead of faulting in fresh ones. A run makes and frees tens of arrays of 0.2-2 MB
    (its log chunks, the record, the metrics' temporaries); glibc serves each from a new mmap
    (or returns the top of the heap to the system past the trim threshold), and faulting those
    pages in again cost a scenario-3 run ~7 ms of its ~21 ms outside the kernel (measured, in
    a plain process; the Dask nanny's MALLOC_TRIM_THRESHOLD_=65536, which turns glibc's dynamic
    mmap threshold off, made a run 0.19 s instead of 0.11 s). A 32 MiB mmap threshold and a
    64 MiB trim threshold keep the pages; memory stays bounded (a run's arrays are freed after
    it, and at most 64 MiB of free heap is kept). Once per process; glibc only, elsewhere
    nothing to do."""
    if _TUNED:
        return
    _TUNED.append(True)
    import ctypes
    import sys

    if not sys.platform.startswith("linux"):
        return
    try:
        libc = ctypes.CDLL("libc.so.6")
        libc.mallopt(_M_MMAP_THRESHOLD, 32 << 20)
        libc.mallopt(_M_TRIM_THRESHOLD, 64 << 20)
    except (OSError, AttributeError):  # not glibc (musl has no mallopt)
        pass


_WORKER: dict[str, Any] = {}


def init_worker(spec: SweepSpec, logs_dir: str | None) -> None:
    """Process-pool initializer: keep the spec, ignore Ctrl-C (the parent stops the pool), and
    import what every run needs once."""
    import signal

    signal.signal(signal.SIGINT, signal.SIG_IGN)
    tune_malloc()
    _WORKER["spec"], _WORKER["logs"] = spec, logs_dir
    import slungcli.api.analyses
    import slungcli.sim.closed_loop
    import slungcli.sim.stability  # noqa: F401


def run_batch(batch: list[Task], spec: SweepSpec | None = None,
              logs_dir: str | None = None) -> list[dict[str, Any]]:
    """Execute a batch of tasks in this worker (spec from the initializer unless given)."""
    from slungcli.sim.setup import reusing_hover_checks

    tune_malloc()
    if spec is None:
        spec, logs_dir = _WORKER["spec"], _WORKER["logs"]
    with reusing_hover_checks():  # runs that differ only in seed or criteria: one check
        return [execute(spec, task, logs_dir) for task in batch]
