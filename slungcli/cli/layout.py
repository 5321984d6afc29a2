"""`slung layout`: write a Foxglove / Lichtblick layout for slung's logs."""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Annotated

import typer

from slungcli.cli.common import QuietOpt, app, check_folder, fail, stderr, write_atomic

# ---------------------------------------------------------------------------------------------
# slung layout


@app.command()
def layout(
    log: Annotated[Path | None, typer.Argument(
        help="A log (.mcap) to fit the layout to: only the topics and fields it has. "
        "Default: the topics `slung sim` writes.", show_default=False,
        metavar="LOG.mcap")] = None,
    output: Annotated[str, typer.Option(
        "--output", "-o", help="Layout file to write (.json), or - for stdout.",
        metavar="FILE.json")] = "slung-layout.json",
    quiet: QuietOpt = False,
) -> None:
    """Write a Foxglove / Lichtblick layout for slung's logs: 3D view, plots, events.

    Open the .mcap log in the app, then Layouts -> Import from file -> this file. The 3D panel
    follows the quadrotor; plots show the swing angle, cable tension, the load's position error,
    the thrust and the body rates; the Log panel lists /events.
    """
    out = None if output == "-" else Path(output)
    if out is not None:
        if out.suffix.lower() != ".json":
            fail(f"{out}: the layout must be a .json file (or - for stdout)")
        if out.is_dir():
            fail(f"{out}: is a folder; give a file name")
        check_folder(out)
    from slungcli.log import layout as viewer_layout

    fields = None
    if log is not None:
        from slungcli.log.reader_summary import read_metadata
        from slungcli.log.schemas import LogError

        if not log.is_file():
            fail(f"{log}: no such file" if not log.exists() else f"{log}: not a log file")
        try:
            with log.open("rb") as handle:
                read_metadata(handle)  # a slung log, complete, with its summary
                handle.seek(0)
                fields = viewer_layout.log_fields(handle)
        except LogError as exc:
            fail(f"{log}: {exc}")
        except OSError as exc:
            fail(f"{log}: cannot read: {exc.strerror}")
    text = viewer_layout.layout_json(viewer_layout.build_layout(fields=fields))
    if out is None:
        sys.stdout.write(text)
        return
    write_atomic(out, text.encode())
    if not quiet:
        stderr(f"wrote {out} (in Foxglove or Lichtblick: Layouts -> Import from file)")
