"""Runs on this machine: a process pool (`-j N`), or this process for `-j 1`.

Workers are started with the "spawn" method on every platform (the same as macOS and Windows;
no state inherited from the parent, RocketPy #1076), import slung once (the pool initializer)
and receive the spec once. Tasks go out in batches with a bounded number in flight, so memory
does not grow with the number of runs; rows come back in completion order and the table sorts
them by run index.
"""

from __future__ import annotations

import contextlib
import multiprocessing
from collections.abc import Callable, Iterator
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from typing import Any

from slungcli.sweep.runner import Task, init_worker, run_batch
from slungcli.sweep.spec import SweepSpec

IN_FLIGHT_PER_WORKER = 4  # batches queued per worker: enough to keep it busy, bounded memory
START_METHOD = "spawn"


def batches(all_tasks: list[Task], workers: int, max_batch: int = 16) -> list[list[Task]]:
    """Consecutive tasks in batches: a few per worker for an even end, at most max_batch
    (a check takes ~5 ms, so one task per message would spend more on the pipe)."""
    n = len(all_tasks)
    size = max(1, min(max_batch, n // (workers * 8) if workers else n))
    return [all_tasks[i:i + size] for i in range(0, n, size)]


def run_local(spec: SweepSpec, all_tasks: list[Task], jobs: int, logs_dir: str | None,
              on_rows: Callable[[list[dict[str, Any]]], None]) -> None:
    """Run every task; `on_rows(rows)` as each batch finishes (completion order). Ctrl-C
    (KeyboardInterrupt) stops the workers and propagates; rows already given stay given."""
    if jobs <= 1 or len(all_tasks) <= 1:
        for batch in batches(all_tasks, 1, max_batch=1):
            on_rows(run_batch(batch, spec, logs_dir))
        return
    context = multiprocessing.get_context(START_METHOD)
    pool = ProcessPoolExecutor(max_workers=jobs, mp_context=context, initializer=init_worker,
                               initargs=(spec, logs_dir))
    try:
        for rows in _pooled(pool, batches(all_tasks, jobs), jobs * IN_FLIGHT_PER_WORKER):
            on_rows(rows)
    except BaseException:
        _stop(pool)
        raise
    pool.shutdown(wait=True)


def _pooled(pool: ProcessPoolExecutor, work: list[list[Task]], window: int
            ) -> Iterator[list[dict[str, Any]]]:
    pending: set[Future] = set()
    queue = iter(work)
    for batch in queue:
        pending.add(pool.submit(run_batch, batch))
        if len(pending) >= window:
            break
    while pending:
        done, pending = wait(pending, return_when=FIRST_COMPLETED)
        for future in done:
            yield future.result()
            nxt = next(queue, None)
            if nxt is not None:
                pending.add(pool.submit(run_batch, nxt))


def _stop(pool: ProcessPoolExecutor) -> None:
    """Stop the pool now: cancel what has not started, end the worker processes it made."""
    processes = list(getattr(pool, "_processes", {}).values())
    # shutdown() forgets its queues and its manager thread: keep them, to release them below
    queues = [getattr(pool, name, None) for name in ("_call_queue", "_result_queue")]
    manager = getattr(pool, "_executor_manager_thread", None)
    pool.shutdown(wait=False, cancel_futures=True)
    for process in processes:
        if process.is_alive():
            process.terminate()
    for process in processes:
        process.join(timeout=5)
    # The workers are gone: let the pool's manager thread see it and close its queues, so that
    # their semaphores are released here. Left open, the CLI's os._exit skips their finalizers
    # and the resource tracker warns of "leaked semaphore objects" after the one line Ctrl-C
    # prints.
    pool.shutdown(wait=True)
    if manager is not None:
        manager.join(timeout=10)  # it sees the workers gone, and stops using the queues
        if manager.is_alive():
            return  # still busy: its queues are not ours to close
    _release_queues([q for q in queues if q is not None])


def _release_queues(queues: list[Any]) -> None:
    """Close a pool's call and result queues and release their locks and semaphores now
    (each unlinked and unregistered from the resource tracker, as the interpreter's exit would
    do), whatever references still hold them. Only these: another pool of the process is left
    alone."""
    import multiprocessing.util as mp_util

    locks = []
    for queue in queues:
        locks += [getattr(queue, attr, None) for attr in ("_rlock", "_wlock", "_sem")]
        with contextlib.suppress(Exception):
            queue.close()
        if hasattr(queue, "join_thread"):
            with contextlib.suppress(Exception):
                queue.join_thread()
    ours = {id(lock) for lock in locks if lock is not None}
    registry = getattr(mp_util, "_finalizer_registry", {})
    for finalizer in list(registry.values()):
        ref = getattr(finalizer, "_weakref", None)
        if ref is not None and id(ref()) in ours:
            finalizer()  # SemLock._cleanup: sem_unlink and unregister
