"""Issue 17 D: the command line, consistent. plan / check / mission take a log as sim does (its
stored mission); a mission given to sweep is said to be one; `slung sweep --schema`."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from slungcli.sweep.reference_doc import SWEEP_KEYS
from slungcli.sweep.spec import TOP_KEYS


@pytest.fixture(scope="module")
def s2_log(tmp_path_factory) -> Path:
    from slungcli.mission import load_mission_file, scenario_path
    from slungcli.sim.closed_loop import run_loop_to_file

    path = tmp_path_factory.mktemp("log") / "s2.mcap"
    m = load_mission_file(scenario_path(2)).with_values({"sim.duration_s": 0.5})
    run_loop_to_file(m, path, mission_yaml=m.yaml_text)
    return path


@pytest.mark.parametrize("command", ["plan", "check", "mission"])
def test_plan_check_and_mission_take_a_log(call_slung, s2_log: Path, command: str) -> None:
    code, out, err = call_slung(command, s2_log, "--json" if command != "mission" else
                                "--resolved")
    assert code == 0, err
    doc = json.loads(out)
    name = doc["name"] if command == "mission" else doc["mission"]
    assert name == "scenario-2"
    if command == "mission":
        assert doc["sim"]["duration_s"] == 0.5  # the stored mission, not the shipped file
    code, out, err = call_slung(command, s2_log.with_name("missing.mcap"))
    assert code == 2 and "no such file" in err and "Traceback" not in err


def test_a_mission_given_to_sweep_is_said_to_be_one(call_slung) -> None:
    from slungcli.mission import scenario_path

    code, _, err = call_slung("sweep", scenario_path(1))
    assert code == 2
    [line] = err.strip().splitlines()
    assert "this is a mission file; a sweep file needs mission:" in line
    assert "vary:" in line and "slung sweep --schema" in line


def test_sweep_schema_names_every_key(call_slung) -> None:
    code, out, err = call_slung("sweep", "--schema")
    assert code == 0, err
    assert out.startswith("| key | type | meaning | default | allowed |")
    for key in TOP_KEYS:
        assert f"| `{key}` |" in out
    assert tuple(k for k, *_ in SWEEP_KEYS) == TOP_KEYS
    code, _, err = call_slung("sweep")
    assert code == 2 and "no sweep file given" in err


def test_na_metrics_are_nan_in_pandas_and_none_in_json(call_slung, tmp_path: Path) -> None:
    """Issue 17 D (and the README says so): a metric n/a for a run is an empty cell in the CSV,
    null in Parquet, so NaN in pandas (a float column), and None (null) in every JSON."""
    pd = pytest.importorskip("pandas")
    sweep = tmp_path / "s.yaml"
    sweep.write_text("scenario: 1\nmethod: grid\nvary:\n  sim.duration_s: {values: [0.3]}\n")
    tables = [tmp_path / "t.csv"]
    try:
        import pyarrow  # noqa: F401

        tables.append(tmp_path / "t.parquet")
    except ImportError:
        pass
    for table in tables:
        code, _, err = call_slung("sweep", sweep, "-o", table, "-q")
        assert code in (0, 1), err
        frame = pd.read_csv(table) if table.suffix == ".csv" else pd.read_parquet(table)
        growth = frame["swing.growth_rate_1ps"]  # n/a on 0.3 s: no swing peaks
        assert growth.dtype.kind == "f" and growth.isna().all(), (table, growth.tolist())
    from slungcli.mission import load_mission_file, scenario_path
    from slungcli.sim.closed_loop import run_loop_to_file

    log = tmp_path / "r.mcap"
    m = load_mission_file(scenario_path(1)).with_values({"sim.duration_s": 0.3})
    run_loop_to_file(m, log, mission_yaml=m.yaml_text)
    code, out, err = call_slung("analyze", log, "--json", "-")
    assert json.loads(out)["runs"][0]["metrics"]["swing.growth_rate_1ps"] is None


def test_one_name_per_thing() -> None:
    """Issue 17 D: `simulate` is the API's (a Run), the loop's is `run_loop` (a SimResult);
    `run_mission` flies a mission (dop853), the sweep's builder is `task_mission`; the kernel's
    per-chunk flight inputs are `FlightChunk`, not a third `Flight` beside the flight modules;
    no comment names a module that was renamed (slungcli/log/ is being rewritten apart)."""
    import re

    import slungcli
    from slungcli.sim import closed_loop, dop853, rk4
    from slungcli.sweep import runner

    assert slungcli.simulate.__module__ == "slungcli.api.runs"
    assert not hasattr(closed_loop, "simulate") and hasattr(closed_loop, "run_loop")
    assert not hasattr(runner, "run_mission") and hasattr(runner, "task_mission")
    assert hasattr(dop853, "run_mission")
    assert not hasattr(rk4, "Flight") and hasattr(rk4, "FlightChunk")
    root = Path(__file__).resolve().parents[1]
    stale = re.compile(r"\bsimulate\.(?:py|rk4_run|simulate|_run_rk4|C_)|\brunlog\b|_jsonfmt")
    found = []
    for path in [*root.glob("slungcli/**/*.py"), *root.glob("slungcli/**/*.[ch]"),
                 *root.glob("slungcli/**/*.md")]:
        if "slungcli/log/" in path.as_posix():
            continue
        for k, line in enumerate(path.read_text(encoding="utf-8").splitlines(), 1):
            if stale.search(line):
                found.append(f"{path.relative_to(root)}:{k}: {line.strip()}")
    assert found == []


COMMANDS = ("plan", "check", "sim", "analyze", "mission", "layout", "export", "sweep")


@pytest.mark.parametrize("command", COMMANDS)
def test_help_has_one_placeholder_style(call_slung, command: str) -> None:
    """Issue 17 D: upper-case placeholders everywhere (`--duration S`, `-j N`, `[MISSION]`),
    none of typer's `<float>` / `[mission]` beside them."""
    import re

    code, out, err = call_slung(command, "--help")
    assert code == 0, err
    assert not re.search(r"<[a-z][a-z ]*>", out), out  # typer's <float>, <path>, <int range>
    usage = next(line for line in out.splitlines() if line.startswith("Usage:"))
    for arg in re.findall(r"[\[{]([^\]}]+)[\]}]", usage.split("[OPTIONS]", 1)[-1]):
        assert arg[0].isupper(), usage
    for line in out.splitlines():
        match = re.match(r"^  (?:-\w, )?--[\w-]+ (\S+)\s", line)
        if match:
            word = match[1]
            assert word[0].isupper() or "|" in word, line


def test_quiet_on_every_command_that_says_what_it_wrote(call_slung, s2_log: Path,
                                                        tmp_path: Path) -> None:
    from slungcli.mission import scenario_path

    runs = [("plan", scenario_path(3), "-o", tmp_path / "p.csv"),
            ("analyze", s2_log, "--plots", tmp_path / "plots"),
            ("export", s2_log, "-o", tmp_path / "e.csv"),
            ("layout", "-o", tmp_path / "l.json")]
    for args in runs:
        code, _, err = call_slung(*args)
        assert code in (0, 1) and "wrote" in err, (args, err)
        code, _, err = call_slung(*args, "-q")
        assert code in (0, 1) and "wrote" not in err, (args, err)
