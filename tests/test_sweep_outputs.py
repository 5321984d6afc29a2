"""slung sweep's outputs: figures, Parquet, the Dask hint, --help staying light."""

from __future__ import annotations

import csv
import io
from pathlib import Path

import pytest


@pytest.fixture
def grid_sweep(tmp_path: Path, write_mission, mission_dict) -> Path:
    mission = mission_dict()
    mission["sim"]["duration_s"] = 3.0
    write_mission(mission, "mission.yaml")
    path = tmp_path / "grid.yaml"
    path.write_text("mission: mission.yaml\nmethod: grid\nvary:\n"
                    "  vehicle.load_mass_kg: {values: [0.1, 0.3]}\n"
                    "  vehicle.cable_length_m: {range: [0.5, 1.0, 2]}\n"
                    "criteria: {swing.peak_deg: {max: 90}}\n")
    return path


def test_plots_scatter_histogram_and_grid_heatmap(call_slung, grid_sweep: Path,
                                                  tmp_path: Path) -> None:
    plots = tmp_path / "plots"
    code, _, err = call_slung("sweep", grid_sweep, "-j", "1", "-o", tmp_path / "r.csv",
                              "--plots", plots, "--format", "png,svg")
    assert code == 0, err
    names = sorted(p.name for p in plots.iterdir() if p.suffix == ".png")
    for kind in ("scatter", "hist", "heatmap"):
        assert f"{kind}-swing.peak_deg.png" in names
    assert all((plots / n).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" for n in names)
    svgs = sorted(p.name for p in plots.iterdir() if p.suffix == ".svg")
    assert svgs == [n.replace(".png", ".svg") for n in names]  # --format: each figure in each


def test_parquet_holds_the_csv_values(call_slung, grid_sweep: Path, tmp_path: Path) -> None:
    pq = pytest.importorskip("pyarrow.parquet")
    code, _, err = call_slung("sweep", grid_sweep, "-j", "1", "-o", tmp_path / "r.csv")
    assert code == 0, err
    code, _, err = call_slung("sweep", grid_sweep, "-j", "1", "-o", tmp_path / "r.parquet")
    assert code == 0, err
    table = pq.read_table(tmp_path / "r.parquet").to_pylist()
    rows = list(csv.DictReader(io.StringIO((tmp_path / "r.csv").read_text())))
    assert len(table) == len(rows) == 4
    for got, row in zip(table, rows, strict=True):
        assert list(got)[-1] == "wall_s"
        for name, cell in row.items():
            if name in ("wall_s",):
                continue
            value = got[name]
            if cell == "":
                assert value in (None, ""), name  # undefined metric, or no failure
            elif isinstance(value, bool):
                assert cell == ("true" if value else "false"), name
            elif isinstance(value, int | float):
                assert float(cell) == value, name
            else:
                assert cell == value, name


def test_dask_missing_is_one_line_exit_2(call_slung, grid_sweep: Path, tmp_path: Path,
                                         monkeypatch) -> None:
    import importlib.util

    real = importlib.util.find_spec
    monkeypatch.setattr(importlib.util, "find_spec",
                        lambda name, *a: None if name.startswith("dask") else real(name, *a))
    code, _, err = call_slung("sweep", grid_sweep, "--dask", "local", "-o", tmp_path / "r.csv")
    assert code == 2
    assert err.count("\n") == 1 and 'pip install "slungcli[dask]"' in err


def test_help_does_not_import_the_sweep_machinery(run_python) -> None:
    code, out, err = run_python(
        "import sys; from slungcli.cli import app; "
        "print(sorted(m for m in sys.modules if m.startswith(('numpy', 'scipy', 'dask', "
        "'slungcli.sweep'))))")
    assert code == 0, err
    assert out.strip() == "[]"


def test_the_example_sweep_validates_with_every_run() -> None:
    from slungcli.sweep.runner import tasks, validate_all
    from slungcli.sweep.spec import load_sweep_file

    spec = load_sweep_file(Path(__file__).resolve().parents[1] / "examples" /
                           "sweep-load-cable.yaml")
    assert (spec.method, spec.runs, spec.keys) == (
        "grid", 35, ("vehicle.load_mass_kg", "vehicle.cable_length_m"))
    validate_all(spec, tasks(spec))


def test_a_bad_dask_address_is_one_line_exit_2_and_leaves_nothing(call_slung, grid_sweep: Path,
                                                                   tmp_path: Path) -> None:
    pytest.importorskip("dask.distributed")
    code, _, err = call_slung("sweep", grid_sweep, "--dask", "notanaddress", "-o",
                              tmp_path / "r.csv")
    assert code == 2, err
    assert err.count("\n") == 1 and "--dask notanaddress: cannot reach a Dask scheduler" in err
    assert not list(tmp_path.glob("r.csv*"))
