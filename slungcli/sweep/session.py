"""A sweep from start to end: the tasks (minus those a --resume finds done), every run's mission
validated first, the runs on the chosen backend, each finished row kept in the `.partial`
sidecar, the table written atomically at the end only: on Ctrl-C, SIGTERM or an error an
existing table is left untouched and the finished rows stay in the sidecar (--resume)."""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from slungcli.sweep.runner import Task, rejudge, run_criteria, task_mission, tasks, validate_all
from slungcli.sweep.spec import SweepSpec
from slungcli.sweep.table import Partial, partial_path, read_partial, read_table, write_table


@dataclass
class Outcome:
    rows: list[dict[str, Any]]
    complete: bool
    ran: int  # runs made by this invocation
    resumed: int  # rows taken from the sidecar or the existing table
    wall_s: float


def run_sweep(spec: SweepSpec, output: Path, jobs: int = 1, dask: str | None = None,
              logs_dir: Path | None = None, resume: bool = False,
              progress: Callable[[int, int], None] | None = None,
              finish: Callable[[list[dict[str, Any]]], None] | None = None) -> Outcome:
    """Run the sweep, write `output`; raises KeyboardInterrupt with the finished rows in the
    sidecar (`output` untouched), MissionError for a run's bad mission (before
    anything runs), ValueError for a sidecar or table of another sweep.

    finish(rows), when given, is called at the end instead of writing the table (the sidecar is
    removed after it returns, kept if it raises).

    resume: the rows of the `.partial` sidecar, or when there is none, of the table `output`
    itself (complete or not; it must be this sweep's), are kept and only the others run."""
    every = tasks(spec)
    done: list[dict[str, Any]] = []
    if resume:
        kept = read_partial(output, spec.digest)
        source = partial_path(output)
        if kept is None:
            expected = {t.index: (t.seed, dict(t.values)) for t in every}
            required = tuple(run_criteria(spec.mode, task_mission(spec, every[0]))) if every \
                else ()
            kept = read_table(output, spec.keys, spec.digest, expected, required)
            source = output
        # judged again from their metrics: the passed column of a file is not trusted
        by_index = {t.index: t for t in every}
        done = [rejudge(spec, by_index[r["run"]], r, f"{source}: the row of run {r['run']}")
                for r in (kept or []) if r["run"] in by_index]
    finished = {r["run"] for r in done}
    todo: list[Task] = [t for t in every if t.index not in finished]
    validate_all(spec, todo)
    rows = list(done)
    start = time.perf_counter()
    partial = Partial(output, spec.digest, spec.runs, rows)
    total = spec.runs

    def on_rows(batch: list[dict[str, Any]]) -> None:
        rows.extend(batch)
        partial.add(batch)
        if progress is not None:
            progress(len(rows), total)

    if progress is not None:
        progress(len(rows), total)
    logs = str(logs_dir) if logs_dir is not None else None
    try:
        if dask is not None:
            from slungcli.sweep.dask import run_dask

            run_dask(spec, todo, dask, jobs, logs, on_rows)
        else:
            from slungcli.sweep.local import run_local

            run_local(spec, todo, jobs, logs, on_rows)
    except BaseException:
        # The table is written at the end only: an existing one (a complete earlier sweep) is
        # left as it was. The finished rows stay in the sidecar, which --resume reads.
        partial.close(remove=len(rows) == 0)
        raise
    if finish is None:
        write_table(output, spec.keys, rows, spec.digest)
    else:  # the caller writes the table (with its other reports, together)
        try:
            finish(rows)
        except BaseException:
            partial.close(remove=False)  # every finished row is still there: --resume
            raise
    partial.close(remove=True)
    return Outcome(rows, True, len(todo), len(done), time.perf_counter() - start)
