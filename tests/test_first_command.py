"""Issue 17 A.6: a step the loop cannot fly. A hover 30 m above the start or a waypoint 5000 m
away asks, at t = 0, for far more thrust than any vehicle gives (the loop then diverges in
milliseconds) while `check` says STABLE: `plan`, `check` and `sim` warn before flying, naming
the key to change; `sim` stores the warning in the log."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from slungcli.log.reader_summary import read_metadata
from slungcli.mission import load_mission_file, scenario_path
from slungcli.sim.first_command import first_command_warning, first_thrust_n


def _hover_30m(mission_dict) -> dict:
    m = mission_dict()
    m["reference"] = {"kind": "hover", "position_m": [1.0, 2.0, 30.5]}
    m["sim"]["duration_s"] = 1.0
    return m


def test_the_first_thrust_is_the_reactive_law_at_the_start(mission_dict, write_mission) -> None:
    """Independent check: at rest, hanging, with the reference 30 m straight above, f^n is
    m (-k_pz e_z + g) e3 (ERRATA eq. 9 / 12 with no swing and no velocity): |f| = 1.146 (4 x 30
    + 9.81) N, and without rotors the limit is 5 x hover."""
    m = load_mission_file(write_mission(_hover_30m(mission_dict)))
    thrust, limit, what = first_thrust_n(m)
    assert thrust == pytest.approx(1.146 * (4.0 * 30.0 + 9.81), rel=1e-12)
    assert limit == pytest.approx(5 * 1.146 * 9.81) and "5 x hover" in what
    said = first_command_warning(m)
    assert said is not None and "reference.position_m" in said and "use a path" in said
    assert "148.8 N" in said


@pytest.mark.parametrize("command", ["plan", "check"])
def test_plan_and_check_warn(call_slung, write_mission, mission_dict, command) -> None:
    code, _out, err = call_slung(command, write_mission(_hover_30m(mission_dict)))
    assert code == 0, err  # stable at hover: the linear check cannot see the step
    [line] = [x for x in err.splitlines() if "first command" in x]
    assert line.startswith("warning: the first command asks 148.8 N of thrust")
    assert "reference.position_m" in line


def test_sim_warns_before_flying_and_stores_it(call_slung, write_mission, mission_dict,
                                               tmp_path: Path) -> None:
    far = mission_dict()
    far["reference"] = {"kind": "waypoints", "waypoints_m": [[5000.0, 0.0, 2.0]]}
    far["sim"]["duration_s"] = 0.5
    log = tmp_path / "far.mcap"
    code, _, err = call_slung("sim", write_mission(far, "far.yaml"), "-o", log)
    lines = err.splitlines()
    first = next(i for i, x in enumerate(lines) if "first command" in x)
    assert "reference.waypoints_m[0]" in lines[first]
    assert sum("first command" in x for x in lines) == 1  # said once, before the run
    assert code == 1  # and it diverges
    with open(log, "rb") as handle:
        assert any("first command" in w for w in json.loads(read_metadata(handle)["warnings"]))


def test_the_rotors_limit_and_the_shipped_missions(mission_dict, write_mission) -> None:
    for number in (1, 2, 3):  # the shipped missions start within reach
        assert first_command_warning(load_mission_file(scenario_path(number))) is None
    data = _hover_30m(mission_dict)
    data["reference"]["position_m"] = [1.0, 2.0, 3.5]  # 3 m up: 1.146 (12 + 9.81) = 25.0 N
    data["vehicle"]["rotors"] = {"layout": "x", "arm_length_m": 0.2, "thrust_coefficient": 1e-5,
                                 "torque_coefficient": 1.5e-7, "min_speed_radps": 0,
                                 "max_speed_radps": 700, "time_constant_s": 0.02}
    m = load_mission_file(write_mission(data))
    thrust, limit, what = first_thrust_n(m)
    assert limit == pytest.approx(4e-5 * 700**2) and "rotors" in what
    assert thrust > limit and first_command_warning(m) is not None
    assert np.isfinite(thrust)
