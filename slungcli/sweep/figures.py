"""The sweep's figures (`--plots DIR`), through the analysis figures' style and all-or-none
writing:

- `scatter-<metric>.png`: each criterion's metric against each varied key, one panel per key,
  runs within that metric's limits blue, outside red, the limits as dashed lines;
- `hist-<metric>.png`: the metric's histogram over the runs, the limits drawn;
- `heatmap-<metric>.png` (a grid over two keys): the metric over key 1 x key 2, the cells
  outside that metric's limits crossed.

Data spanning more than two decades get log axes; runs where the metric is n/a are counted in
the title ("12 of 35 runs, 23 n/a"), not dropped silently.
"""

from __future__ import annotations

import itertools
import re
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from slungcli.sweep.spec import SweepSpec

PASS_COLOR, FAIL_COLOR, LIMIT_COLOR = "tab:blue", "tab:red", "0.25"


def _safe(name: str) -> str:
    return re.sub(r"[^A-Za-z0-9_.-]+", "_", name)


def _numeric(v: Any) -> bool:
    return isinstance(v, int | float) and not isinstance(v, bool)


def _limits(ax: Any, lo: float | None, hi: float | None, vertical: bool) -> None:
    for value, label in ((lo, "min"), (hi, "max")):
        if value is None:
            continue
        if vertical:
            ax.axvline(value, color=LIMIT_COLOR, ls="--", lw=1.0, label=f"{label} {value:g}")
        else:
            ax.axhline(value, color=LIMIT_COLOR, ls="--", lw=1.0, label=f"{label} {value:g}")


def _within(value: float, lo: float | None, hi: float | None) -> bool:
    """Whether the value meets this metric's own limits (not the run's overall verdict)."""
    return (lo is None or value >= lo) and (hi is None or value <= hi)


def spans_decades(values: Sequence[float], decades: float = 2.0) -> bool:
    """Positive values whose largest is more than 10**decades times the smallest: a linear
    axis would crush all but the largest into its first pixel, so such data get a log axis."""
    if not values or min(values) <= 0.0:
        return False
    return max(values) > 10.0**decades * min(values)


def _title(fig: Any, text: str, y: float) -> None:
    """A figure title wrapped to the figure's width (about 10 characters an inch at 12 pt
    bold), so a long metric name does not run off the figure."""
    import textwrap

    width = max(int(fig.get_figwidth() * 9.5), 20)
    fig.suptitle("\n".join(textwrap.wrap(text, width)), y=y, va="top")


def _runs_said(n_values: int, n_runs: int) -> str:
    """"35 runs", or "23 of 35 runs (12 n/a)": n/a runs are said, never dropped silently."""
    if n_values == n_runs:
        return f"{n_runs} runs"
    return f"{n_values} of {n_runs} runs, {n_runs - n_values} n/a"


def scatter_figure(spec: SweepSpec, rows: list[dict], metric: str, lo: Any, hi: Any
                   ) -> Any | None:
    """The metric against each varied key, one panel per key; each point coloured by whether it
    meets this metric's own limits; log axes for data spanning decades."""
    from slungcli.analysis.figures.style import _figure, _legend, _margins

    keys = [k for k in spec.keys if any(_numeric(r.get(k)) for r in rows)]
    if not keys:
        return None
    defined = [r for r in rows if _numeric(r["metrics"].get(metric))]
    fig = _figure(3.2 * len(keys) + 0.8)
    axes = fig.subplots(len(keys), 1, squeeze=False)[:, 0]
    _title(fig, f"{metric} against the varied keys ({_runs_said(len(defined), len(rows))})",
           0.985)
    _margins(fig, hspace=0.35, top_in=0.8)
    ys_all = [float(r["metrics"][metric]) for r in defined]
    log_y = spans_decades(ys_all)
    for ax, key in zip(axes, keys, strict=True):
        for ok, color, label in ((True, PASS_COLOR, "within its\nlimits"),
                                 (False, FAIL_COLOR, "outside its\nlimits")):
            pts = [(r[key], float(r["metrics"][metric])) for r in defined if _numeric(r.get(key))
                   and _within(float(r["metrics"][metric]), lo, hi) == ok]
            if pts:
                xs, ys = zip(*pts, strict=True)
                ax.scatter(xs, ys, s=12, color=color, alpha=0.75,
                           label=f"{label} ({len(pts)})")
        _limits(ax, lo, hi, vertical=False)
        if log_y:
            ax.set_yscale("log")
        if spans_decades([float(r[key]) for r in rows if _numeric(r.get(key))]):
            ax.set_xscale("log")
        ax.set_xlabel(key)
        ax.set_ylabel(metric + (" (log)" if log_y else ""))
        if len(defined) < len(rows):
            ax.plot([], [], " ", label=f"{len(rows) - len(defined)} n/a runs\n(not drawn)")
        _legend(ax)
    return fig


def histogram_figure(rows: list[dict], metric: str, lo: Any, hi: Any) -> Any | None:
    """The metric's histogram over the runs, its limits drawn; log bins for data spanning
    decades, and a histogram of all-equal values says so."""
    import numpy as np

    from slungcli.analysis.figures.style import _figure, _legend, _margins

    values = [float(r["metrics"][metric]) for r in rows if _numeric(r["metrics"].get(metric))]
    if not values:
        return None
    fig = _figure(3.8)
    ax = fig.subplots()
    _title(fig, f"{metric} over {_runs_said(len(values), len(rows))}", 0.97)
    _margins(fig, top_in=0.8)
    bins = min(40, max(5, len(values) // 5))
    lo_v, hi_v = min(values), max(values)
    if hi_v == lo_v:
        ax.bar([lo_v], [len(values)], width=max(abs(lo_v) * 0.02, 1e-12), color=PASS_COLOR,
               alpha=0.8)
        said = (f"all {len(values)} values equal: {lo_v:.6g}" if len(values) > 1
                else f"one value: {lo_v:.6g}")
        ax.text(0.5, 0.6, said, transform=ax.transAxes,
                ha="center", va="center", fontsize=10,
                bbox={"boxstyle": "round,pad=0.3", "fc": "white", "ec": "0.6"})
    elif spans_decades(values):
        ax.hist(values, bins=np.geomspace(lo_v, hi_v, bins + 1), color=PASS_COLOR, alpha=0.8)
        ax.set_xscale("log")
    else:
        ax.hist(values, bins=bins, color=PASS_COLOR, alpha=0.8)
    # a limit far outside the data is said, not drawn: it would squeeze the data into a bar
    for value, label in ((lo, "min"), (hi, "max")):
        if value is None:
            continue
        if ax.get_xscale() == "log" and value <= 0:
            ax.plot([], [], " ", label=f"{label} {value:g} (off the log axis)")
        else:
            ax.axvline(value, color=LIMIT_COLOR, ls="--", lw=1.0, label=f"{label} {value:g}")
    ax.set_xlabel(metric + (" (log)" if ax.get_xscale() == "log" else ""))
    ax.set_ylabel("runs")
    _legend(ax)
    return fig


def heatmap_figure(spec: SweepSpec, rows: list[dict], metric: str, lo: Any, hi: Any
                   ) -> Any | None:
    """The metric over key 1 x key 2 of a grid; the runs whose metric is outside its limits
    crossed; a log colour scale for data spanning decades."""
    import numpy as np
    from matplotlib.colors import LogNorm

    from slungcli.analysis.figures.style import _figure, _margins

    if spec.method != "grid" or len(spec.vary) != 2:
        return None
    (kx, xs), (ky, ys) = ((v.key, list(v.points)) for v in spec.vary)
    if not all(_numeric(x) for x in xs + ys) or any(
            b <= a for pts in (xs, ys) for a, b in itertools.pairwise(pts)):
        return None  # cells need increasing grid points
    grid = np.full((len(ys), len(xs)), np.nan)
    failed = np.zeros_like(grid, dtype=bool)
    for r in rows:  # grid run index = ix * len(ys) + iy (the first key varies slowest)
        ix, iy = divmod(r["run"], len(ys))
        value = r["metrics"].get(metric)
        if _numeric(value):
            grid[iy, ix] = value
            failed[iy, ix] = not _within(float(value), lo, hi)
    fig = _figure(5.4, 7.5)
    ax = fig.subplots()
    n_def = int(np.isfinite(grid).sum())
    _title(fig, f"{metric} over {kx} x {ky} ({_runs_said(n_def, len(rows))})", 0.97)
    _margins(fig, right_in=1.6, top_in=0.85)
    values = grid[np.isfinite(grid)].tolist()
    norm = LogNorm() if spans_decades(values) else None
    mesh = ax.pcolormesh(_edges(xs), _edges(ys), np.ma.masked_invalid(grid), cmap="viridis",
                         shading="flat", norm=norm)
    fig.colorbar(mesh, ax=ax, label=metric + (" (log)" if norm is not None else ""))
    if n_def < len(rows):
        ax.text(0.01, 0.01, "blank cells: n/a", transform=ax.transAxes, fontsize=8,
                color="0.3")
    jy, jx = np.nonzero(failed)
    if jy.size:
        ax.scatter([xs[j] for j in jx], [ys[j] for j in jy], marker="x", color=FAIL_COLOR,
                   s=28, label=f"outside the limits\nof {metric}")
        ax.legend(loc="upper left", bbox_to_anchor=(1.25, 1.0), borderaxespad=0.0)
    ax.set_xlabel(kx)
    ax.set_ylabel(ky)
    return fig


def _edges(points: list[float]) -> list[float]:
    """Cell edges around sorted grid points (midpoints; half a step beyond the ends)."""
    if len(points) == 1:
        return [points[0] - 0.5, points[0] + 0.5]
    mids = [(a + b) / 2 for a, b in itertools.pairwise(points)]
    return [2 * points[0] - mids[0], *mids, 2 * points[-1] - mids[-1]]


def figures(spec: SweepSpec, rows: list[dict], formats: Sequence[str] = ("png",)
            ) -> dict[str, bytes]:
    """Every figure of the sweep, file name -> bytes, in each of formats (png, pdf, svg)."""
    from slungcli.analysis.figures.style import _style, encoded
    from slungcli.sweep.summary import sweep_criteria

    rows = sorted(rows, key=lambda r: r["run"])
    out: dict[str, bytes] = {}
    with _style():
        for metric, lo, hi in sweep_criteria(spec):
            for prefix, fig in (("scatter", scatter_figure(spec, rows, metric, lo, hi)),
                                ("hist", histogram_figure(rows, metric, lo, hi)),
                                ("heatmap", heatmap_figure(spec, rows, metric, lo, hi))):
                if fig is not None:
                    out.update(encoded(f"{prefix}-{_safe(metric)}", fig, formats))
    return out


def write_figures(spec: SweepSpec, rows: list[dict], out_dir: Path,
                  formats: Sequence[str] = ("png",)) -> list[Path]:
    """Draw and write the figures into out_dir (all or none); OSError on failure."""
    from slungcli.analysis.figures.style import write_figure_set

    return write_figure_set(figures(spec, rows, formats), out_dir)
