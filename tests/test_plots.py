"""The figures: every file is written, is a PNG of a readable size, and stays small."""

from __future__ import annotations

import dataclasses
import struct
import sys

import numpy as np
import pytest
from synthetic_runs import make_record, path_run, waypoint_run

from slungcli.analysis import compute_metrics, params_from_mission
from slungcli.plots import (
    COMPARISON_FIGURES,
    FIGURES,
    decimation_indices,
    write_comparison_plots,
    write_plots,
)

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"
MAX_BYTES = 150_000  # the budget per figure
MIN_BYTES = 10_000  # a figure with axes, lines and labels is never smaller


def png_size(data: bytes) -> tuple[int, int]:
    """(width, height) from the IHDR chunk, which follows the signature."""
    assert data[:8] == PNG_MAGIC
    assert data[12:16] == b"IHDR"
    return struct.unpack(">II", data[16:24])


def check_pngs(paths, names):
    assert [p.name for p in paths] == [f"{n}.png" for n in names]
    for p in paths:
        data = p.read_bytes()
        width, height = png_size(data)
        assert MIN_BYTES < len(data) < MAX_BYTES, (p.name, len(data))
        assert 800 <= width <= 1300 and 350 <= height <= 950, (p.name, width, height)


@pytest.mark.parametrize("builder", [waypoint_run, path_run], ids=["waypoints", "path"])
def test_write_plots_for_waypoint_and_path_runs(tmp_path, builder):
    rec = builder()
    metrics = compute_metrics(rec, params_from_mission(rec.mission_json))
    out = tmp_path / "plots"
    paths = write_plots(rec, metrics, out, verdict="FAIL: 1 of 2 criteria failed")
    check_pngs(paths, FIGURES)
    assert sorted(p.name for p in out.iterdir()) == sorted(f"{n}.png" for n in FIGURES)


def test_write_plots_on_a_single_phase_run_with_no_masses(tmp_path):
    t = np.arange(0, 501) / 100.0
    rec = make_record(t, mission_json="", metadata={})
    paths = write_plots(rec, compute_metrics(rec), tmp_path, prefix="hover-")
    assert [p.name for p in paths] == [f"hover-{n}.png" for n in FIGURES]
    for p in paths:
        assert p.read_bytes()[:8] == PNG_MAGIC


def test_write_plots_refuses_an_empty_run(tmp_path):
    rec = make_record(np.zeros(0))
    with pytest.raises(ValueError, match="no samples"):
        write_plots(rec, {}, tmp_path)


def test_comparison_plots(tmp_path):
    a = waypoint_run()
    b = dataclasses.replace(a, swing_angle_deg=0.5 * a.swing_angle_deg,
                            tension_n=1.2 * a.tension_n)
    paths = write_comparison_plots([a, b], ["k_swing -2", "k_swing -3"], tmp_path)
    check_pngs(paths, COMPARISON_FIGURES)
    with pytest.raises(ValueError, match="one label per run"):
        write_comparison_plots([a, b], ["only one"], tmp_path)


def test_decimation_keeps_every_peak():
    n = 24_000
    y = np.zeros((n, 2))
    y[12_345, 0] = 5.0  # a one-sample spike in one column
    y[777, 1] = -3.0
    idx = decimation_indices(y, 4000)
    assert idx.size <= 4000 + 2
    assert 12_345 in idx and 777 in idx and 0 in idx and n - 1 in idx
    assert np.all(np.diff(idx) > 0)
    assert decimation_indices(np.arange(10.0)).tolist() == list(range(10))


def test_matplotlib_uses_agg_and_only_plots_imports_it():
    import matplotlib

    assert matplotlib.get_backend().lower() == "agg"
    import slungcli.analysis
    import slungcli.report

    for module in (slungcli.analysis, slungcli.report):
        with open(module.__file__) as f:
            assert "matplotlib" not in f.read()
    assert "slungcli.plots" in sys.modules
