"""Missions that `slung mission` accepts but the hover check cannot be made for (issue 16 item
13): check and sim say so in one line naming the key (exit 2), in seconds, and write no log;
the check's memory for a sensor delay is bounded (MAX_DELAY_PERIODS)."""

from __future__ import annotations

import time
from pathlib import Path

import pytest
import yaml

from slungcli.mission import load_mission_text, scenario_path
from slungcli.sim import stability
from slungcli.sim.stability_flight import MAX_DELAY_PERIODS, HoverCheckError


def _scenario3(**changes) -> dict:
    data = yaml.safe_load(scenario_path(3).read_text())
    for key, value in changes.items():
        section, _, name = key.partition(".")
        data.setdefault(section, {})
        target = data[section]
        *parents, leaf = name.split(".")
        for parent in parents:
            target = target.setdefault(parent, {})
        target[leaf] = value
    return data


CASES = [
    ({"controller.model.quad_mass_kg": 1e4}, "controller.model", "no hover equilibrium"),
    ({"sensors.delay_s": 1.0}, "sensors.delay_s", "1000 control periods"),
    ({"sensors.delay_s": 0.2, "sim.dt_s": 1e-5}, "sensors.delay_s", "20000 control periods"),
]


@pytest.mark.parametrize(("changes", "key", "said"), CASES)
@pytest.mark.parametrize("command", ["check", "sim"])
def test_a_mission_the_hover_check_cannot_handle_is_one_line(call_slung, tmp_path: Path,
                                                             changes, key, said,
                                                             command) -> None:
    mission = tmp_path / "m.yaml"
    mission.write_text(yaml.safe_dump(_scenario3(**changes)))
    code, _, err = call_slung("mission", mission)
    assert code == 0, err  # a valid mission file
    args = [command, mission] if command == "check" else \
        [command, mission, "--duration", "0.2", "-q", "-o", tmp_path / "r.mcap"]
    start = time.perf_counter()
    code, _, err = call_slung(*args)
    assert time.perf_counter() - start < 15
    lines = err.strip().splitlines()
    assert code == 2 and len(lines) == 1, err  # the error alone: not scenario 3's warning
    assert lines[0].startswith(f"slung: error: {mission}: {key}: ") and said in lines[0]
    assert not (tmp_path / "r.mcap").exists()


def test_the_longest_delay_the_check_models_is_checked_in_seconds() -> None:
    """MAX_DELAY_PERIODS periods of delay: the largest lifted state, checked (no error)."""
    data = _scenario3(**{"sensors.delay_s": MAX_DELAY_PERIODS * 0.001})
    m = load_mission_text(yaml.safe_dump(data), "m")
    start = time.perf_counter()
    report = stability.check_hover(m)
    assert report.flight is not None and report.flight.delay_periods == MAX_DELAY_PERIODS
    assert report.flight.n_states == 15 + 4 * MAX_DELAY_PERIODS
    assert time.perf_counter() - start < 20  # ~1 s alone; BLAS threads on a busy machine
    longer = load_mission_text(yaml.safe_dump(
        _scenario3(**{"sensors.delay_s": (MAX_DELAY_PERIODS + 1) * 0.001})), "m")
    with pytest.raises(HoverCheckError, match="101 control periods"):
        stability.check_hover(longer)
