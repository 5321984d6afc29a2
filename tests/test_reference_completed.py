"""Issue 17 A.1: a run that ends before its reference does must not pass. `sim` warns (stored
in the log's warnings and events) when sim.duration_s ends before the path or the waypoints;
`reference.completed` is false and its default criterion fails; `tracking.final_m` is the
distance to the mission's final point, not to a reference that stopped short; a waypoint never
reached has n/a arrival and overshoot."""

from __future__ import annotations

import copy
import json
from pathlib import Path

import numpy as np
import pytest

import slungcli as slung
from slungcli.log.reader_summary import read_metadata

PATH = {
    "name": "short-path",
    "vehicle": {"quad_mass_kg": 1.0, "load_mass_kg": 0.146, "cable_length_m": 0.65,
                "inertia_kgm2": [0.04352, 0.04352, 0.07072]},
    "controller": {"kp": [-1.75, -1.75, -4.0], "kd": [-1.5, -1.5, -3.0], "k_swing": -2.0,
                   "alpha": 20.0},
    "reference": {"kind": "path", "start_m": [0.0, 0.0, 2.0], "final_m": [3.0, 0.0, 2.0],
                  "safety_altitudes_m": [2.5],
                  "timing": {"profile": "constant-speed", "speed_mps": 0.5}},
    "sim": {"duration_s": 30.0, "dt_s": 0.002, "log_rate_hz": 50.0},
}
WAYPOINTS = {**PATH, "name": "short-waypoints",
             "reference": {"kind": "waypoints", "waypoints_m": [[0, 0, 2.5], [4, 0, 2.5]]},
             "initial_state": {"load_position_m": [0.0, 0.0, 2.0]}}


def _fly(call_slung, write_mission, tmp_path: Path, data: dict, name: str,
         *args: str) -> tuple[Path, str]:
    path = write_mission(data, f"{name}.yaml")
    log = tmp_path / f"{name}.mcap"
    code, _, err = call_slung("sim", path, "-q", "-o", log, *args)
    assert code == 0, err
    return log, err


def _analysis(call_slung, log: Path) -> tuple[int, dict]:
    code, out, err = call_slung("analyze", log, "--json", "-")
    assert code in (0, 1), err
    return code, json.loads(out)["runs"][0]


def _warnings(log: Path) -> list[str]:
    with open(log, "rb") as handle:
        return json.loads(read_metadata(handle)["warnings"])


def test_a_path_cut_short_is_said_and_fails(call_slung, write_mission, tmp_path: Path) -> None:
    log, err = _fly(call_slung, write_mission, tmp_path, PATH, "cut", "--duration", "4")
    says = "sim.duration_s = 4 s ends before the path does"
    assert says in err
    assert any(says in w for w in _warnings(log))  # stored in the log
    run = slung.read_log(log)
    assert any(says in e.message and e.level == "warning" for e in run.events)
    code, entry = _analysis(call_slung, log)
    assert code == 1
    assert entry["metrics"]["reference.completed"] is False
    criterion = next(c for c in entry["criteria"] if c["name"] == "reference.completed")
    assert criterion["result"] == "fail" and criterion["source"] == "default"
    assert "before its reference reached its end" in criterion["message"]
    # measured against the goal (final_m), not against the reference that stopped at 4 s
    goal = np.linalg.norm(run.load_position_m[-1] - np.array(PATH["reference"]["final_m"]))
    assert entry["metrics"]["tracking.final_m"] == pytest.approx(goal, rel=1e-12)
    assert goal > 0.5
    # relaxed explicitly: a limit of its own replaces the default
    code, out, err = call_slung("analyze", log, "--max", "reference.completed=1",
                                "--min", "reference.completed=0")
    assert code == 0, out + err


def test_a_whole_run_completes(call_slung, write_mission, tmp_path: Path) -> None:
    log, err = _fly(call_slung, write_mission, tmp_path, PATH, "whole")
    assert "ends before" not in err and not any("ends before" in w for w in _warnings(log))
    code, entry = _analysis(call_slung, log)
    assert code == 0, entry["criteria"]
    assert entry["metrics"]["reference.completed"] is True
    run = slung.read_log(log)
    goal = np.linalg.norm(run.load_position_m[-1] - np.array(PATH["reference"]["final_m"]))
    assert entry["metrics"]["tracking.final_m"] == pytest.approx(goal, rel=1e-12)


def test_waypoints_cut_short_have_no_arrival_and_no_overshoot(call_slung, write_mission,
                                                              tmp_path: Path) -> None:
    data = copy.deepcopy(WAYPOINTS)
    log, err = _fly(call_slung, write_mission, tmp_path, data, "wp", "--duration", "3")
    assert "with waypoint 2 of 2 not yet arrived at" in err
    assert any("waypoint 2 of 2 not yet arrived at" in w for w in _warnings(log))
    code, entry = _analysis(call_slung, log)
    m = entry["metrics"]
    assert code == 1 and m["reference.completed"] is False
    assert m["tracking.waypoint_1_arrival_s"] is not None
    assert m["tracking.waypoint_2_arrival_s"] is None
    assert m["tracking.waypoint_2_overshoot_m"] is None  # never 0
    run = slung.read_log(log)
    goal = np.linalg.norm(run.load_position_m[-1] - np.array([4.0, 0.0, 2.5]))
    assert m["tracking.final_m"] == pytest.approx(goal, rel=1e-12)
    # flown to the end: arrivals, the hover, completed
    log, err = _fly(call_slung, write_mission, tmp_path, data, "wp-whole")
    code, entry = _analysis(call_slung, log)
    assert entry["metrics"]["reference.completed"] is True
    assert entry["metrics"]["tracking.waypoint_2_overshoot_m"] is not None


def test_the_final_point_and_its_tolerance_come_from_the_mission() -> None:
    from slungcli.analysis.params import params_from_mission

    for reference, point in (({"kind": "hover", "position_m": [1, 2, 3]}, (1, 2, 3)),
                             ({"kind": "waypoints", "waypoints_m": [[0, 0, 1], [4, 5, 6]]},
                              (4, 5, 6)),
                             ({"kind": "path", "start_m": [0, 0, 0], "final_m": [7, 8, 9]},
                              (7, 8, 9))):
        p = params_from_mission({"reference": reference})
        assert p.final_point_m == point and p.final_tolerance_m is None
    p = params_from_mission({"reference": {"kind": "hover", "position_m": [1, 2, 3]},
                             "criteria": {"tracking.final_m": {"max": 1.5}}})
    assert p.final_tolerance_m == 1.5
    assert params_from_mission({}).final_point_m is None


def test_a_delivery_completes_when_it_climbs_away_from_the_load_it_put_down() -> None:
    """The load of a delivery rests on the ground, 8 m below the final point: the reference is
    complete once the quadrotor holds after its climb (where the load lies is judged by
    delivery.placement_error_m), and not before."""
    import dataclasses

    from slungcli.analysis.params import params_from_mission
    from slungcli.analysis.tracking import reference_completed
    from slungcli.mission import load_mission_file
    from slungcli.sim.closed_loop import run_loop

    mission = load_mission_file(Path(__file__).resolve().parents[1] / "slungcli" / "missions"
                                / "winch-delivery.yaml")
    record = run_loop(mission).record
    params = params_from_mission(record.mission_json)
    assert "released" in record.phase_names
    assert reference_completed(record, params) == (True, "")
    n = int(np.flatnonzero(record.phase_index == record.phase_names.index("lowering"))[0])
    cut = dataclasses.replace(record, **{name: getattr(record, name)[:n] for name in (
        "time_s", "phase_index", "load_position_m", "reference_position_m")})
    assert reference_completed(cut, params)[0] is False
