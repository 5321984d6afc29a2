"""The real-flight missions that ship with slung (issue 10): delivery, hover-gust, slack-snap.

Each passes its own criteria through the real commands (`slung sim`, `slung analyze`, exit 0),
`slung check` finds it stable, the same seed flies the same bytes and another seed other bytes
(all three have sensor noise, delivery turbulence too), and slack-snap really goes slack and
snaps taut, with the energy lost at the snap equal to the impulse's J^2 / (2 mu), the inelastic
collision's (realism.md: J = mu (n . dv), E = mu (n . dv)^2 / 2, mu = m_q m_l / (m_q + m_l)).
"""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest
import yaml

REPO = Path(__file__).resolve().parents[1]
MISSIONS = REPO / "slungcli" / "missions"
SHIPPED = ["delivery.yaml", "hover-gust.yaml", "slack-snap.yaml"]


def _with_seed(source: Path, folder: Path, seed: int) -> Path:
    """A copy of the mission with sim.seed changed (the file's only difference)."""
    data = yaml.safe_load(source.read_text())
    assert data["sim"]["seed"] != seed
    data["sim"]["seed"] = seed
    out = folder / source.name
    out.write_text(yaml.safe_dump(data, sort_keys=False))
    return out


@pytest.mark.parametrize("name", SHIPPED)
def test_mission_passes_its_own_criteria(name: str, run_slung, tmp_path: Path) -> None:
    mission = MISSIONS / name
    data = yaml.safe_load(mission.read_text())
    assert data.get("criteria"), "a shipped mission gates on its own criteria"
    code, out, err = run_slung("sim", mission, "-o", tmp_path / "run.mcap", "--quiet")
    assert code == 0, err
    code, out, err = run_slung("analyze", tmp_path / "run.mcap", "--json", tmp_path / "m.json")
    assert code == 0, out[-3000:] + err
    assert "Traceback" not in err
    report = json.loads((tmp_path / "m.json").read_text())
    assert report["passed"] is True
    # every criterion of the mission file was checked, from the mission, and passed
    checked = {c["name"]: c for c in report["runs"][0]["criteria"]}
    for metric in data["criteria"]:
        assert checked[metric]["passed"] is True, checked[metric]
        assert "mission" in checked[metric]["source"], checked[metric]


@pytest.mark.parametrize("name", SHIPPED)
def test_check_finds_it_stable(name: str, call_slung) -> None:
    code, out, err = call_slung("check", MISSIONS / name, "--json")
    assert code == 0, err
    result = json.loads(out)
    assert result["stable"] is True
    assert result["max_real_part_1ps"] < 0.0


@pytest.mark.parametrize("name", SHIPPED)
def test_same_seed_same_bytes_other_seed_other_bytes(name: str, run_slung,
                                                     tmp_path: Path) -> None:
    mission = MISSIONS / name
    logs = []
    for k in range(2):
        code, _, err = run_slung("sim", mission, "-o", tmp_path / f"same{k}.mcap", "--quiet")
        assert code == 0, err
        logs.append((tmp_path / f"same{k}.mcap").read_bytes())
    assert logs[0] == logs[1]
    other = _with_seed(mission, tmp_path, 12345)
    code, _, err = run_slung("sim", other, "-o", tmp_path / "other.mcap", "--quiet")
    assert code == 0, err
    assert (tmp_path / "other.mcap").read_bytes() != logs[0]


def test_slack_snap_goes_slack_and_snaps_taut(tmp_path: Path) -> None:
    import slungcli as slung

    mission = slung.load_mission(MISSIONS / "slack-snap.yaml")
    run = slung.simulate(mission)
    assert run.status == "ok"
    m = slung.analyze(run).metrics
    assert m["cable.slack_count"] >= 1
    assert m["cable.slack_time_s"] > 0.1
    assert m["tension.min_n"] == 0.0  # the hybrid cable: zero while slack, never negative
    assert m["cable.max_snap_impulse_ns"] > 0.0
    assert m["cable.energy_lost_j"] > 0.0
    snaps = [e for e in run.events if e.name == "snap"]
    assert snaps, "no snap event"
    # the largest snap's energy is its impulse's J^2 / (2 mu) (an inelastic collision along
    # the cable); the events print 4 significant digits, so compare to 1e-3
    v = mission.vehicle
    mu = v.quad_mass_kg * v.load_mass_kg / (v.quad_mass_kg + v.load_mass_kg)
    pairs = [tuple(float(x) for x in re.findall(r"impulse ([0-9.eE+-]+) N s, ([0-9.eE+-]+) J",
                                                 e.message)[0]) for e in snaps]
    impulse, energy = max(pairs)
    assert impulse == pytest.approx(m["cable.max_snap_impulse_ns"], rel=1e-3)
    assert energy == pytest.approx(impulse ** 2 / (2.0 * mu), rel=2e-3)
    # the parcel is on the reference again after the snap, hanging, the vehicle upright
    assert m["tracking.final_m"] < 0.02
    assert m["attitude.max_tilt_deg"] < 20.0


def test_hover_gust_decays_at_the_linearised_rate() -> None:
    """The gust's swing decays with a damping ratio near `slung check`'s swing mode: the check
    leaves out the motor lag, the 250 Hz hold and the 10 ms delay, which take damping away, so
    the run's is lower, but of the same order (within a factor of 2)."""
    import slungcli as slung

    mission = slung.load_mission(MISSIONS / "hover-gust.yaml")
    check = slung.check(mission)
    linear = check.swing_damping_ratio
    metrics = slung.analyze(slung.simulate(mission)).metrics
    zeta = metrics["swing.damping_ratio"]
    assert zeta is not None and zeta > 0.0
    assert 0.5 * linear < zeta < 1.5 * linear
    # the swing was excited by the gust, not present before it (calm air until 8 s)
    assert metrics["swing.peak_time_s"] > 8.0
    assert metrics["swing.growth_rate_1ps"] < 0.0
