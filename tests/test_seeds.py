"""Issue 17 A.7: seeds from the command line. `slung sim --seed N` flies the mission with
sim.seed N (stored in the log), and a sweep may list its runs' seeds, so that a claim such as
"holds for seeds 0-19" can be checked as stated."""

from __future__ import annotations

import csv
import io
import json
from pathlib import Path

from slungcli.log.reader_summary import read_metadata
from slungcli.mission import MissionError
from slungcli.sweep.runner import tasks
from slungcli.sweep.spec import sweep_from_text


def _noisy(mission_dict) -> dict:
    m = mission_dict()
    m["sim"]["duration_s"] = 0.5
    m["sensors"] = {"position_noise_m": 0.01, "velocity_noise_mps": 0.03}
    return m


def _metadata(path: Path) -> dict:
    with open(path, "rb") as handle:
        return read_metadata(handle)


def _metrics(call_slung, log: Path) -> dict:
    code, out, err = call_slung("analyze", log, "--json", "-")
    assert code in (0, 1), err
    return json.loads(out)["runs"][0]["metrics"]


def test_sim_seed_is_the_missions_seed_and_is_stored(call_slung, write_mission, mission_dict,
                                                     tmp_path: Path) -> None:
    data = _noisy(mission_dict)
    base = write_mission(data, "noisy.yaml")
    data["sim"]["seed"] = 5
    five = write_mission(data, "five.yaml")
    a, b, c = tmp_path / "a.mcap", tmp_path / "b.mcap", tmp_path / "c.mcap"
    assert call_slung("sim", base, "--seed", "5", "-q", "-o", a)[0] == 0
    assert call_slung("sim", five, "-q", "-o", b)[0] == 0
    assert call_slung("sim", base, "-q", "-o", c)[0] == 0
    assert _metadata(a)["seed"] == "5" and _metadata(c)["seed"] == "0"
    assert _metrics(call_slung, a) == _metrics(call_slung, b)  # the same run
    assert _metrics(call_slung, a) != _metrics(call_slung, c)  # other sensor noise
    code, _, err = call_slung("sim", base, "--seed", "-1", "-q", "-o", tmp_path / "d.mcap")
    assert code == 2 and err.strip().splitlines() == ["slung: error: --seed: must be >= 0, "
                                                      "got -1"]


SWEEP = "mission: {mission}\nmethod: grid\nvary:\n  sim.seed: {{values: [0, 5, 19]}}\n"


def test_a_sweep_lists_its_seeds(call_slung, write_mission, mission_dict,
                                 tmp_path: Path) -> None:
    mission = write_mission(_noisy(mission_dict), "noisy.yaml")
    sweep = tmp_path / "sweep.yaml"
    sweep.write_text(SWEEP.format(mission=mission))
    spec = sweep_from_text(sweep.read_text(), str(sweep), tmp_path)
    assert spec.runs == 3 and spec.keys == ()
    assert [(t.seed, t.values) for t in tasks(spec)] == [(0, ()), (5, ()), (19, ())]
    table = tmp_path / "table.csv"
    code, _, err = call_slung("sweep", sweep, "-o", table, "-q")
    assert code in (0, 1), err
    rows = list(csv.DictReader(io.StringIO(table.read_text())))
    assert [r["seed"] for r in rows] == ["0", "5", "19"]
    assert "sim.seed" not in rows[0]  # the seed column, once
    solo = tmp_path / "five.mcap"
    assert call_slung("sim", mission, "--seed", "5", "-q", "-o", solo)[0] == 0
    assert float(rows[1]["tracking.rms_m"]) == _metrics(call_slung, solo)["tracking.rms_m"]
    # with another varied key: the grid's product
    spec = sweep_from_text(f"mission: {mission}\nmethod: grid\nvary:\n"
                           "  sim.seed: {values: [1, 2]}\n"
                           "  vehicle.load_mass_kg: {values: [0.1, 0.2]}\n", "s.yaml",
                           tmp_path)
    assert [(t.seed, dict(t.values)) for t in tasks(spec)] == [
        (1, {"vehicle.load_mass_kg": 0.1}), (1, {"vehicle.load_mass_kg": 0.2}),
        (2, {"vehicle.load_mass_kg": 0.1}), (2, {"vehicle.load_mass_kg": 0.2})]


def test_listed_seeds_must_be_integers(write_mission, mission_dict, tmp_path: Path) -> None:
    mission = write_mission(_noisy(mission_dict), "noisy.yaml")
    for vary, says in (("{values: [0, 1.5]}", "sim.seed.values[1]: must be an integer"),
                       ("{uniform: [0, 9]}", "sim.seed takes {values: [seed, ...]}"),
                       ("{values: [-1]}", "must be an integer 0 .. 2^63-1")):
        try:
            sweep_from_text(f"mission: {mission}\nmethod: grid\nvary:\n  sim.seed: {vary}\n",
                            "s.yaml", tmp_path)
        except MissionError as exc:
            assert says in str(exc), str(exc)
        else:
            raise AssertionError(vary)
