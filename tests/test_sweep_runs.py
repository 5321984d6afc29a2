"""slung sweep end to end: tables identical for -j 1, -j 2 and Dask, pass-rate gating and exit
codes, --run K, --resume after an interrupt, metrics equal to `slung analyze` of the run's log,
and the log values that a sweep computes without writing the log."""

from __future__ import annotations

import csv
import dataclasses
import io
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml

from slungcli.sweep import session
from slungcli.sweep.spec import load_sweep_file

# a short mission: the test base mission (conftest) flown for 3 s
SWEEP = """\
mission: mission.yaml
method: random
runs: 6
seed: 4
vary:
  vehicle.load_mass_kg: {uniform: [0.1, 0.4]}
  vehicle.cable_length_m: {values: [0.5, 1.0]}
# the runs stop 3 s into the path, on purpose (short): the default reference.completed limit
# (issue 17 A.1) would fail every one, so a limit of its own accepts that
criteria: {swing.peak_deg: {max: LIMIT}, reference.completed: {max: 1}}
require: {pass_rate: RATE}
"""


@pytest.fixture
def sweep_file(tmp_path: Path, write_mission, mission_dict):
    def make(limit: float = 90.0, rate: float = 0.5, duration_s: float = 3.0, **extra) -> Path:
        mission = mission_dict()
        mission["sim"]["duration_s"] = duration_s
        write_mission(mission, "mission.yaml")
        text = SWEEP.replace("LIMIT", repr(limit)).replace("RATE", repr(rate))
        for key, value in extra.items():
            text = text.replace(f"{key}: ", f"{key}: {value} #", 1)
        path = tmp_path / "sweep.yaml"
        path.write_text(text)
        return path
    return make


def _rows(path: Path) -> list[list[str]]:
    """The table without wall_s (the last column, the one that is wall-clock time)."""
    rows = list(csv.reader(io.StringIO(path.read_text())))
    assert rows[0][-1] == "wall_s"
    return [r[:-1] for r in rows]


def test_tables_identical_for_j1_j2(run_slung, sweep_file, tmp_path: Path) -> None:
    path = sweep_file()
    code1, _, err1 = run_slung("sweep", path, "-j", "1", "-o", tmp_path / "j1.csv")
    code2, _, err2 = run_slung("sweep", path, "-j", "2", "-o", tmp_path / "j2.csv")
    assert (code1, code2) == (0, 0), err1 + err2
    one, two = _rows(tmp_path / "j1.csv"), _rows(tmp_path / "j2.csv")
    assert one == two
    assert len(one) == 7 and one[0][:4] == ["run", "seed", "vehicle.load_mass_kg",
                                            "vehicle.cable_length_m"]
    header = one[0]
    assert header[-4:] == ["status", "passed", "failed_criteria", "sweep_sha256"]
    # the sweep's digest on every row: sha256 of the sweep file's text, NUL, the mission's text
    import hashlib

    digest = hashlib.sha256(path.read_bytes() + b"\0" + (tmp_path / "mission.yaml").read_bytes()
                            ).hexdigest()
    assert {r[-1] for r in one[1:]} == {digest}
    assert "swing.peak_deg" in header and "tension.max_n" in header
    assert [r[0] for r in one[1:]] == [str(k) for k in range(6)]
    assert not (tmp_path / "j1.csv.partial").exists()


@pytest.mark.parametrize("method", ["forkserver", "fork"])
def test_tables_identical_under_other_start_methods(sweep_file, tmp_path: Path, monkeypatch,
                                                    method: str) -> None:
    """RocketPy #1076: determinism under every start method (slung uses spawn everywhere)."""
    import multiprocessing

    from slungcli.sweep import local

    if method not in multiprocessing.get_all_start_methods():
        pytest.skip(f"no {method} here")
    spec = load_sweep_file(sweep_file())
    session.run_sweep(spec, tmp_path / "spawn.csv", jobs=2)
    monkeypatch.setattr(local, "START_METHOD", method)
    session.run_sweep(spec, tmp_path / "other.csv", jobs=2)
    assert _rows(tmp_path / "spawn.csv") == _rows(tmp_path / "other.csv")


def test_table_identical_on_dask_local_cluster(sweep_file, tmp_path: Path) -> None:
    pytest.importorskip("dask.distributed")
    spec = load_sweep_file(sweep_file())
    logs = {name: tmp_path / name for name in ("j1", "j2", "dask")}
    for folder in logs.values():
        folder.mkdir()
    local = session.run_sweep(spec, tmp_path / "a.csv", jobs=1, logs_dir=logs["j1"])
    session.run_sweep(spec, tmp_path / "c.csv", jobs=2, logs_dir=logs["j2"])
    start = time.perf_counter()
    try:
        session.run_sweep(spec, tmp_path / "b.csv", jobs=2, dask="local",
                          logs_dir=logs["dask"])
    except OSError as exc:  # a machine that cannot open local ports
        pytest.skip(f"LocalCluster did not start: {exc}")
    assert time.perf_counter() - start < 60
    assert _rows(tmp_path / "a.csv") == _rows(tmp_path / "b.csv")
    assert local.complete
    # every run's log, byte for byte the same with one process, two, or Dask's workers
    names = sorted(p.name for p in logs["j1"].iterdir())
    assert names and all(sorted(p.name for p in f.iterdir()) == names for f in logs.values())
    for name in names:
        data = (logs["j1"] / name).read_bytes()
        assert data == (logs["j2"] / name).read_bytes() == (logs["dask"] / name).read_bytes()


def test_completion_order_does_not_matter(sweep_file, tmp_path: Path, monkeypatch) -> None:
    from slungcli.sweep import local

    spec = load_sweep_file(sweep_file())
    session.run_sweep(spec, tmp_path / "a.csv", jobs=1)
    real = local.run_local

    def reversed_order(spec, tasks, jobs, logs, on_rows):
        got = []
        real(spec, tasks, 1, logs, got.append)
        for rows in reversed(got):
            on_rows(rows)

    monkeypatch.setattr(local, "run_local", reversed_order)
    session.run_sweep(spec, tmp_path / "b.csv", jobs=1)
    assert _rows(tmp_path / "a.csv") == _rows(tmp_path / "b.csv")


def test_pass_rate_gates_the_exit_code(run_slung, sweep_file, tmp_path: Path) -> None:
    # a 0 deg limit on the peak swing fails every run that swings at all
    path = sweep_file(limit=0.0, rate=0.5)
    code, out, err = run_slung("sweep", path, "-j", "1", "-o", tmp_path / "r.csv",
                               "--json", tmp_path / "s.json", "--junit", tmp_path / "j.xml")
    assert code == 1, err
    doc = json.loads((tmp_path / "s.json").read_text())
    assert doc["passed"] == 0 and doc["pass_rate"] == 0.0 and doc["require_met"] is False
    # Wilson interval of 0/6: upper bound z^2/(n+z^2), computed here
    z2 = 1.959963984540054**2
    assert doc["pass_rate_ci95"][0] == 0.0
    assert doc["pass_rate_ci95"][1] == pytest.approx(z2 / (6 + z2), rel=1e-12)
    peak = next(c for c in doc["criteria"] if c["metric"] == "swing.peak_deg")
    assert peak["failed"] == 6 and len(peak["worst"]) == 3
    assert peak["worst"][0]["command"].endswith(f"--run {peak['worst'][0]['run']} -o "
                                                f"run{peak['worst'][0]['run']}.mcap")
    assert peak["worst"][0]["margin"] == -peak["worst"][0]["value"]
    assert "<failure" in (tmp_path / "j.xml").read_text()
    assert "NOT MET" in out
    code, out, err = run_slung("sweep", sweep_file(limit=90.0, rate=1.0), "-j", "1", "-o",
                               tmp_path / "r2.csv")
    assert code == 0, err
    assert "pass rate: 6/6" in out


def test_run_k_reproduces_the_row_and_analyze_agrees(run_slung, sweep_file,
                                                     tmp_path: Path) -> None:
    path = sweep_file()
    logs = tmp_path / "logs"
    code, _, err = run_slung("sweep", path, "-j", "2", "-o", tmp_path / "r.csv", "--logs", logs)
    assert code == 0, err
    table = list(csv.DictReader(io.StringIO((tmp_path / "r.csv").read_text())))
    k = 3
    code, _, err = run_slung("sweep", path, "--run", k, "-o", tmp_path / "run3.mcap")
    assert code == 0, err
    # --run K writes the bytes --logs writes
    assert (tmp_path / "run3.mcap").read_bytes() == (logs / "run-0003.mcap").read_bytes()
    code, out, err = run_slung("analyze", tmp_path / "run3.mcap", "--json", "-")
    assert code == 0, err
    metrics = json.loads(out)["runs"][0]["metrics"]
    row = table[k]
    for name, value in metrics.items():
        cell = row[name]
        if value is None:
            assert cell == "", name
        elif isinstance(value, bool):  # reference.completed: true / false in the table
            assert cell == str(value).lower(), name
        else:
            assert float(cell) == value, name  # exactly: the same float64
    assert row["passed"] == "true"


def test_metrics_equal_analyze_of_the_written_log(tmp_path: Path, mission_dict) -> None:
    """In process, on the paper's scenario 2 (large swing, slack-free) cut to 8 s."""
    import slungcli as slung
    from slungcli.sweep.runner import Task, execute

    text = ("scenario: 2\nmethod: grid\nvary:\n  vehicle.load_mass_kg: {values: [0.146]}\n")
    path = tmp_path / "s.yaml"
    path.write_text(text)
    spec = load_sweep_file(path)
    spec = dataclasses.replace(spec, mission=spec.mission.with_values({"sim.duration_s": 8.0}))
    row = execute(spec, Task(0, 5, (("vehicle.load_mass_kg", 0.146),)), str(tmp_path))
    log = tmp_path / "run-0000.mcap"
    expected = slung.analyze(log)
    assert row["metrics"] == expected.metrics
    assert row["passed"] == expected.passed


def test_resume_after_an_interrupt_equals_an_uninterrupted_sweep(sweep_file,
                                                                tmp_path: Path) -> None:
    spec = load_sweep_file(sweep_file())
    session.run_sweep(spec, tmp_path / "whole.csv", jobs=1)
    out = tmp_path / "cut.csv"

    def stop_after_three(done: int, total: int) -> None:
        if done >= 3:
            raise KeyboardInterrupt

    out.write_bytes(b"an earlier table\n")
    with pytest.raises(KeyboardInterrupt):
        session.run_sweep(spec, out, jobs=1, progress=stop_after_three)
    # the finished rows are in the sidecar; the table is written at the end only (issue 16)
    assert len((tmp_path / "cut.csv.partial").read_text().splitlines()) == 1 + 3
    assert out.read_bytes() == b"an earlier table\n"
    outcome = session.run_sweep(spec, out, jobs=2, resume=True)
    assert (outcome.ran, outcome.resumed) == (3, 3)
    assert _rows(out) == _rows(tmp_path / "whole.csv")
    assert not (tmp_path / "cut.csv.partial").exists()


def test_real_ctrl_c_exits_130_and_resume_completes(run_slung, sweep_file,
                                                    tmp_path: Path) -> None:
    path = sweep_file(duration_s=10.0)
    path.write_text(path.read_text().replace("runs: 6", "runs: 160"))
    out = tmp_path / "r.csv"
    out.write_bytes(b"an earlier table\n")  # left as it was by the interrupt (issue 16)
    env = {**os.environ, "PYTHONPATH": str(Path(__file__).resolve().parents[1])}
    proc = subprocess.Popen([sys.executable, "-m", "slungcli", "sweep", str(path), "-j", "2",
                             "-o", str(out)], env=env, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    partial = tmp_path / "r.csv.partial"
    try:
        deadline = time.time() + 60
        while time.time() < deadline:
            if partial.exists() and len(partial.read_text().splitlines()) > 5:
                break
            time.sleep(0.02)
        assert proc.poll() is None, proc.communicate()
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode == 130, err
    assert "Traceback" not in err and "--resume" in err
    assert partial.exists()  # the finished rows are there
    assert out.read_bytes() == b"an earlier table\n"
    finished = len(partial.read_text().splitlines()) - 1
    assert 1 < finished < 161
    assert f"{finished} finished runs kept in {partial}" in err
    code, _, err = run_slung("sweep", path, "-j", "2", "-o", out, "--resume")
    assert code == 0, err
    assert not partial.exists()
    code, _, err = run_slung("sweep", path, "-j", "2", "-o", tmp_path / "whole.csv")
    assert code == 0, err
    # byte for byte but for the wall-clock column
    assert _rows(out) == _rows(tmp_path / "whole.csv")


def _strip_wall(path: Path) -> bytes:
    """The table's bytes without its last column (wall_s)."""
    out = io.StringIO()
    csv.writer(out, lineterminator="\n").writerows(_rows(path))
    return out.getvalue().encode()


def test_resume_from_a_table_without_sidecar(call_slung, sweep_file, tmp_path: Path) -> None:
    path = sweep_file()
    whole = tmp_path / "whole.csv"
    code, _, err = call_slung("sweep", path, "-j", "1", "-o", whole)
    assert code == 0, err
    # a finished table: nothing runs, the file keeps its bytes (wall_s too)
    before = whole.read_bytes()
    code, out, err = call_slung("sweep", path, "-j", "1", "-o", whole, "--resume")
    assert code == 0, err
    assert whole.read_bytes() == before
    assert "6 resumed" in out
    # a table missing runs 1 and 4 (no sidecar): those two run, the others are kept
    lines = before.decode().splitlines(keepends=True)
    cut = tmp_path / "cut.csv"
    cut.write_text("".join(line for j, line in enumerate(lines) if j not in (2, 5)))
    spec = load_sweep_file(path)
    outcome = session.run_sweep(spec, cut, jobs=1, resume=True)
    assert (outcome.ran, outcome.resumed) == (2, 4)
    assert _strip_wall(cut) == _strip_wall(whole)
    after = cut.read_text().splitlines(keepends=True)
    assert [after[j] for j in (0, 1, 3, 4, 6)] == [lines[j] for j in (0, 1, 3, 4, 6)]
    assert not (tmp_path / "cut.csv.partial").exists()


def test_resume_from_a_parquet_table_without_sidecar(sweep_file, tmp_path: Path) -> None:
    pq = pytest.importorskip("pyarrow.parquet")
    from slungcli.sweep.table import write_table

    spec = load_sweep_file(sweep_file())
    whole = session.run_sweep(spec, tmp_path / "whole.parquet", jobs=1)
    out = tmp_path / "cut.parquet"
    # a table of the first two runs (an interrupted sweep no longer writes one: issue 16)
    write_table(out, spec.keys, whole.rows[:2], spec.digest)
    outcome = session.run_sweep(spec, out, jobs=1, resume=True)
    assert (outcome.ran, outcome.resumed) == (4, 2)
    a, b = pq.read_table(out), pq.read_table(tmp_path / "whole.parquet")
    assert a.schema == b.schema
    assert a.drop(["wall_s"]).to_pylist() == b.drop(["wall_s"]).to_pylist()


def test_resume_refuses_a_table_of_another_sweep(call_slung, sweep_file, tmp_path: Path
                                                 ) -> None:
    table = tmp_path / "r.csv"
    code, _, err = call_slung("sweep", sweep_file(limit=90.0), "-j", "1", "-o", table)
    assert code == 0, err
    before = table.read_bytes()
    # the same keys and runs, another criterion: another sweep
    code, _, err = call_slung("sweep", sweep_file(limit=45.0), "-j", "1", "-o", table, "--resume")
    assert code == 2, err
    assert err.count("\n") == 1 and err.startswith(f"slung: error: {table}: written by another "
                                                   f"sweep"), err
    assert table.read_bytes() == before and not (tmp_path / "r.csv.partial").exists()
    # a row whose seed is not this sweep's run's
    lines = before.decode().splitlines(keepends=True)
    cells = lines[3].split(",")
    cells[1] = str(int(cells[1]) + 1)
    table.write_text("".join([*lines[:3], ",".join(cells), *lines[4:]]))
    code, _, err = call_slung("sweep", sweep_file(limit=90.0), "-j", "1", "-o", table,
                              "--resume")
    assert code == 2 and err.count("\n") == 1 and "run 2's seed or varied values" in err, err
    # any other CSV
    table.write_text("a,b\n1,2\n")
    code, _, err = call_slung("sweep", sweep_file(limit=90.0), "-j", "1", "-o", table,
                              "--resume")
    assert code == 2 and err.count("\n") == 1 and "no sweep_sha256 column" in err, err


BAD = [
    ("scenario: 3\nmethod: grid\nvary: {vehicle.load_mass_kg: {uniform: [0.1, 0.4]}}\n",
     "vary.vehicle.load_mass_kg.uniform: a grid takes values or range"),
    ("scenario: 3\nmethod: random\nvary: {vehicle.load_mass_kg: {uniform: [0.1, 0.4]}}\n",
     "runs: missing"),
    ("scenario: 3\nmethod: sobol\nruns: 10\nvary: {vehicle.load_mass_kg: {uniform: [0.1, 1]}}\n",
     "runs: a Sobol sweep keeps its balance with a power of 2 runs"),
    ("scenario: 3\nmethod: random\nruns: 2\nvary: {vehicle.load_mass_kg: {uniform: [0.4, 0.1]}}\n",
     "lo 0.4 must be below hi 0.1"),
    ("scenario: 3\nmethod: random\nruns: 2\nvary: {vehicle.mass_kg: {uniform: [0.1, 0.4]}}\n",
     "vary: run 0"),
    ("scenario: 3\nmethod: random\nruns: 2\nvary: {vehicle.load_mass_kg: {uniform: [-1, 0.1]}}\n",
     "vary: run 0"),
    ("scenario: 3\nmethod: grid\nvary: {vehicle.load_mass_kg: {values: [0.1]}}\nrequire: "
     "{pass_rate: 1.5}\n", "require.pass_rate: must be a fraction 0 .. 1"),
    ("scenario: 3\nmethod: grid\nvary: {vehicle.load_mass_kg: {values: [0.1]}}\ncriteria: "
     "{swing.peek_deg: {max: 1}}\n", "criteria:"),
    ("scenario: 3\nmethod: grid\nvary: {vehicle.load_mass_kg: {values: [0.1]}}\nmode: check\n"
     "criteria: {swing.peak_deg: {max: 1}}\n", "criteria.swing.peak_deg: mode check computes"),
    ("scenario: 3\nmethod: grid\nvary: {vehicle.load_mass_kg: {values: [0.1]}}\nvarry: 1\n",
     "varry: unknown key; did you mean 'vary'?"),
    ("scenario: 3\nmission: m.yaml\nmethod: grid\nvary: {vehicle.load_mass_kg: {values: [1]}}\n",
     "mission: give exactly one of mission"),
    ("scenario: 9\nmethod: grid\nvary: {vehicle.load_mass_kg: {values: [0.1]}}\n",
     "scenario: no such scenario"),
    ("scenario: 3\nmethod: montecarlo\nruns: 3\nvary: {vehicle.load_mass_kg: {values: [1]}}\n",
     "method: unknown method"),
    ("scenario: 3\nscenario: 2\n", "duplicate key"),
    ("scenario: 3\nmethod: grid\nvary: {vehicle.load_mass_kg: {range: [0.1, 0.2, 2.5]}}\n",
     "range: must be [start, stop, count]"),
]


@pytest.mark.parametrize(("text", "message"), BAD)
def test_bad_sweep_files_exit_2_with_one_line(call_slung, tmp_path: Path, text: str,
                                              message: str) -> None:
    path = tmp_path / "bad.yaml"
    path.write_text(text)
    code, _out, err = call_slung("sweep", path, "-o", tmp_path / "r.csv")
    assert code == 2, err
    assert err.count("\n") == 1 and err.startswith(f"slung: error: {path}: "), err
    assert message in err
    assert not (tmp_path / "r.csv").exists()


def test_check_mode_maps_stability(call_slung, tmp_path: Path) -> None:
    """mode check: the hover check only; alpha = 3 (the paper's) is unstable for every k_rate
    (docs/models.md), alpha = 20 stable for k_rate in about 0.164 .. 3.13."""
    path = tmp_path / "map.yaml"
    path.write_text(yaml.safe_dump({
        "scenario": 3, "method": "grid", "mode": "check",
        "vary": {"controller.alpha": {"values": [3.0, 20.0]},
                 "controller.k_rate": {"values": [0.1, 0.933, 2.0, 4.0]}},
        "require": {"pass_rate": 0.25}}))
    code, _, err = call_slung("sweep", path, "-j", "1", "-o", tmp_path / "m.csv")
    assert code == 0, err
    rows = list(csv.DictReader(io.StringIO((tmp_path / "m.csv").read_text())))
    passed = {(float(r["controller.alpha"]), float(r["controller.k_rate"])): r["passed"]
              for r in rows}
    assert passed == {(3.0, 0.1): "false", (3.0, 0.933): "false", (3.0, 2.0): "false",
                      (3.0, 4.0): "false", (20.0, 0.1): "false", (20.0, 0.933): "true",
                      (20.0, 2.0): "true", (20.0, 4.0): "false"}
    assert "swing.peak_deg" not in rows[0]
