"""The results table: one row per run, CSV or Parquet, and the `.partial` sidecar of an
unfinished sweep.

Columns: `run`, `seed`, each varied key, every metric (in the order `slung analyze` lists
them, over the union of the rows' metrics), `status`, `passed`, `failed_criteria`,
`sweep_sha256` (the sweep's digest: the sweep file's and its mission's text, the same on every
row, so that `--resume` knows a table of this sweep from any other), `wall_s`.
Rows are sorted by run index and every value is a function of the sweep file and the run index,
so the rows are the same bytes for any -j, for Dask and in any completion order, except
`wall_s`, the run's wall-clock time, which is last so that `cut`, pandas or the determinism
test can drop it. Floats are written exactly (repr: they read back as the same float64); an
undefined metric is an empty cell (Parquet: null).

While a sweep runs, each finished row is appended to `RESULTS.partial` (JSON lines after a
header with the sweep's digest); a complete sweep removes it. RESULTS itself is written
atomically at the end only (an interrupted sweep leaves an existing RESULTS as it was), and
`--resume` reads the sidecar back and runs only the missing runs. Without a sidecar (a sweep
killed before it wrote one, a table copied from elsewhere, a finished table), `--resume` reads
the table itself
(`read_table`): its digest column must be this sweep's, and each row's run, seed and varied
values those this sweep gives that run.
"""

from __future__ import annotations

import contextlib
import csv
import io
import json
import os
import re
from pathlib import Path
from typing import Any

DIGEST_COLUMN = "sweep_sha256"
TAIL_COLUMNS = ("status", "passed", "failed_criteria", DIGEST_COLUMN, "wall_s")
PARTIAL_SUFFIX = ".partial"
PARTIAL_FORMAT = "slung-sweep-partial-1"


def metric_columns(rows: list[dict[str, Any]]) -> list[str]:
    """The metric columns: every metric any row has, in first-seen order over the rows sorted
    by run (each row's metrics come in analyze's order)."""
    seen: dict[str, None] = {}
    for row in sorted(rows, key=lambda r: r["run"]):
        for name in row["metrics"]:
            seen.setdefault(name, None)
    return list(seen)


def columns(keys: tuple[str, ...], rows: list[dict[str, Any]]) -> list[str]:
    return ["run", "seed", *keys, *metric_columns(rows), *TAIL_COLUMNS]


def _cell(value: Any) -> str:
    if value is None:
        return ""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return repr(value)
    return str(value)


def _value(row: dict[str, Any], name: str, digest: str) -> Any:
    if name == DIGEST_COLUMN:
        return digest
    if name in row and name != "metrics":
        return row[name]
    return row["metrics"].get(name)


def to_csv(keys: tuple[str, ...], rows: list[dict[str, Any]], digest: str) -> bytes:
    """The table as CSV bytes (\\n line ends, header first, rows by run index)."""
    cols = columns(keys, rows)
    out = io.StringIO()
    writer = csv.writer(out, lineterminator="\n")
    writer.writerow(cols)
    for row in sorted(rows, key=lambda r: r["run"]):
        writer.writerow([_cell(_value(row, c, digest)) for c in cols])
    return out.getvalue().encode()


def to_arrow(keys: tuple[str, ...], rows: list[dict[str, Any]], digest: str):
    """The table as a pyarrow Table (typed columns; None -> null)."""
    import pyarrow as pa

    cols = columns(keys, rows)
    ordered = sorted(rows, key=lambda r: r["run"])
    arrays = {}
    for c in cols:
        values = [_value(r, c, digest) for r in ordered]
        present = [v for v in values if v is not None]
        if c == "passed" or (present and all(isinstance(v, bool) for v in present)):
            kind = pa.bool_()
        elif present and all(isinstance(v, int) and not isinstance(v, bool) for v in present):
            kind = pa.int64()
        elif all(isinstance(v, int | float) and not isinstance(v, bool) for v in present):
            kind = pa.float64()
            values = [None if v is None else float(v) for v in values]
        else:
            kind = pa.string()
            values = [None if v is None else _cell(v) for v in values]
        arrays[c] = pa.array(values, type=kind)
    return pa.table(arrays)


PARQUET_MISSING = ('Parquet needs pyarrow: pip install "slungcli[parquet]" (or write CSV: '
                   '-o results.csv)')


def table_bytes(path: Path, keys: tuple[str, ...], rows: list[dict[str, Any]],
                digest: str) -> bytes:
    """The table's file (.parquet: Parquet, else CSV) as bytes."""
    if path.suffix.lower() == ".parquet":
        import pyarrow.parquet as pq

        buffer = io.BytesIO()
        pq.write_table(to_arrow(keys, rows, digest), buffer)
        return buffer.getvalue()
    return to_csv(keys, rows, digest)


def write_table(path: Path, keys: tuple[str, ...], rows: list[dict[str, Any]],
                digest: str) -> None:
    """Write the table to `path` (.parquet: Parquet, else CSV), atomically."""
    from slungcli.log.atomic import atomic_output

    data = table_bytes(path, keys, rows, digest)
    with atomic_output(path) as handle:
        handle.write(data)


# ---------------------------------------------------------------------------------------------
# The .partial sidecar


def partial_path(results: Path) -> Path:
    return results.with_name(results.name + PARTIAL_SUFFIX)


class Partial:
    """The sidecar of a running sweep: a header line, then one JSON line per finished row
    (floats as repr: exact), flushed as each batch finishes."""

    def __init__(self, results: Path, digest: str, runs: int, rows: list[dict[str, Any]]):
        self.path = partial_path(results)
        self.handle = self.path.open("w", encoding="utf-8")
        try:
            self.handle.write(json.dumps({"format": PARTIAL_FORMAT, "sweep": digest,
                                          "runs": runs}) + "\n")
            self.add(rows)
        except BaseException:  # a full disk: no empty or cut sidecar left behind
            with contextlib.suppress(OSError):
                self.handle.close()
            self.path.unlink(missing_ok=True)
            raise

    def add(self, rows: list[dict[str, Any]]) -> None:
        for row in rows:
            self.handle.write(json.dumps(row, allow_nan=False) + "\n")
        self.handle.flush()

    def close(self, remove: bool) -> None:
        try:
            self.handle.close()
        except OSError:  # a full disk: the rows that reached the file are what it keeps
            if not remove:
                raise
        if remove:
            os.unlink(self.path)


def read_partial(results: Path, digest: str) -> list[dict[str, Any]] | None:
    """The finished rows of an interrupted sweep (None: no sidecar). ValueError (one line) when
    the sidecar belongs to another sweep file or mission, or is not one."""
    path = partial_path(results)
    if not path.exists():
        return None
    rows: dict[int, dict[str, Any]] = {}
    with path.open(encoding="utf-8") as handle:
        try:
            header = json.loads(handle.readline() or "null")
        except ValueError:
            header = None
        if not isinstance(header, dict) or header.get("format") != PARTIAL_FORMAT:
            raise ValueError(f"{path}: not a slung sweep progress file")
        if header.get("sweep") != digest:
            raise ValueError(f"{path}: written by another sweep (the sweep file or its mission "
                             f"changed since): remove it or run without --resume")
        for line in handle:
            try:
                row = json.loads(line)
            except ValueError:
                break  # a line cut short by a kill: that run is run again
            if isinstance(row, dict) and isinstance(row.get("run"), int):
                rows[row["run"]] = row
    return list(rows.values())


# ---------------------------------------------------------------------------------------------
# Reading a results table back (--resume without a sidecar)

_INT_CELL = re.compile(r"-?[0-9]+")


def _parse_cell(cell: str) -> Any:
    """A metric's CSV cell back to its value: the inverse of `_cell` for what metrics hold
    (an empty cell: undefined; an integer; a boolean; a float repr; else the text)."""
    if cell == "":
        return None
    if _INT_CELL.fullmatch(cell):
        return int(cell)
    if cell in ("true", "false"):
        return cell == "true"
    try:
        return float(cell)
    except ValueError:
        return cell


def _csv_records(path: Path) -> tuple[list[str], list[dict[str, Any]]]:
    """(columns, rows as {column: value}) of a results CSV; metrics parsed by `_parse_cell`."""
    with path.open(encoding="utf-8", newline="") as handle:
        reader = csv.reader(handle)
        header = next(reader, None)
        if header is None:
            raise ValueError(f"{path}: empty file, not a slung sweep results table")
        records = []
        for line, cells in enumerate(reader, start=2):
            if len(cells) != len(header):
                raise ValueError(f"{path}: line {line} has {len(cells)} cells, the header "
                                 f"{len(header)} (not a complete slung sweep table)")
            records.append(dict(zip(header, cells, strict=True)))
    return header, records


def _parquet_records(path: Path) -> tuple[list[str], list[dict[str, Any]]]:
    import pyarrow.parquet as pq

    try:
        table = pq.read_table(path)
    except Exception as exc:  # pyarrow raises ArrowInvalid, OSError, ... for a bad file
        raise ValueError(f"{path}: not a Parquet file ({' '.join(str(exc).split())})") from None
    return list(table.column_names), table.to_pylist()


def read_table(results: Path, keys: tuple[str, ...], digest: str,
               expected: dict[int, tuple[int, dict[str, Any]]],
               required: tuple[str, ...] = ()) -> list[dict[str, Any]] | None:
    """The rows of an existing results table (None: no such file), for --resume without a
    sidecar. `expected`: run index -> (seed, varied values) of this sweep's runs. ValueError
    (one line) when the table is not a slung sweep table or belongs to another sweep (its
    digest column, or a row's run, seed or varied values, differ from this sweep's)."""
    if not results.exists():
        return None
    parquet = results.suffix.lower() == ".parquet"
    header, records = _parquet_records(results) if parquet else _csv_records(results)
    fixed = ["run", "seed", *keys]
    tail = list(TAIL_COLUMNS)
    if header[:len(fixed)] != fixed or header[-len(tail):] != tail:
        if DIGEST_COLUMN not in header:
            raise ValueError(f"{results}: not a results table of this sweep (no {DIGEST_COLUMN} "
                             f"column): remove it or run without --resume")
        raise ValueError(f"{results}: its columns are not this sweep's (varied keys "
                         f"{', '.join(keys)}): written by another sweep; remove it or run "
                         f"without --resume")
    metric_names = header[len(fixed):-len(tail)]
    for name in required:  # a criterion's metric: without it no row can be judged again
        if name not in metric_names:
            raise ValueError(f"{results}: no column {name} (a metric the sweep's criteria "
                             f"judge): not a complete table of this sweep; remove it or run "
                             f"without --resume")
    rows: dict[int, dict[str, Any]] = {}
    for record in records:
        if record[DIGEST_COLUMN] != digest:
            raise ValueError(f"{results}: written by another sweep (its {DIGEST_COLUMN} is not "
                             f"this sweep's: the sweep file or its mission changed since): "
                             f"remove it or run without --resume")
        run = record["run"] if parquet else _parse_cell(record["run"])
        if not isinstance(run, int) or isinstance(run, bool) or run not in expected:
            raise ValueError(f"{results}: run {record['run']!r} is not a run of this sweep "
                             f"(0 .. {len(expected) - 1})")
        seed, values = expected[run]
        # Parquet keeps the types (a column of mixed kinds is text); CSV cells are text
        same = [record[k] in ((v, _cell(v)) if parquet else (_cell(v),))
                for k, v in (("seed", seed), *values.items())]
        if not all(same):
            raise ValueError(f"{results}: run {run}'s seed or varied values are not those this "
                             f"sweep gives it: written by another sweep; remove it or run "
                             f"without --resume")
        if parquet:
            metrics = {name: record[name] for name in metric_names}
            passed, wall_s = record["passed"], record["wall_s"]
            status, failed = record["status"], record["failed_criteria"]
        else:
            metrics = {name: _parse_cell(record[name]) for name in metric_names}
            passed, wall_s = record["passed"] == "true", _parse_cell(record["wall_s"])
            status, failed = record["status"], record["failed_criteria"]
        if isinstance(wall_s, bool) or not isinstance(wall_s, int | float):
            raise ValueError(f"{results}: the row of run {run}, column wall_s: "
                             f"{str(wall_s)[:40]!r} is not a number: remove it or run "
                             f"without --resume")
        rows[run] = {"run": run, "seed": seed, **values, "metrics": metrics, "status": status,
                     "passed": passed, "failed_criteria": failed, "wall_s": wall_s}
    return [rows[k] for k in sorted(rows)]
