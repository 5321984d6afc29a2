"""`slung export`: a log's samples as CSV or Parquet, one row per sample."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Annotated

import typer

from slungcli.cli.common import QuietOpt, app, check_folder, fail, stderr, write_atomic

# ---------------------------------------------------------------------------------------------
# slung export


@app.command()
def export(
    log: Annotated[Path, typer.Argument(help="Log written by `slung sim` (.mcap).",
                                        show_default=False)],
    output: Annotated[Path | None, typer.Option(
        "--output", "-o", help="Table to write: .csv, or .parquet (needs pyarrow). Default: "
        "the log's name + .csv, here.", show_default=False)] = None,
    topics: Annotated[str | None, typer.Option(
        help="Comma-separated topics to export, e.g. /load,/cable (default: every sample "
        "topic; not /scene, /tf or /events).", show_default=False)] = None,
    quiet: QuietOpt = False,
) -> None:
    """Write a log's samples as a table: one row per sample time, one column per field.

    Columns: `time_s`, then the topic and field path, e.g. `load.position.x`,
    `cable.tension_n`, `reference.phase`. Numbers are written exactly (they read back as the
    same float64). Exit 2 for bad input.
    """
    output = output if output is not None else Path(log.stem + ".csv")
    kind = output.suffix.lower()
    if kind not in (".csv", ".parquet"):
        fail(f"{output}: the output must end in .csv or .parquet")
    from slungcli.log import export as exporting
    from slungcli.log import export_formats as formats
    from slungcli.log.schemas import LogError

    if kind == ".parquet":
        try:
            formats.require_pyarrow()
        except ImportError as exc:
            fail(str(exc))
    if not log.exists():
        fail(f"{log}: no such file")
    if not log.is_file():
        fail(f"{log}: not a regular file, not a log")
    if output.exists() and os.path.samefile(output, log):
        fail(f"{output}: is the log itself; choose another output")
    check_folder(output)
    wanted = None
    if topics is not None:
        wanted = [t.strip() for t in topics.split(",") if t.strip()]
        if not wanted:
            fail("--topics: give one or more topics, e.g. /load,/cable")
        wanted = [t if t.startswith("/") else "/" + t for t in wanted]
    try:
        columns = exporting.export_columns(log, wanted)
    except LogError as exc:
        fail(f"{log}: {exc}")
    except OSError as exc:
        fail(f"{log}: cannot read: {exc.strerror}")
    if kind == ".parquet":
        data = formats.to_parquet_bytes(columns)
    else:
        data = formats.to_csv_bytes(columns)
    write_atomic(output, data)
    rows = len(columns["time_s"])
    if not quiet:
        stderr(f"wrote {output} ({rows} rows, {len(columns)} columns, {len(data) / 1e6:.2f} MB)")
