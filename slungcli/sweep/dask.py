"""Runs on a Dask cluster: `--dask ADDRESS` (an existing scheduler, `dask scheduler` and
`dask worker ADDRESS` on each machine; every worker needs slung installed) or `--dask local`
(a LocalCluster of -j worker processes, one thread each: the kernel holds the GIL).

The spec is scattered to every worker once; batches of tasks go out with `client.map` and come
back through `as_completed`, so the table's rows do not depend on the order they finish in.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from slungcli.sweep.runner import Task, run_batch
from slungcli.sweep.spec import SweepSpec

DASK_MISSING = ('--dask needs Dask: pip install "slungcli[dask]" (dask[distributed]), or run '
                'on this machine with -j N')


class DaskMissingError(RuntimeError):
    """Dask is not installed (the CLI prints DASK_MISSING and exits 2)."""


class DaskConnectError(ValueError):
    """The scheduler cannot be reached (bad input: one line, exit 2)."""


PROBE_TIMEOUT_S = 2.0  # to connect, then again for the scheduler's first bytes
MAX_HANDSHAKE_BYTES = 1 << 20  # a scheduler's handshake message is a few hundred bytes


def probe_scheduler(address: str, timeout: float = PROBE_TIMEOUT_S) -> None:
    """Fail fast (DaskConnectError, one line) unless a Dask scheduler answers at a tcp://
    `address`: nothing listening (refused at once), a server that says nothing (a web server
    waiting for a request: after `timeout`), or one whose first bytes are not the length of a
    Dask message (an HTTP reply). A scheduler speaks first on a new connection (its handshake:
    an 8-byte little-endian length, then the message), so this reads only that length. Other
    schemes (tls://, ws://, ...) are left to the client's own time-out."""
    import socket
    import struct

    raw = address if "://" in address else f"tcp://{address}"
    scheme, _, rest = raw.partition("://")
    if scheme != "tcp":
        return
    host, sep, port_text = rest.rpartition(":")
    if not sep:
        host, port_text = rest, "8786"
    host = host.strip("[]")
    try:
        port = int(port_text)
        if not 0 < port < 65536:
            raise ValueError
    except ValueError:
        raise DaskConnectError(f"--dask {address}: not an address (give tcp://HOST:PORT, or "
                               f"local)") from None
    where = f"--dask {address}: cannot reach a Dask scheduler there"
    try:
        with socket.create_connection((host, port), timeout=timeout) as conn:
            conn.settimeout(timeout)
            head = b""
            while len(head) < 8:
                chunk = conn.recv(8 - len(head))
                if not chunk:
                    break
                head += chunk
    except ConnectionRefusedError:
        raise DaskConnectError(f"{where} (connection refused: nothing listens)") from None
    except TimeoutError:
        raise DaskConnectError(f"{where} (no answer within {timeout:g} s: a server that waits "
                               f"for a request, or none)") from None
    except OSError as exc:
        raise DaskConnectError(f"{where} ({exc.strerror or exc})") from None
    if len(head) < 8:
        raise DaskConnectError(f"{where} (the server closed the connection without a Dask "
                               f"handshake)")
    (length,) = struct.unpack("<Q", head)
    if not 0 < length <= MAX_HANDSHAKE_BYTES:
        shown = head.decode("ascii", "replace")
        raise DaskConnectError(f"{where} (the server is not one: it answered {shown!r}...)")


def _batch(batch: list[Task], spec: SweepSpec, logs_dir: str | None) -> list[dict[str, Any]]:
    return run_batch(batch, spec, logs_dir)  # tunes malloc in the worker (runner.tune_malloc)


def run_dask(spec: SweepSpec, all_tasks: list[Task], address: str, jobs: int,
             logs_dir: str | None, on_rows: Callable[[list[dict[str, Any]]], None]) -> None:
    """Run every task on Dask; `on_rows(rows)` as each batch finishes."""
    try:
        from dask.distributed import Client, LocalCluster, as_completed
    except ImportError:
        raise DaskMissingError(DASK_MISSING) from None
    from slungcli.sweep.local import batches

    cluster = None
    if address == "local":
        cluster = LocalCluster(n_workers=max(1, jobs), threads_per_worker=1, processes=True,
                               dashboard_address=None, silence_logs=40)
        client = Client(cluster)
    else:
        probe_scheduler(address)
        try:
            client = Client(address, timeout="5s")
        except Exception as exc:  # whatever the far end did: one line, exit 2
            raise DaskConnectError(f"--dask {address}: cannot reach a Dask scheduler there "
                                   f"({' '.join(str(exc).split())})") from None
    try:
        workers = max(1, len(client.scheduler_info().get("workers", {})) or jobs)
        spec_future = client.scatter(spec, broadcast=True)
        work = batches(all_tasks, workers)
        futures = client.map(_batch, work, spec=spec_future, logs_dir=logs_dir, pure=False)
        try:
            for future in as_completed(futures):
                on_rows(future.result())
        except BaseException:
            client.cancel(futures)
            raise
    finally:
        client.close()
        if cluster is not None:
            cluster.close()
