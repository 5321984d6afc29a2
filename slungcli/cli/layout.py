"""`slung layout`: write a Foxglove / Lichtblick layout for slung's logs."""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Annotated

import typer

from slungcli.cli.common import QuietOpt, app, fail, stderr
from slungcli.cli.outputs import check_output, check_stdout, write_atomic

# ---------------------------------------------------------------------------------------------
# slung layout


@app.command()
def layout(
    log: Annotated[Path | None, typer.Argument(
        help="A log (.mcap) to fit the layout to: only the fields it has (rotor speeds, wind). "
        "Default: the fields every run has.", show_default=False,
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
    if out is None:
        check_stdout("-o")
    else:
        if out.suffix.lower() != ".json":
            fail(f"{out}: the layout must be a .json file (or - for stdout)")
        check_output(out, "-o", [log])
    from slungcli.log import layout as viewer_layout

    features: tuple[str, ...] = ()
    if log is not None:
        from slungcli.log.schemas import LogError

        if not log.is_file():
            fail(f"{log}: no such file" if not log.exists() else f"{log}: not a log file")
        try:
            with log.open("rb") as handle:
                features = viewer_layout.log_features(handle)
        except LogError as exc:
            fail(f"{log}: {exc}")
        except OSError as exc:
            fail(f"{log}: cannot read: {exc.strerror}")
    text = viewer_layout.layout_json(viewer_layout.build_layout(features))
    if out is None:
        sys.stdout.write(text)
        return
    write_atomic(out, text.encode(), "-o")
    if not quiet:
        stderr(f"wrote {out} (in Foxglove or Lichtblick: Layouts -> Import from file)")
