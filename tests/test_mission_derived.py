"""Issue 17 A.2: a changed key means the same as an edited file. `Mission.with_values`, `slung
sim`'s overrides and `slung sweep` derive every derived default again (controller.k_rate from
alpha and J_x, sim.duration_s from the reference, initial_state.load_position_m from its first
point), exactly as loading the edited file; the changed mission's YAML is the one stored."""

from __future__ import annotations

import copy
import csv
import io
import json
from pathlib import Path
from typing import Any

import pytest
import yaml

from slungcli.log.reader import read_run as _read_run
from slungcli.mission import load_mission_text
from slungcli.mission.overrides import _set_value
from slungcli.mission.schema import SCHEMA


def read_run(path: Path):
    with open(path, "rb") as handle:
        return _read_run(handle)


# A mission that leaves every derived key out (the loader derives them)
DERIVING = {
    "name": "deriving",
    "vehicle": {"quad_mass_kg": 1.0, "load_mass_kg": 0.146, "cable_length_m": 0.65,
                "inertia_kgm2": [0.04352, 0.04352, 0.07072]},
    "controller": {"kp": [-1.75, -1.75, -4.0], "kd": [-1.5, -1.5, -3.0], "k_swing": -2.0,
                   "alpha": 20.0},
    "reference": {"kind": "path", "start_m": [0.0, 0.0, 2.0], "final_m": [3.0, 0.0, 2.0],
                  "safety_altitudes_m": [2.5],
                  "timing": {"profile": "constant-speed", "speed_mps": 0.5}},
    "sim": {"dt_s": 0.002, "log_rate_hz": 50.0},
}
HOVER = {**{k: v for k, v in DERIVING.items() if k != "reference"},
         "reference": {"kind": "hover", "position_m": [0.0, 0.0, 3.0]}}
WAYPOINTS = {**{k: v for k, v in DERIVING.items() if k != "reference"},
             "reference": {"kind": "waypoints", "waypoints_m": [[0, 0, 2], [1, 0, 2]]}}

# the keys whose default is derived from other keys (schema: "default ..." in their text, and
# no fixed default): this list must name them all
DERIVED = ("controller.k_rate", "sim.duration_s", "initial_state.load_position_m")

# (mission, changed key, value, the derived key it moves)
CASES = [
    (DERIVING, "reference.timing.speed_mps", 0.25, "sim.duration_s"),
    (DERIVING, "reference.final_m", [6.0, 0.0, 2.0], "sim.duration_s"),
    (DERIVING, "controller.alpha", 40.0, "controller.k_rate"),
    (DERIVING, "vehicle.inertia_kgm2[0]", 0.08, "controller.k_rate"),
    (DERIVING, "reference.start_m", [1.0, 0.0, 2.0], "initial_state.load_position_m"),
    (HOVER, "reference.position_m", [1.0, 2.0, 4.0], "initial_state.load_position_m"),
    (WAYPOINTS, "reference.waypoints_m[0]", [0.0, 1.0, 3.0], "initial_state.load_position_m"),
    (WAYPOINTS, "reference.kind", "hover", "sim.duration_s"),
]


def _dotted(data: dict, key: str) -> Any:
    node: Any = data
    for part in key.split("."):
        node = node[part]
    return node


def test_the_derived_keys_are_the_ones_the_schema_derives() -> None:
    """Every key without a fixed default whose text says it has one is in DERIVED (a new
    derived default needs a case here)."""
    derived = {f"{section}.{name}" for section, keys in SCHEMA.items()
               for name, key in keys.items()
               if key.default is None and "(default" in key.doc and section}
    # the planner spaces safety points itself: the resolved mission keeps None
    assert derived - {"reference.safety_fractions"} == set(DERIVED)
    m = load_mission_text(yaml.safe_dump(DERIVING), "m.yaml")
    assert m.reference.safety_fractions is None


@pytest.mark.parametrize(("base", "key", "value", "derived"), CASES,
                         ids=[f"{c[1]}->{c[3]}" for c in CASES])
def test_with_values_is_the_edited_file(base: dict, key: str, value: Any, derived: str) -> None:
    original = load_mission_text(yaml.safe_dump(base), "m.yaml")
    edited_data = copy.deepcopy(base)
    if key == "reference.kind":  # a hover at the last waypoint
        edited_data["reference"] = {"kind": "hover", "position_m": [1, 0, 2]}
        values = {"reference": {"kind": "hover", "position_m": [1, 0, 2]}}
    else:
        _set_value(edited_data, key, value, "m.yaml")
        values = {key: value}
    edited = load_mission_text(yaml.safe_dump(edited_data), "m.yaml")
    changed = original.with_values(values)
    assert _dotted(edited.to_dict(), derived) != _dotted(original.to_dict(), derived)
    for name in DERIVED:  # every derived key, not only the one this change moves
        assert _dotted(changed.to_dict(), name) == _dotted(edited.to_dict(), name), name
    assert changed.to_dict() == edited.to_dict()
    assert changed.digest() == edited.digest()
    # its YAML is the changed mission: loading it gives the same mission, and it says so
    again = load_mission_text(changed.yaml_text, "again.yaml")
    assert again.digest() == changed.digest()
    assert changed.yaml_text.startswith("# the mission file with ")
    # changing again goes from the as-given data too
    twice = changed.with_values({"sim.dt_s": 0.001})
    assert _dotted(twice.to_dict(), derived) == _dotted(edited.to_dict(), derived)


def test_a_key_given_in_the_file_stays_given() -> None:
    """A derived key the file sets is the file's, whatever changes: only defaults follow."""
    base = copy.deepcopy(DERIVING)
    base["controller"]["k_rate"] = 0.5
    base["sim"]["duration_s"] = 7.0
    m = load_mission_text(yaml.safe_dump(base), "m.yaml").with_values(
        {"controller.alpha": 40.0, "reference.timing.speed_mps": 0.25})
    assert m.controller.k_rate == 0.5 and m.sim.duration_s == 7.0


def test_a_mission_changed_with_replace_is_not_read_from_stale_data() -> None:
    import dataclasses

    m = load_mission_text(yaml.safe_dump(DERIVING), "m.yaml")
    other = dataclasses.replace(m, controller=dataclasses.replace(m.controller, k_rate=0.3))
    assert other.with_values({"sim.dt_s": 0.001}).controller.k_rate == 0.3


def _short(tmp_path: Path) -> Path:
    data = copy.deepcopy(DERIVING)
    data["reference"]["final_m"] = [1.0, 0.0, 2.0]
    data["reference"]["safety_altitudes_m"] = [2.2]
    path = tmp_path / "short.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


def test_sim_duration_override_stores_the_changed_mission(call_slung, tmp_path: Path) -> None:
    """`slung sim --dt`: the log's mission.yaml is the mission flown (loading it gives the
    stored resolved mission), not the file before the flag."""
    path = _short(tmp_path)
    out = tmp_path / "run.mcap"
    code, _, err = call_slung("sim", path, "--dt", "0.001", "-q", "-o", out)
    assert code == 0, err
    run = read_run(out)
    stored = json.loads(run.mission_json)
    again = load_mission_text(run.mission_yaml, "attachment")
    assert again.to_dict() == stored and stored["sim"]["dt_s"] == 0.001
    assert "--dt" not in run.mission_yaml and "sim.dt_s = 0.001" in run.mission_yaml


def test_a_sweep_row_is_slung_sim_of_the_edited_file(call_slung, tmp_path: Path) -> None:
    """Varying the path speed moves the derived sim.duration_s: run 0 of the sweep flies what
    `slung sim` flies from the edited file (same metrics, the same final load position), and
    its log's mission.yaml is that mission."""
    path = _short(tmp_path)
    sweep = tmp_path / "sweep.yaml"
    sweep.write_text(f"mission: {path.name}\nmethod: grid\nseed: 3\n"
                     "vary:\n  reference.timing.speed_mps: {values: [0.25]}\n")
    table, logs = tmp_path / "table.csv", tmp_path / "logs"
    code, _, err = call_slung("sweep", sweep, "-o", table, "--logs", logs, "-q")
    assert code in (0, 1), err
    [row] = list(csv.DictReader(io.StringIO(table.read_text())))
    edited = yaml.safe_load(path.read_text())
    edited["reference"]["timing"]["speed_mps"] = 0.25
    edited["sim"]["seed"] = int(row["seed"])
    edited_path = tmp_path / "edited.yaml"
    edited_path.write_text(yaml.safe_dump(edited, sort_keys=False))
    solo = tmp_path / "solo.mcap"
    code, _, err = call_slung("sim", edited_path, "-q", "-o", solo)
    assert code == 0, err
    code, doc, err = call_slung("analyze", solo, "--json", "-")
    metrics = json.loads(doc)["runs"][0]["metrics"]
    for name in ("tracking.final_m", "tracking.rms_m", "swing.peak_deg", "tension.max_n"):
        assert float(row[name]) == metrics[name], name
    swept = read_run(next(logs.iterdir()))
    flown = read_run(solo)
    assert swept.time_s[-1] == flown.time_s[-1]  # the path's duration + 60 s, derived again
    assert json.loads(swept.mission_json)["sim"]["duration_s"] == \
        json.loads(flown.mission_json)["sim"]["duration_s"]
    again = load_mission_text(swept.mission_yaml, "attachment")
    assert again.to_dict() == json.loads(swept.mission_json)
