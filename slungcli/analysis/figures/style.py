"""The look of every figure (style, sizes, colours), figures and PNG bytes, and writing a set of
figures into a folder.

PNG figures of a run, one per question a user asks, and overlays that compare runs.

The only module that imports matplotlib (the Agg backend, no pyplot, no global state beyond the
backend choice), and the one place outside cli.py that writes files, because matplotlib writes
them. Lines are decimated for drawing only (per-bucket min and max, so peaks survive); metrics
are always computed on every sample, elsewhere.

Every time plot shades the mission phases (tracking, waypoint k, hover) lightly in the background
and names them once, in the top panel.
"""

from __future__ import annotations

import re
from collections.abc import Iterator, Mapping, Sequence
from contextlib import contextmanager, suppress
from pathlib import Path
from typing import Any

DPI = 100
MAX_POINTS = 4000  # drawn points per line; 2 per bucket (min and max)
WIDTH_IN = 10.0
_STYLE = {
    "axes.titlesize": 11,
    "axes.labelsize": 9,
    "xtick.labelsize": 8,
    "ytick.labelsize": 8,
    "legend.fontsize": 8,
    "legend.framealpha": 0.85,
    "axes.grid": True,
    "grid.alpha": 0.3,
    "grid.linewidth": 0.6,
    "lines.linewidth": 1.2,
    "figure.titlesize": 12,
    "figure.titleweight": "bold",
    "savefig.dpi": DPI,
    # no offset or scale labels: an axis reading "1e-5 - 9.9999e-1" hides the values it shows
    "axes.formatter.useoffset": False,
    "svg.hashsalt": "slung",  # the same SVG element ids every time: runs are deterministic
}
FORMATS = ("png", "pdf", "svg")  # what --format accepts; png is the default
_AXIS_COLORS = ("tab:blue", "tab:orange", "tab:green", "tab:red")
_PHASE_COLORS = ("#dbe9f6", "#fde6cf", "#dff2dc", "#f3dcec", "#e9e3f5", "#f6f1d3")
_HOVER_COLOR = "#ececec"
_SLACK_COLOR = "#f4a6a6"
_SETTLED_COLOR = "#bfe5bf"
_PHASE_WAYPOINT_NAME = re.compile(r"^waypoint\s+\d+$", re.IGNORECASE)


def _matplotlib() -> Any:
    import matplotlib

    matplotlib.use("Agg")
    return matplotlib


@contextmanager
def _style() -> Iterator[None]:
    mpl = _matplotlib()
    with mpl.rc_context(_STYLE):
        yield


def _figure(height_in: float, width_in: float = WIDTH_IN) -> Any:
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    # Fixed margins, no layout engine: constrained layout measures every tick label and costs
    # more than drawing the figure.
    fig = Figure(figsize=(width_in, height_in), dpi=DPI)
    FigureCanvasAgg(fig)
    return fig


def _margins(fig: Any, *, left_in: float = 0.85, right_in: float = 1.95, top_in: float = 0.7,
             bottom_in: float = 0.55, hspace: float = 0.12, wspace: float = 0.2) -> None:
    """Margins in inches: room for the title and phase names on top, the legends on the right."""
    w, h = fig.get_size_inches()
    fig.subplots_adjust(left=left_in / w, right=1.0 - right_in / w, top=1.0 - top_in / h,
                        bottom=bottom_in / h, hspace=hspace, wspace=wspace)


def _stacked(n: int, height_in: float, title: str) -> tuple[Any, Any]:
    """A figure of n time panels sharing the time axis, legends outside on the right."""
    fig = _figure(height_in)
    axes = fig.subplots(n, 1, sharex=True, squeeze=False)[:, 0]
    fig.suptitle(title, y=1.0 - 0.12 / height_in, va="top")
    _margins(fig)
    return fig, axes


def _legend(ax: Any, **kwargs: Any) -> Any:
    """Legend outside the panel, on the right: it never hides a curve (none if nothing is
    labelled)."""
    if not ax.get_legend_handles_labels()[0]:
        return None
    return ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0, **kwargs)


def _png(fig: Any) -> bytes:
    """The figure as PNG bytes, in memory: nothing reaches the disk until every figure of the
    set is drawn (see `write_figure_set`)."""
    return encode(fig, "png")


# No creation date in PDF and SVG files: the same run gives the same bytes.
_METADATA = {"png": {"Software": "slung"}, "pdf": {"Creator": "slung", "CreationDate": None},
             "svg": {"Creator": "slung", "Date": None}}


def encode(fig: Any, fmt: str) -> bytes:
    """The figure as bytes of one of FORMATS (png, pdf, svg), in memory."""
    import io

    if fmt not in FORMATS:
        raise ValueError(f"unknown figure format {fmt!r} (one of {', '.join(FORMATS)})")
    buffer = io.BytesIO()
    fig.savefig(buffer, dpi=DPI, format=fmt, metadata=_METADATA[fmt])
    return buffer.getvalue()


def encoded(name: str, fig: Any, formats: Sequence[str] = ("png",)) -> dict[str, bytes]:
    """{name.fmt: bytes} of the figure in each of formats (name without an extension)."""
    return {f"{name}.{fmt}": encode(fig, fmt) for fmt in formats}


def parse_formats(values: Sequence[str] | None) -> tuple[str, ...]:
    """--format values (repeatable, each a comma list) as an ordered tuple of FORMATS, png when
    none is given; ValueError naming a bad one."""
    out: list[str] = []
    for value in values or ():
        for part in str(value).split(","):
            fmt = part.strip().lower().lstrip(".")
            if not fmt:
                continue
            if fmt not in FORMATS:
                raise ValueError(f"--format: {part.strip()!r} is not one of "
                                 f"{', '.join(FORMATS)}")
            if fmt not in out:
                out.append(fmt)
    return tuple(out) or ("png",)


def write_figure_set(figures: Mapping[str, bytes], out_dir: str | Path) -> list[Path]:
    """Write every file of `figures` (name -> bytes) into out_dir, all or none.

    The files go first into a temporary folder beside out_dir (same file system), so a full
    disk fails before anything is moved in; then each is renamed into out_dir, which is created
    if needed. Files of out_dir that the set replaces are moved aside first and put back if any
    step fails, so a failure leaves out_dir as it was: no partial figure set. Raises OSError
    (with the file it was writing) on failure, after cleaning up."""
    import os
    import shutil
    import tempfile

    out = Path(out_dir)
    parent = out.parent if str(out.parent) else Path(".")
    created = False
    if not out.is_dir():
        out.mkdir(parents=True)
        created = True
    stage = Path(tempfile.mkdtemp(prefix=f".{out.name}.", suffix=".part", dir=parent))
    moved: list[Path] = []
    backups: list[tuple[Path, Path]] = []
    try:
        for name, data in figures.items():
            (stage / name).write_bytes(data)
        umask = os.umask(0)
        os.umask(umask)
        for name in figures:
            os.chmod(stage / name, 0o666 & ~umask)  # ordinary files, not mkdtemp's private mode
            target = out / name
            if target.exists():
                backup = stage / f"{name}.old"
                os.replace(target, backup)
                backups.append((backup, target))
            os.replace(stage / name, target)
            moved.append(target)
    except BaseException:
        for target in moved:
            target.unlink(missing_ok=True)
        for backup, target in backups:
            with suppress(OSError):
                os.replace(backup, target)
        if created:
            shutil.rmtree(out, ignore_errors=True)
        shutil.rmtree(stage, ignore_errors=True)
        raise
    shutil.rmtree(stage, ignore_errors=True)
    return [out / name for name in figures]
