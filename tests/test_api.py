"""The Python API (`import slungcli as slung`, issue 9): the names, their errors, and that they
give what the CLI gives (warnings, log bytes, metrics, verdicts, error lines)."""

from __future__ import annotations

import dataclasses
import json
import math
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml
from conftest import REPO, _env

import slungcli as slung
from slungcli.log.export import export_columns

ERROR_PREFIX = "slung: error: "

def _run_example(code: str, folder: Path) -> str:
    """Run `code` in a fresh interpreter in `folder`, where `missions/` is the shipped one."""
    (folder / "missions").symlink_to(REPO / "missions", target_is_directory=True)
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          cwd=folder, env=_env(), timeout=300, check=False)
    assert proc.returncode == 0, proc.stderr[-3000:]
    return proc.stdout


def _readme_example() -> str | None:
    """The first ```python block under the README's "## Python API" heading, if any."""
    readme = REPO / "README.md"
    if not readme.is_file():
        return None
    text = readme.read_text(encoding="utf-8")
    section = re.search(r"^## Python API[^\n]*\n(.*?)(?=^## |\Z)", text, re.S | re.M)
    if section is None:
        return None
    block = re.search(r"^```python\n(.*?)^```", section.group(1), re.S | re.M)
    return block.group(1) if block else None




def test_the_readme_example_runs(tmp_path: Path) -> None:
    code = _readme_example()
    if code is None:
        pytest.skip("README.md has no ```python block under a '## Python API' heading yet")
    out = _run_example(code, tmp_path)
    assert "ok" in out and "PASS" in out, out
    assert (tmp_path / "run.mcap").is_file()


# ---------------------------------------------------------------------------------------------
# import cost


def test_import_slungcli_imports_no_heavy_module() -> None:
    """`import slungcli` (and listing its names) imports none of numpy, scipy, matplotlib, rich
    or yaml: every name is imported on first use."""
    proc = subprocess.run([sys.executable, "-X", "importtime", "-c",
                           "import slungcli; dir(slungcli); slungcli.__version__"],
                          capture_output=True, text=True, env=_env(), timeout=60, check=True)
    imported = {line.rsplit("|", 1)[-1].strip() for line in proc.stderr.splitlines()
                if line.startswith("import time:")}
    heavy = {name for name in imported
             if name.split(".")[0] in ("numpy", "scipy", "matplotlib", "rich", "yaml")}
    assert not heavy, sorted(heavy)
    assert "slungcli" in imported  # the probe saw the import at all


def test_every_public_name_is_there_with_a_docstring() -> None:
    names = ["load_mission", "scenario", "plan", "check", "simulate", "read_log", "analyze",
             "Run", "Trajectory", "Stability", "Analysis", "Mission", "MissionError", "LogError",
             "CriteriaError"]
    assert set(names) <= set(slung.__all__) and set(names) <= set(dir(slung))
    for name in names:
        assert getattr(slung, name).__doc__, name
    from slungcli.analysis.criteria import CriteriaError
    from slungcli.log.schemas import LogError
    from slungcli.mission import MissionError

    assert slung.MissionError is MissionError and slung.LogError is LogError
    assert slung.CriteriaError is CriteriaError
    with pytest.raises(AttributeError):
        _ = slung.no_such_name


def test_no_subpackage_shadows_an_api_function() -> None:
    """Importing every stage leaves `slung.plan`, `slung.simulate`, `slung.analyze` the API's
    functions: a subpackage of the same name would become the package's attribute instead."""
    import importlib

    for stage in ("mission", "planning", "sim", "log", "analysis", "cli"):
        importlib.import_module(f"slungcli.{stage}")
    from slungcli.planning import path, summary  # noqa: F401
    from slungcli.sim import closed_loop  # noqa: F401

    for name in ("plan", "simulate", "analyze", "check", "scenario", "read_log",
                 "load_mission"):
        assert callable(getattr(slung, name)) and not isinstance(getattr(slung, name),
                                                                 type(slung)), name
    run = slung.simulate(slung.scenario(3).with_values({"sim.duration_s": 0.05}))
    assert isinstance(run, slung.Run)


# ---------------------------------------------------------------------------------------------
# missions


def test_load_mission_and_scenario_are_the_same_mission() -> None:
    a = slung.load_mission(REPO / "missions" / "scenario3.yaml")
    b = slung.scenario(3)
    assert a.digest() == b.digest() and a.name == "scenario-3"
    with pytest.raises(dataclasses.FrozenInstanceError):
        a.name = "other"  # type: ignore[misc]
    with pytest.raises(slung.MissionError, match="no such scenario"):
        slung.scenario(7)


def _write(path: Path, text: str) -> Path:
    path.write_text(text)
    return path


def test_with_values_is_the_file_with_those_values(tmp_path: Path) -> None:
    """The same mission as a file with the values edited (an independent route: YAML text)."""
    m = slung.scenario(3)
    data = yaml.safe_load((REPO / "missions" / "scenario3.yaml").read_text())
    data["vehicle"]["load_mass_kg"] = 0.3
    data["controller"]["kp"][2] = -5.0
    edited = tmp_path / "edited.yaml"
    edited.write_text(yaml.safe_dump(data))
    m2 = m.with_values({"vehicle.load_mass_kg": 0.3, "controller.kp[2]": -5.0})
    assert m2.vehicle.load_mass_kg == 0.3 and m2.controller.kp == (-1.75, -1.75, -5.0)
    assert m2.digest() == slung.load_mission(edited).digest()
    assert m.vehicle.load_mass_kg == 0.146  # the original is unchanged
    # the log stores the mission flown (issue 17 A.2): the changed one, which loads as m2
    assert m2.yaml_text != m.yaml_text
    assert slung.load_mission(_write(tmp_path / "again.yaml", m2.yaml_text)).digest() == \
        m2.digest()
    limited = m.with_values({"criteria.swing.peak_deg.max": 10})
    assert limited.criteria["swing.peak_deg"] == {"max": 10}


@pytest.mark.parametrize(("values", "key", "says"), [
    ({"vehicle.load_mas_kg": 0.3}, "vehicle.load_mas_kg", "did you mean 'load_mass_kg'"),
    ({"vehicle.load_mass_kg": -1}, "vehicle.load_mass_kg", "must be > 0"),
    ({"controller.kp[3]": -1.0}, "controller.kp[3]", "out of range"),
    ({"sim.dt_s": "fast"}, "sim.dt_s", "must be a number"),
    ({"vehicle.load_mass_kg.x": 1}, "vehicle.load_mass_kg.x", "not a section"),
    ({"criteria.swing.peek_deg.max": 1}, "criteria.swing.peek_deg", "unknown metric"),
    ({"no such key": 1}, "no such key", "not a dotted key"),
])
def test_with_values_refuses_what_a_file_may_not_say(values, key, says) -> None:
    with pytest.raises(slung.MissionError) as info:
        slung.scenario(3).with_values(values)
    assert info.value.key == key and says in str(info.value)
    assert "\n" not in str(info.value)


def test_a_bad_mission_file_raises_the_line_the_cli_prints(call_slung, missions_dir) -> None:
    for name in ("bad_gain_sign.yaml", "bad_syntax.yaml", "bad_unknown_key.yaml",
                 "no_such_file.yaml"):
        path = missions_dir / name
        code, _, err = call_slung("mission", path)
        assert code == 2
        with pytest.raises(slung.MissionError) as info:
            slung.load_mission(path)
        assert ERROR_PREFIX + str(info.value) == err.strip(), name


# ---------------------------------------------------------------------------------------------
# plan, check


def test_plan_of_a_path_samples_the_timed_spline() -> None:
    m = slung.scenario(3)
    traj = slung.plan(m)
    assert traj.kind == "path" and traj.duration_s > 0 and traj.length_m > 0
    ref = m.reference
    p, v, a = traj.sample([0.0, traj.duration_s, traj.duration_s + 5.0])
    assert p.shape == v.shape == a.shape == (3, 3)
    assert np.allclose(p[0], ref.start_m) and np.allclose(p[1:], ref.final_m)
    assert np.allclose(v[2], 0.0) and np.allclose(a[2], 0.0)  # holds the final point
    # the velocity is the derivative of the position (central differences)
    t = np.linspace(1.0, traj.duration_s - 1.0, 50)
    h = 1e-5
    p_plus, _, _ = traj.sample(t + h)
    p_minus, _, _ = traj.sample(t - h)
    _, v_mid, _ = traj.sample(t)
    assert np.allclose((p_plus - p_minus) / (2 * h), v_mid, atol=1e-6)
    scalar = traj.sample(10.0)  # issue 17 D: a number in, one vector out (numpy's rule)
    assert all(x.shape == (3,) for x in scalar)
    assert all(np.array_equal(x, y[0]) for x, y in zip(scalar, traj.sample([10.0]),
                                                       strict=True))
    assert all(x.shape == (3,) for x in slung.plan(slung.scenario(1)).sample(2.0))
    assert traj.summary.max_speed_mps == pytest.approx(np.linalg.norm(
        traj.sample(np.linspace(0, traj.duration_s, 20001))[1], axis=1).max(), rel=1e-3)


def test_plan_of_hover_and_waypoints() -> None:
    hover = slung.plan(slung.scenario(1))
    p, v, a = hover.sample(np.array([0.0, 3.0, 100.0]))
    assert np.array_equal(p, np.tile([0.0, 0.0, 2.0], (3, 1)))
    assert not v.any() and not a.any()
    assert hover.duration_s == slung.scenario(1).sim.duration_s
    waypoints = slung.plan(slung.scenario(2))
    assert waypoints.kind == "waypoints" and waypoints.duration_s is None
    assert np.array_equal(waypoints.points_m, np.asarray(slung.scenario(2).reference.waypoints_m))
    with pytest.raises(ValueError, match="no timed reference"):
        waypoints.sample(1.0)


def test_check_is_slung_check(call_slung) -> None:
    stab = slung.check(slung.scenario(3))
    code, out, _ = call_slung("check", "--scenario", "3", "--json")
    doc = json.loads(out)
    assert stab.stable is doc["stable"] is (code == 0)
    assert stab.max_real_part_1ps == doc["max_real_part_1ps"]
    assert stab.max_real_part_1ps == max(stab.eigenvalues.real)
    assert stab.swing_frequency_radps == doc["swing_mode"]["frequency_radps"]
    assert stab.swing_damping_ratio == doc["swing_mode"]["damping_ratio"]
    # the swing mode is one of the eigenvalues, with zeta = -Re / |lambda|
    k = int(np.argmin(np.abs(np.abs(stab.eigenvalues) - stab.swing_frequency_radps)))
    lam = stab.eigenvalues[k]
    assert stab.swing_damping_ratio == pytest.approx(-lam.real / abs(lam), rel=1e-12)
    unstable = slung.check(slung.scenario(1).with_values({"controller.alpha": 3.0}))
    assert not unstable.stable and unstable.max_real_part_1ps > 0


# ---------------------------------------------------------------------------------------------
# simulate, logs


def _mission_file(tmp_path: Path, mission, name: str) -> Path:
    path = tmp_path / name
    path.write_text(yaml.safe_dump(mission.to_dict(), sort_keys=False))
    return path


@pytest.mark.parametrize("case", ["ground-and-unstable", "slack-tilt-initial", "diverges"])
def test_slung_sim_prints_exactly_the_runs_warnings(call_slung, tmp_path, case) -> None:
    base = {"ground-and-unstable": slung.scenario(3).with_values(
                {"vehicle.cable_length_m": 1.5, "vehicle.load_mass_kg": 0.3,
                 "controller.k_swing": -1.0, "controller.alpha": 20.0, "sim.duration_s": 1.0}),
            "slack-tilt-initial": slung.scenario(1).with_values({"sim.duration_s": 2.0}),
            "diverges": slung.scenario(1).with_values({"controller.alpha": 3.0,
                                                        "sim.duration_s": 3.0})}[case]
    path = _mission_file(tmp_path, base, "m.yaml")
    run = slung.simulate(slung.load_mission(path))
    code, _, err = call_slung("sim", path, "-o", tmp_path / "m.mcap", "--quiet")
    printed = [line.removeprefix("warning: ") for line in err.splitlines()
               if line.startswith("warning: ")]
    assert printed == list(run.warnings)
    assert code == (1 if run.status == "diverged" else 0)
    kinds = {"ground-and-unstable": ("below the ground", "unstable at hover"),
             "slack-tilt-initial": ("initial cable angular velocity", "cable slack",
                                    "tilted past 90 deg"),
             "diverges": ("unstable at hover", "diverged at t =")}[case]
    for kind in kinds:
        assert any(kind in w for w in run.warnings), (kind, run.warnings)
    assert slung.read_log(tmp_path / "m.mcap").warnings == run.warnings


@pytest.mark.parametrize(("number", "args", "values"), [
    (3, [], {}),
    (2, ["--duration", "4"], {"sim.duration_s": 4.0}),
])
def test_run_write_is_the_file_slung_sim_writes(call_slung, tmp_path, number, args, values):
    code, _, err = call_slung("sim", "--scenario", number, *args, "-o", tmp_path / "cli.mcap",
                              "--quiet")
    assert code == 0, err
    run = slung.simulate(slung.scenario(number).with_values(values))
    assert run.write(tmp_path / "api.mcap") == tmp_path / "api.mcap"
    assert (tmp_path / "api.mcap").read_bytes() == (tmp_path / "cli.mcap").read_bytes()
    assert not list(tmp_path.glob(".*.part"))


def test_simulate_names_the_run_and_read_log_gives_it_back(tmp_path) -> None:
    m = slung.scenario(3).with_values({"sim.duration_s": 5.0})
    run = slung.simulate(m)
    n = run.t.shape[0]
    assert n == 501 and run.t[-1] == pytest.approx(5.0)  # 100 Hz, both ends
    assert run.status == "ok" and run.mission is m and run.record.n_samples == n
    for name, width in (("load_position_m", 3), ("load_velocity_mps", 3),
                        ("quad_position_m", 3), ("quad_velocity_mps", 3),
                        ("cable_direction", 3), ("quad_orientation", 4), ("body_rate_radps", 3),
                        ("reference_position_m", 3), ("torque_nm", 3)):
        assert getattr(run, name).shape == (n, width), name
    for name in ("swing_angle_deg", "tension_n", "thrust_n", "tilt_deg"):
        assert getattr(run, name).shape == (n,), name
    with pytest.raises(AttributeError, match="load_position_m"):
        run.load_position  # noqa: B018  (one name per quantity: the table's)
    # physics: the quadrotor is the cable length above the load along -r
    l = m.vehicle.cable_length_m
    assert np.allclose(run.quad_position_m, run.load_position_m - l * run.cable_direction,
                       atol=1e-12)
    assert np.allclose(np.linalg.norm(run.quad_orientation, axis=1), 1.0, atol=1e-9)
    assert np.allclose(np.degrees(np.arccos(-run.cable_direction[:, 2])), run.swing_angle_deg,
                       atol=1e-6)
    # hovering where it starts, at rest: the cable carries the load's weight, the thrust both
    point = list(m.initial_state.load_position_m)
    still = slung.simulate(m.with_values({"reference": {"kind": "hover", "position_m": point}}))
    v = m.vehicle
    assert np.allclose(still.tension_n, v.load_mass_kg * v.gravity_mps2, rtol=1e-9)
    assert np.allclose(still.thrust_n, (v.load_mass_kg + v.quad_mass_kg) * v.gravity_mps2,
                       rtol=1e-9)
    assert np.allclose(still.load_position_m, point, atol=1e-12)
    run.write(tmp_path / "r.mcap")
    back = slung.read_log(tmp_path / "r.mcap")
    assert back.status == "ok" and back.warnings == run.warnings
    # the log holds every number as computed: the same values, events and times, to the bit
    assert back.events == run.events
    assert np.array_equal(back.t, run.t)
    for name in ("load_position_m", "tension_n", "quad_orientation", "thrust_max_n"):
        assert np.array_equal(getattr(back, name), getattr(run, name)), name
    assert back.mission.digest() == m.digest()
    assert back.metadata["mission_sha256"] == m.digest()


def test_to_pandas_has_the_logs_columns(tmp_path, monkeypatch) -> None:
    run = slung.simulate(slung.scenario(3).with_values({"sim.duration_s": 2.0}))
    df = run.to_pandas()
    run.write(tmp_path / "r.mcap")
    columns = export_columns(tmp_path / "r.mcap")
    assert list(df.columns) == list(columns)
    assert "load.position.x" in df.columns and "cable.tension_n" in df.columns
    for name, values in columns.items():
        assert np.array_equal(df[name].to_numpy(), values), name
    assert np.allclose(df["cable.tension_n"], run.tension_n, rtol=1e-9)
    monkeypatch.setitem(sys.modules, "pandas", None)  # as if pandas were not installed
    with pytest.raises(ImportError, match=re.escape('pip install "slungcli[pandas]"')):
        run.to_pandas()


def test_a_bad_log_raises_the_line_the_cli_prints(call_slung, tmp_path) -> None:
    run = slung.simulate(slung.scenario(3).with_values({"sim.duration_s": 1.0}))
    good = run.log_bytes()
    cases = {"garbage.mcap": b"not an mcap file at all",
             "truncated.mcap": good[: len(good) // 2],
             "empty.mcap": b""}
    for name, data in cases.items():
        (tmp_path / name).write_bytes(data)
    for name in [*cases, "missing.mcap"]:
        path = tmp_path / name
        code, _, err = call_slung("analyze", path)
        assert code == 2, err
        for call in (slung.read_log, slung.analyze):
            with pytest.raises(slung.LogError) as info:
                call(path)
            assert ERROR_PREFIX + str(info.value) == err.strip(), name


# ---------------------------------------------------------------------------------------------
# analyze


@pytest.fixture(scope="module")
def scenario2_log(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("s2") / "scenario2.mcap"
    subprocess.run([sys.executable, "-m", "slungcli", "sim", "--scenario", "2", "-o", path,
                    "--quiet"], env=_env(), check=True, capture_output=True, timeout=300)
    return path


def _json_metrics(metrics: dict) -> dict:
    """Metrics as `--json` writes them (NaN as None)."""
    return {k: (None if isinstance(v, float) and not math.isfinite(v) else v)
            for k, v in metrics.items()}


def test_analyze_is_slung_analyze(call_slung, scenario2_log) -> None:
    code, out, _ = call_slung("analyze", scenario2_log, "--json", "-")
    doc = json.loads(out)
    entry = doc["runs"][0]
    result = slung.analyze(scenario2_log)
    assert _json_metrics(result.metrics) == entry["metrics"]
    assert result.passed is entry["passed"] is (code == 0)
    assert [r.name for r in result.results] == [c["name"] for c in entry["criteria"]]
    assert [f.message for f in result.failures] == [
        c["message"] for c in entry["criteria"] if c["result"] == "fail"]
    code, out, _ = call_slung("analyze", scenario2_log)
    assert result.verdict in out.splitlines()  # the verdict line, as printed
    assert result.to_dict()["metrics"] == entry["metrics"]
    # a run simulated in memory is analysed with its log's values: the same answers
    in_memory = slung.analyze(slung.simulate(slung.scenario(2)))
    assert in_memory.metrics == result.metrics and in_memory.verdict == result.verdict


def test_analyze_criteria_and_window_are_the_cli_options(call_slung, scenario2_log) -> None:
    peak = slung.analyze(scenario2_log).metrics["swing.peak_deg"]
    assert peak > 0
    limit = peak / 2
    result = slung.analyze(slung.read_log(scenario2_log),
                           criteria={"swing.peak_deg": {"max": limit}})
    assert not result.passed
    assert [f.name for f in result.failures] == ["swing.peak_deg"]
    assert result.failures[0].value == peak and result.failures[0].max == limit
    code, text, _ = call_slung("analyze", scenario2_log, "--max", f"swing.peak_deg={limit!r}")
    # the same verdict; each limit names where it came from: here the `criteria` argument
    assert result.verdict.replace("(criteria)", "(command line)") in text.splitlines()
    code, out, _ = call_slung("analyze", scenario2_log, "--json", "-",
                              "--max", f"swing.peak_deg={limit!r}")
    entry = json.loads(out)["runs"][0]
    assert code == 1 and not entry["passed"]
    cli_failures = [c for c in entry["criteria"] if c["result"] == "fail"]
    assert [c["name"] for c in cli_failures] == ["swing.peak_deg"]
    assert cli_failures[0]["value"] == peak
    # the window: --from / --to
    windowed = slung.analyze(scenario2_log, window=(10.0, 30.0))
    code, out, _ = call_slung("analyze", scenario2_log, "--json", "-", "--from", "10",
                              "--to", "30")
    assert _json_metrics(windowed.metrics) == json.loads(out)["runs"][0]["metrics"]
    assert windowed.record.time_s[0] >= 10.0 and windowed.record.time_s[-1] <= 30.0


@pytest.mark.parametrize(("criteria", "says"), [
    ({"swing.peek_deg": {"max": 1}}, "did you mean 'swing.peak_deg'"),
    ({"swing.peak_deg": {"maximum": 1}}, "unknown limit key 'maximum'"),
    ({"swing.peak_deg": {"max": float("nan")}}, "finite"),
    ({"swing.peak_deg": {"min": 2, "max": 1}}, "is above max"),
    ({"run.status": {"max": 1}}, "always checked"),
])
def test_bad_criteria_raise_criteria_error(scenario2_log, criteria, says) -> None:
    with pytest.raises(slung.CriteriaError, match=re.escape(says)):
        slung.analyze(scenario2_log, criteria=criteria)


@pytest.mark.parametrize("window", [(-1.0, None), (30.0, 10.0), (1e6, None), (1, 2, 3)])
def test_a_bad_window_raises_value_error(scenario2_log, window) -> None:
    with pytest.raises(ValueError, match="window"):
        slung.analyze(scenario2_log, window=window)


def test_run_metadata_is_typed(tmp_path: Path) -> None:
    """Issue 17 D: Run.metadata holds floats, ints, bools and lists, not the log's text."""
    m = slung.scenario(1).with_values({"sim.duration_s": 0.3, "sim.seed": 7})
    for run in (slung.simulate(m), slung.read_log(slung.simulate(m).write(tmp_path / "r.mcap"))):
        md = run.metadata
        assert md["dt_s"] == 0.001 and isinstance(md["dt_s"], float)
        assert md["duration_s"] == 0.3 and isinstance(md["log_rate_hz"], float)
        assert md["seed"] == 7 and type(md["seed"]) is int
        assert md["stability_stable"] is True
        assert isinstance(md["stability_max_real_part_1ps"], float)
        assert isinstance(md["warnings"], list) and all(isinstance(w, str)
                                                        for w in md["warnings"])
        assert md["warnings"] == list(run.warnings)
        assert md["status"] == "ok" and md["mission_name"] == "scenario-1"
        assert isinstance(md["mission_sha256"], str)
