"""slung sweep over the real-flight keys (issue 10): the issue's example sweep file on the
delivery mission, wind / load / cable / gain keys, and per-run seeds: two runs of the same
mission but for sim.seed see other turbulence and other sensor noise, and the table is the same
for any -j."""

from __future__ import annotations

import csv
import io
from pathlib import Path

import pytest
import yaml

from slungcli.sweep import session
from slungcli.sweep.spec import load_sweep_file

REPO = Path(__file__).resolve().parents[1]
DELIVERY = REPO / "missions" / "delivery.yaml"

# the issue's example sweep file, flown for 2 s a run (sim.duration_s: one value)
ISSUE_SWEEP = """\
mission: {mission}
method: random
runs: 4
seed: 1
vary:
  vehicle.load_mass_kg: {{uniform: [0.1, 0.4]}}
  vehicle.cable_length_m: {{values: [0.5, 1.0, 1.5]}}
  environment.wind.mean_mps[0]: {{normal: [0.0, 3.0]}}
  controller.k_rate: {{range: [0.2, 3.0, 15]}}
  sim.duration_s: {{values: [2.0]}}
criteria: {{swing.peak_deg: {{max: 15}}}}
require: {{pass_rate: 0.95}}
mode: sim
"""


def _table(path: Path) -> list[dict[str, str]]:
    return [{k: v for k, v in r.items() if k != "wall_s"}
            for r in csv.DictReader(io.StringIO(path.read_text()))]


def _windy(mission_dict, turbulence: bool, sensors: bool) -> dict:
    """The test mission (conftest) with drag (without it the air exerts no force) in a steady
    wind, and Dryden turbulence and / or noisy sensors: the mission's random sources."""
    m = mission_dict()
    m["sim"]["duration_s"] = 2.0
    m["vehicle"]["drag"] = {"quad_coefficients": [0.04, 0.04, 0.08],
                            "load_drag_coefficient": 1.05, "load_area_m2": 0.032}
    m["environment"] = {"wind": {"mean_mps": [2.0, 0.0, 0.0]}}
    if turbulence:
        m["environment"]["wind"]["turbulence"] = {"model": "dryden", "intensity": "moderate"}
    if sensors:
        m["sensors"] = {"position_noise_m": 0.01, "velocity_noise_mps": 0.03,
                        "cable_direction_noise_rad": 0.01, "attitude_noise_rad": 0.002,
                        "body_rate_noise_radps": 0.005}
    return m


def _issue_sweep(tmp_path: Path, mission: Path) -> Path:
    path = tmp_path / "sweep.yaml"
    path.write_text(ISSUE_SWEEP.format(mission=mission))
    return path


def _check_issue_sweep(tmp_path: Path, sweep: Path) -> None:
    spec = load_sweep_file(sweep)  # every key and value validated, the mission too
    assert spec.keys[:4] == ("vehicle.load_mass_kg", "vehicle.cable_length_m",
                             "environment.wind.mean_mps[0]", "controller.k_rate")
    session.run_sweep(spec, tmp_path / "j1.csv", jobs=1)
    session.run_sweep(spec, tmp_path / "j2.csv", jobs=2)
    rows = _table(tmp_path / "j1.csv")
    assert rows == _table(tmp_path / "j2.csv")
    assert len(rows) == 4 and all(r["status"] in ("ok", "crashed") for r in rows), rows
    for r in rows:  # each run's mission holds its own values
        task_mission = spec.mission.with_values({
            k: float(r[k]) for k in spec.keys} | {"sim.seed": int(r["seed"])})
        assert task_mission.environment.wind.mean_mps[0] == float(
            r["environment.wind.mean_mps[0]"])
        assert task_mission.controller.k_rate in spec.vary[3].points
    assert "wind.max_speed_mps" in rows[0]


@pytest.mark.skipif(not DELIVERY.exists(), reason="missions/delivery.yaml (issue 10) not here")
def test_the_issues_example_sweep_on_the_delivery_mission(tmp_path: Path) -> None:
    _check_issue_sweep(tmp_path, _issue_sweep(tmp_path, DELIVERY))


def test_the_issues_example_sweep_on_a_windy_mission(tmp_path: Path, write_mission,
                                                     mission_dict) -> None:
    """The same sweep file on a mission with wind, turbulence and sensors (always here)."""
    mission = write_mission(_windy(mission_dict, turbulence=True, sensors=True), "windy.yaml")
    _check_issue_sweep(tmp_path, _issue_sweep(tmp_path, mission))


@pytest.mark.parametrize(("turbulence", "sensors"), [(True, False), (False, True)],
                         ids=["turbulence", "sensors"])
def test_per_run_seeds_change_the_noise_and_not_with_j(tmp_path: Path, write_mission,
                                                       mission_dict, turbulence: bool,
                                                       sensors: bool) -> None:
    """Three runs of one mission (every varied key has one value): only sim.seed differs, so
    different rows can only come from the seeded turbulence or sensor noise."""
    write_mission(_windy(mission_dict, turbulence, sensors), "m.yaml")
    path = tmp_path / "s.yaml"
    path.write_text(yaml.safe_dump({"mission": "m.yaml", "method": "random", "runs": 3,
                                    "seed": 7,
                                    "vary": {"vehicle.load_mass_kg": {"values": [0.146]}}}))
    spec = load_sweep_file(path)
    session.run_sweep(spec, tmp_path / "a.csv", jobs=1)
    session.run_sweep(spec, tmp_path / "b.csv", jobs=2)
    rows = _table(tmp_path / "a.csv")
    assert rows == _table(tmp_path / "b.csv")
    assert len({r["seed"] for r in rows}) == 3
    # the swing and the tracking feel either noise source
    for metric in ("swing.peak_deg", "tracking.path_rms_m"):
        assert len({r[metric] for r in rows}) == 3, (metric, [r[metric] for r in rows])
    speeds = {r["wind.max_speed_mps"] for r in rows}
    if turbulence:  # a different gust history per seed
        assert len(speeds) == 3, speeds
    else:  # the steady 2 m/s alone, in every run
        assert speeds == {"2.0"}, speeds


def test_without_noise_the_seed_changes_nothing(tmp_path: Path, write_mission,
                                                mission_dict) -> None:
    """The control: the same three runs with no random source give the same metrics (so the
    differences above are the noise's)."""
    write_mission(_windy(mission_dict, turbulence=False, sensors=False), "m.yaml")
    path = tmp_path / "s.yaml"
    path.write_text(yaml.safe_dump({"mission": "m.yaml", "method": "random", "runs": 3,
                                    "seed": 7,
                                    "vary": {"vehicle.load_mass_kg": {"values": [0.146]}}}))
    session.run_sweep(load_sweep_file(path), tmp_path / "a.csv", jobs=1)
    rows = _table(tmp_path / "a.csv")
    metrics = [{k: v for k, v in r.items() if k not in ("run", "seed")} for r in rows]
    assert metrics[0] == metrics[1] == metrics[2]


def test_real_flight_metrics_equal_analyze_of_the_written_log(tmp_path: Path, write_mission,
                                                              mission_dict) -> None:
    """The motors, wind and sensors metrics too: the sweep's row (from the run in memory) holds
    what `slung analyze` reads from the run's log."""
    import slungcli as slung
    from slungcli.sweep.runner import execute, tasks

    m = _windy(mission_dict, turbulence=True, sensors=True)
    m["vehicle"]["rotors"] = {"layout": "x", "arm_length_m": 0.2, "thrust_coefficient": 1e-5,
                              "torque_coefficient": 2e-7, "min_speed_radps": 50.0,
                              "max_speed_radps": 1000.0, "time_constant_s": 0.02}
    m["cable"] = {"model": "hybrid"}
    write_mission(m, "m.yaml")
    path = tmp_path / "s.yaml"
    path.write_text(yaml.safe_dump({"mission": "m.yaml", "method": "random", "runs": 2,
                                    "seed": 3,
                                    "vary": {"vehicle.load_mass_kg": {"uniform": [0.1, 0.3]}}}))
    spec = load_sweep_file(path)
    row = execute(spec, tasks(spec)[1], str(tmp_path))
    expected = slung.analyze(tmp_path / "run-0001.mcap")
    for name in ("motors.max_speed_fraction", "wind.max_speed_mps",
                 "sensors.max_estimate_error_m"):
        assert row["metrics"][name] is not None, name
    assert row["metrics"] == expected.metrics
    assert row["passed"] == expected.passed


def test_one_hover_check_for_runs_that_differ_only_in_seed(tmp_path: Path, write_mission,
                                                          mission_dict, monkeypatch) -> None:
    """A Monte Carlo over seeds checks the hover once (the check cannot see the seed), and its
    rows are those of runs that each check anew; a varied load mass is checked every run."""
    from collections import OrderedDict

    from slungcli.sim import closed_loop, setup, stability
    from slungcli.sweep.runner import execute, run_batch, tasks

    monkeypatch.setattr(setup, "_STABILITY", OrderedDict())  # none kept from other tests
    write_mission(_windy(mission_dict, turbulence=True, sensors=True), "m.yaml")
    calls: list[float] = []
    real = stability.check_hover

    def counted(mission):
        calls.append(mission.vehicle.load_mass_kg)
        return real(mission)

    monkeypatch.setattr(stability, "check_hover", counted)
    for vary, checks in (({"values": [0.146]}, 1), ({"uniform": [0.1, 0.3]}, 4)):
        path = tmp_path / "s.yaml"
        path.write_text(yaml.safe_dump({"mission": "m.yaml", "method": "random", "runs": 4,
                                        "seed": 5, "vary": {"vehicle.load_mass_kg": vary}}))
        spec = load_sweep_file(path)
        calls.clear()
        rows = run_batch(tasks(spec), spec)
        assert len(calls) == checks, calls
        calls.clear()
        alone = [execute(spec, t) for t in tasks(spec)]  # outside a batch: a check each run
        assert len(calls) == 4
        for a, b in zip(rows, alone, strict=True):
            assert {k: v for k, v in a.items() if k != "wall_s"} == {
                k: v for k, v in b.items() if k != "wall_s"}
    calls.clear()
    closed_loop.run_loop(spec.mission)  # slung sim: checks every time
    closed_loop.run_loop(spec.mission)
    assert len(calls) == 2


def test_one_plan_for_runs_that_fly_one_path(tmp_path: Path, write_mission, mission_dict,
                                             monkeypatch) -> None:
    """The path is planned once for runs that vary the vehicle (plan_path reads the reference
    alone), read-only; a run on the kept plan has the numbers of a run that plans anew."""
    from collections import OrderedDict

    from slungcli.planning import path as planning
    from slungcli.sim import closed_loop, setup
    from slungcli.sweep.runner import run_batch, tasks

    monkeypatch.setattr(setup, "_PLANS", OrderedDict())
    m = mission_dict()
    m["sim"]["duration_s"] = 2.0
    m["reference"]["timing"] = {"profile": "smooth", "speed_mps": 0.5, "max_accel_mps2": 0.5}
    write_mission(m, "m.yaml")
    calls = []
    real = planning.plan_path
    monkeypatch.setattr(planning, "plan_path", lambda *a: calls.append(1) or real(*a))
    path = tmp_path / "s.yaml"
    path.write_text(yaml.safe_dump({"mission": "m.yaml", "method": "random", "runs": 3,
                                    "seed": 1,
                                    "vary": {"vehicle.load_mass_kg": {"uniform": [0.1, 0.3]}}}))
    spec = load_sweep_file(path)
    run_batch(tasks(spec), spec)
    assert len(calls) == 1
    traj = next(iter(setup._PLANS.values()))
    with pytest.raises(ValueError):
        traj.start_m[0] = 1.0
    kept = closed_loop.run_loop(spec.mission).record
    setup._PLANS.clear()
    anew = closed_loop.run_loop(spec.mission).record
    assert len(calls) == 2
    for name in ("load_position_m", "reference_position_m", "tension_n", "reference_path_m"):
        assert getattr(kept, name).tobytes() == getattr(anew, name).tobytes(), name
