"""`slung export`: a log's samples as CSV or Parquet, one row per sample."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from slungcli.cli.common import QuietOpt, app, fail, stderr
from slungcli.cli.outputs import check_output, write_atomic

# ---------------------------------------------------------------------------------------------
# slung export


@app.command()
def export(
    log: Annotated[Path | None, typer.Argument(help="Log written by `slung sim` (.mcap).",
                                               show_default=False)] = None,
    output: Annotated[Path | None, typer.Option(
        "--output", "-o", help="Table to write: .csv, or .parquet (needs pyarrow). Default: "
        "the log's name + .csv, here.", show_default=False)] = None,
    parts: Annotated[str | None, typer.Option(
        "--parts", help="Comma-separated parts of /sample to export, e.g. load,cable (default: "
        "all the run has: load, cable, quad, control, reference, motors, wind, measured).",
        show_default=False)] = None,
    fields: Annotated[bool, typer.Option(
        "--fields", help="Print the table of logged fields (name, unit, kind, feature, "
        "description) and exit.")] = False,
    quiet: QuietOpt = False,
) -> None:
    """Write a log's samples as a table: one row per sample time, one column per field.

    Columns: `time_s`, then each field's message path under /sample, e.g. `load.position.x`,
    `quad.orientation.w`, `cable.tension_n`, `reference.phase` (`--fields` lists them).
    Numbers are the log's float64, written exactly (they read back as the same bits). Exit 2
    for bad input.
    """
    from slungcli.log import export as exporting

    if fields:
        typer.echo(exporting.markdown_field_table(), nl=False)
        return
    if log is None:
        fail("give the log to export (or --fields for the table of fields)")
    output = output if output is not None else Path(log.stem + ".csv")
    kind = output.suffix.lower()
    if kind not in (".csv", ".parquet"):
        fail(f"{output}: the output must end in .csv or .parquet")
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
    check_output(output, "-o", [log])  # a folder, too long, the log itself (by identity)
    wanted = None
    if parts is not None:
        wanted = [t.strip() for t in parts.split(",") if t.strip()]
        if not wanted:
            fail("--parts: give one or more parts of /sample, e.g. load,cable")
    notes: list[str] = []
    try:
        columns = exporting.export_columns(log, wanted, notes)
    except LogError as exc:
        fail(f"{log}: {exc}")
    except OSError as exc:
        fail(f"{log}: cannot read: {exc.strerror}")
    for note in notes:
        stderr(f"note: {log}: {note}")
    if kind == ".parquet":
        data = formats.to_parquet_bytes(columns)
    else:
        data = formats.to_csv_bytes(columns)
    write_atomic(output, data, "-o")
    rows = len(columns["time_s"])
    if not quiet:
        stderr(f"wrote {output} ({rows} rows, {len(columns)} columns, {len(data) / 1e6:.2f} MB)")
