"""`slung sweep --resume` from an edited table or sidecar (issue 16 item 8): the verdict of a
kept row is recomputed from its metrics and the sweep's criteria, never read from its `passed`
cell; a metric cell that is not a number, or a missing criterion column, is refused (exit 2,
one line naming the file, the row and the column), never a TypeError."""

from __future__ import annotations

import csv
import io
import json
from pathlib import Path

import pytest

# mode check (a few ms a run): alpha 15 .. 25, a limit that only some runs meet
SWEEP = """\
scenario: 3
method: grid
mode: check
vary:
  controller.alpha: {range: [15, 25, 5]}
criteria:
  stability.swing_damping_ratio: {min: 0.2}
require:
  pass_rate: 1.0
"""


@pytest.fixture
def swept(call_slung, tmp_path: Path):
    sweep = tmp_path / "s.yaml"
    sweep.write_text(SWEEP)
    table = tmp_path / "r.csv"
    code, _, err = call_slung("sweep", sweep, "-q", "-o", table)
    assert code == 1, err  # some runs fail the damping limit: require not met
    return sweep, table


def _rows(table: Path) -> list[dict[str, str]]:
    return list(csv.DictReader(io.StringIO(table.read_text())))


def _write_rows(table: Path, rows: list[dict[str, str]]) -> None:
    out = io.StringIO()
    writer = csv.DictWriter(out, fieldnames=list(rows[0]), lineterminator="\n")
    writer.writeheader()
    writer.writerows(rows)
    table.write_text(out.getvalue())


def test_a_flipped_passed_column_does_not_meet_require(call_slung, swept) -> None:
    sweep, table = swept
    rows = _rows(table)
    failing = [r["run"] for r in rows if r["passed"] == "false"]
    assert failing and len(failing) < len(rows)
    for r in rows:
        r["passed"], r["failed_criteria"] = "true", ""
    _write_rows(table, rows)
    code, _, err = call_slung("sweep", sweep, "-q", "-o", table, "--resume")
    assert code == 1, err  # still below the required pass rate
    again = _rows(table)
    assert [r["run"] for r in again if r["passed"] == "false"] == failing
    assert all(r["failed_criteria"] == "stability.swing_damping_ratio" for r in again
               if r["run"] in failing)


def test_a_flipped_sidecar_row_is_judged_again(call_slung, swept, tmp_path) -> None:
    sweep, table = swept
    from slungcli.sweep.spec import load_sweep_file
    from slungcli.sweep.table import PARTIAL_FORMAT

    spec = load_sweep_file(sweep)
    rows = _rows(table)
    bad = next(r for r in rows if r["passed"] == "false")
    from slungcli.sweep.spec import CHECK_METRICS

    metrics = {k: float(bad[k]) for k in CHECK_METRICS}
    row = {"run": int(bad["run"]), "seed": int(bad["seed"]),
           "controller.alpha": float(bad["controller.alpha"]), "metrics": metrics,
           "status": "ok", "passed": True, "failed_criteria": "", "wall_s": 0.0}
    sidecar = tmp_path / "r2.csv.partial"
    sidecar.write_text(json.dumps({"format": PARTIAL_FORMAT, "sweep": spec.digest,
                                   "runs": spec.runs}) + "\n" + json.dumps(row) + "\n")
    code, _, err = call_slung("sweep", sweep, "-q", "-o", tmp_path / "r2.csv", "--resume")
    assert code == 1, err
    again = {r["run"]: r for r in _rows(tmp_path / "r2.csv")}
    assert again[bad["run"]]["passed"] == "false"


@pytest.mark.parametrize("value", ["abc", "true", "[1]"])
def test_a_metric_cell_that_is_not_a_number_is_refused(call_slung, swept, value) -> None:
    sweep, table = swept
    rows = _rows(table)
    rows[1]["stability.swing_damping_ratio"] = value
    _write_rows(table, rows)
    before = table.read_bytes()
    code, _, err = call_slung("sweep", sweep, "-q", "-o", table, "--resume")
    lines = err.strip().splitlines()
    assert code == 2 and len(lines) == 1, err
    assert str(table) in lines[0] and f"run {rows[1]['run']}" in lines[0]
    assert "stability.swing_damping_ratio" in lines[0] and "not a number" in lines[0]
    assert table.read_bytes() == before


def test_a_wall_cell_that_is_not_a_number_is_refused(call_slung, swept) -> None:
    sweep, table = swept
    rows = _rows(table)
    rows[0]["wall_s"] = "soon"
    _write_rows(table, rows)
    code, _, err = call_slung("sweep", sweep, "-q", "-o", table, "--resume")
    assert code == 2 and "wall_s" in err and len(err.strip().splitlines()) == 1, err


def test_a_table_without_a_criterion_column_is_refused(call_slung, swept) -> None:
    sweep, table = swept
    column = "stability.swing_damping_ratio"
    rows = [{k: v for k, v in r.items() if k != column} for r in _rows(table)]
    _write_rows(table, rows)
    code, _, err = call_slung("sweep", sweep, "-q", "-o", table, "--resume")
    lines = err.strip().splitlines()
    assert code == 2 and len(lines) == 1, err
    assert "no column stability.swing_damping_ratio" in lines[0]
