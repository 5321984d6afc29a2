"""`--format`, shared by the commands that draw figures (`analyze --plots`, `sweep --plots`,
`plan --plot`): which files each figure is written as."""

from __future__ import annotations

from typing import Annotated

import typer

FormatOpt = Annotated[list[str] | None, typer.Option(
    "--format", metavar="png|pdf|svg",
    help="Figure file format (repeatable, or a comma list: --format png,pdf); default png.",
    show_default=False)]


def figure_formats(values: list[str] | None) -> tuple[str, ...]:
    """The formats asked for, png if none; a bad one exits 2 with one line."""
    from slungcli.analysis.figures.style import parse_formats
    from slungcli.cli.common import fail

    try:
        return parse_formats(values)
    except ValueError as exc:
        fail(str(exc))
