"""Issue 19's mission keys: vehicle.winch, reference.delivery, environment.ground."""

from __future__ import annotations

import pytest
import yaml

from slungcli.mission import Delivery, Ground, MissionError, Winch, load_mission_text

WINCH = {"min_length_m": 0.3, "max_length_m": 15.0, "max_rate_mps": 0.5, "max_accel_mps2": 0.5,
         "time_constant_s": 0.1}


def _delivery(mission_dict, **delivery):
    data = mission_dict()  # start z 0.5, final z 2.5
    data["vehicle"]["winch"] = dict(WINCH)
    data["reference"]["delivery"] = {"lower_m": 3.0, **delivery}
    data["environment"] = {"ground_altitude_m": 0.0, "ground": {"friction": 0.4}}
    data["cable"] = {"model": "hybrid"}
    return data


def test_keys_load_as_dataclasses_with_defaults(mission_dict) -> None:
    m = load_mission_text(yaml.safe_dump(_delivery(mission_dict)))
    assert m.vehicle.winch == Winch(**WINCH)
    assert m.reference.delivery == Delivery(lower_m=3.0)
    assert m.environment.ground == Ground(friction=0.4, restitution=0.0)
    assert m.warnings == ()  # 2.5 m lowered 3 m reaches the ground
    # the default duration makes room for the delivery
    data, plain = _delivery(mission_dict), mission_dict()
    for d in (data, plain):
        d["sim"].pop("duration_s")
    longer = load_mission_text(yaml.safe_dump(data)).sim.duration_s
    assert longer > load_mission_text(yaml.safe_dump(plain)).sim.duration_s + 30.0


def test_absent_keys_keep_the_resolved_mission(mission_dict) -> None:
    m = load_mission_text(yaml.safe_dump(mission_dict()))
    out = m.to_dict()
    assert "winch" not in out["vehicle"] and "delivery" not in out["reference"]
    assert m.vehicle.winch is None and m.reference.delivery is None


@pytest.mark.parametrize("edit, key", [
    (lambda d: d["vehicle"].pop("winch"), "reference.delivery"),
    (lambda d: d["environment"].pop("ground_altitude_m"), "environment.ground"),
    (lambda d: d.update(cable={"model": "taut"}), "reference.delivery"),
    (lambda d: d["reference"]["delivery"].update(lower_m=20.0), "reference.delivery.lower_m"),
    (lambda d: d["vehicle"]["winch"].update(min_length_m=2.0), "vehicle.cable_length_m"),
    (lambda d: d["vehicle"]["winch"].update(max_rate_mps=0.0), "vehicle.winch.max_rate_mps"),
    (lambda d: d["environment"]["ground"].update(restitution=1.5),
     "environment.ground.restitution"),
    (lambda d: d["reference"]["delivery"].update(rest=1.0), "reference.delivery.rest"),
])
def test_bad_keys_name_the_key(mission_dict, edit, key) -> None:
    data = _delivery(mission_dict)
    edit(data)
    with pytest.raises(MissionError) as info:
        load_mission_text(yaml.safe_dump(data))
    assert info.value.key == key, str(info.value)


def test_a_lowering_that_stops_short_warns(mission_dict) -> None:
    m = load_mission_text(yaml.safe_dump(_delivery(mission_dict, lower_m=1.0)))
    assert len(m.warnings) == 1 and "never touches down" in m.warnings[0]


def test_waypoints_take_no_delivery(mission_dict) -> None:
    data = _delivery(mission_dict)
    data["reference"] = {"kind": "waypoints", "waypoints_m": [[0, 0, 1]],
                         "delivery": {"lower_m": 1.0}}
    with pytest.raises(MissionError, match="delivery"):
        load_mission_text(yaml.safe_dump(data))
