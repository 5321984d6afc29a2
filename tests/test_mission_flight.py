"""Issue 10's mission keys (rotors, drag, cable, environment, wind, sensors, the controller's rate
and model): each accepted with valid values and its defaults right, each bad value refused in
one line naming the file and the key (in-process and through the real `slung` command), the
cross-key checks, the warnings, and `Mission.with_values` reaching into the new sections.

The expected values come from the issue's text (its example mission and the defaults it states)
and from the formulas of realism.md, written out here, not from the code.
"""

from __future__ import annotations

import copy
import dataclasses
import json
import math
from pathlib import Path
from typing import Any

import pytest
import yaml

from slungcli.mission import (
    Cable,
    Controller,
    ControllerModel,
    Drag,
    Environment,
    Gust,
    Mission,
    MissionError,
    Rotors,
    Sensors,
    Turbulence,
    Vehicle,
    Wind,
    load_mission_file,
    load_mission_text,
    mission_from_dict,
    mission_from_stored,
    scenario_path,
)

DELETE = object()
INF, NAN = float("inf"), float("nan")

# the issue's "Mission keys" example, every key given
ROTORS = {"layout": "x", "arm_length_m": 0.2, "thrust_coefficient": 1.0e-5,
          "torque_coefficient": 1.5e-7, "min_speed_radps": 0, "max_speed_radps": 1500,
          "time_constant_s": 0.02}
DRAG = {"quad_coefficients": [0.01, 0.01, 0.02], "load_drag_coefficient": 0.47,
        "load_area_m2": 0.01}
ENVIRONMENT = {
    "air_density_kgpm3": 1.225, "ground_altitude_m": -1.0,
    "wind": {"mean_mps": [3.0, 0.0, 0.0],
             "gusts": [{"start_s": 10.0, "duration_s": 2.0, "peak_mps": [4.0, 0.0, 0.0]},
                       {"start_s": 20.0, "duration_s": 1.0, "peak_mps": [0.0, -2.0, 0.5]}],
             "turbulence": {"model": "dryden", "intensity": "moderate"}}}
SENSORS = {"position_noise_m": 0.002, "velocity_noise_mps": 0.01,
           "cable_direction_noise_rad": 0.01, "attitude_noise_rad": 0.002,
           "body_rate_noise_radps": 0.005, "delay_s": 0.005}
CONTROLLER_MODEL = {"quad_mass_kg": 1.05, "load_mass_kg": 0.2, "cable_length_m": 0.7}


@pytest.fixture
def full_dict(mission_dict) -> Any:
    """A factory of the conftest path mission with every issue-10 key given (the issue's
    example values; the ground below the path's lowest point, z = 0.5)."""

    def make() -> dict[str, Any]:
        data = mission_dict()
        data["vehicle"]["rotors"] = copy.deepcopy(ROTORS)
        data["vehicle"]["drag"] = copy.deepcopy(DRAG)
        data["cable"] = {"model": "hybrid"}
        data["environment"] = copy.deepcopy(ENVIRONMENT)
        data["sensors"] = copy.deepcopy(SENSORS)
        data["controller"]["rate_hz"] = 500
        data["controller"]["model"] = copy.deepcopy(CONTROLLER_MODEL)
        return data

    return make


def _load(data: dict[str, Any], source: str = "m.yaml") -> Mission:
    return load_mission_text(yaml.safe_dump(data, sort_keys=False), source)


def _set(data: dict[str, Any], key: str, value: Any) -> dict[str, Any]:
    """Set (or delete, with DELETE) the value at a dotted path; `name[i]` indexes a list."""
    parts = key.split(".")
    node: Any = data
    for part in parts[:-1]:
        name, _, index = part.partition("[")
        node = node.setdefault(name, {})
        if index:
            node = node[int(index.rstrip("]"))]
    if value is DELETE:
        del node[parts[-1]]
    else:
        node[parts[-1]] = value
    return data


# ---------------------------------------------------------------------------------------------
# the dataclasses: PLAN10's names and fields, and defaults for code that does not give them


def _fields(cls: type) -> list[tuple[str, Any]]:
    return [(f.name, f.default) for f in dataclasses.fields(cls)]


def test_the_dataclasses_have_the_fixed_names_fields_and_defaults() -> None:
    missing = dataclasses.MISSING
    assert _fields(Rotors) == [(n, missing) for n in (
        "layout", "arm_length_m", "thrust_coefficient", "torque_coefficient", "min_speed_radps",
        "max_speed_radps", "time_constant_s")] + [
            ("drag_coefficient", 0.0), ("inflow_coefficient", 0.0)]
    assert _fields(Drag) == [("quad_coefficients", None), ("load_drag_coefficient", None),
                             ("load_area_m2", None)]
    assert _fields(Cable) == [("model", "hybrid")]
    assert _fields(Gust) == [("start_s", missing), ("duration_s", missing),
                             ("peak_mps", missing)]
    assert _fields(Turbulence) == [("model", "dryden"), ("intensity", None), ("sigma_mps", None),
                                   ("length_scale_m", None)]
    assert _fields(Wind) == [("mean_mps", (0.0, 0.0, 0.0)), ("gusts", ()),
                             ("turbulence", None)]
    assert _fields(Environment) == [("air_density_kgpm3", 1.225), ("ground_altitude_m", None),
                                    ("wind", None), ("ground", None)]  # issue 19: ground
    assert _fields(Sensors) == [(n, 0.0) for n in (
        "position_noise_m", "velocity_noise_mps", "cable_direction_noise_rad",
        "attitude_noise_rad", "body_rate_noise_radps", "delay_s")]
    assert _fields(ControllerModel) == [("quad_mass_kg", None), ("load_mass_kg", None),
                                        ("cable_length_m", None)]
    assert _fields(Vehicle)[-3:] == [("rotors", None), ("drag", None), ("winch", None)]
    assert _fields(Controller)[-2:] == [("rate_hz", None), ("model", None)]
    fields = dict(_fields(Mission))
    assert (fields["cable"], fields["environment"], fields["sensors"]) == (Cable(), None, None)
    for cls in (Rotors, Drag, Cable, Gust, Turbulence, Wind, Environment, Sensors,
                ControllerModel):
        assert cls.__dataclass_params__.frozen, cls
    # code that builds the old dataclasses without the new fields keeps working
    v = Vehicle(1.0, 0.2, 0.7, (0.01, 0.01, 0.02))
    assert (v.rotors, v.drag) == (None, None)
    c = Controller((-1.0,) * 3, (-1.0,) * 3, -1.0, 20.0, 1.0, 0.001, 0.9)
    assert (c.rate_hz, c.model) == (None, None)


def test_rotor_thrust_and_turbulence_w20_helpers() -> None:
    r = Rotors(**{**ROTORS, "min_speed_radps": 0.0, "max_speed_radps": 1500.0})
    assert r.max_thrust_n == pytest.approx(4 * 1.0e-5 * 1500.0**2, rel=1e-15)  # 90 N
    # MIL-F-8785C W20: 15, 30, 45 kt; 1 kt = 1852 m / 3600 s
    for intensity, knots in (("light", 15), ("moderate", 30), ("severe", 45)):
        assert Turbulence(intensity=intensity).w20_mps == pytest.approx(knots * 0.5144444444,
                                                                        rel=1e-9)
    assert Turbulence(sigma_mps=1.0, length_scale_m=100.0).w20_mps is None


# ---------------------------------------------------------------------------------------------
# good missions: every new key accepted, the defaults right


def test_every_new_key_is_accepted_with_the_values_given(full_dict) -> None:
    m = _load(full_dict())
    assert m.vehicle.rotors == Rotors("x", 0.2, 1.0e-5, 1.5e-7, 0.0, 1500.0, 0.02)
    assert m.vehicle.drag == Drag((0.01, 0.01, 0.02), 0.47, 0.01)
    assert m.cable == Cable("hybrid")
    env = m.environment
    assert env is not None and env.wind is not None
    assert (env.air_density_kgpm3, env.ground_altitude_m) == (1.225, -1.0)
    assert env.wind.mean_mps == (3.0, 0.0, 0.0)
    assert env.wind.gusts == (Gust(10.0, 2.0, (4.0, 0.0, 0.0)), Gust(20.0, 1.0, (0.0, -2.0, 0.5)))
    assert env.wind.turbulence == Turbulence("dryden", "moderate", None, None)
    assert m.sensors == Sensors(0.002, 0.01, 0.01, 0.002, 0.005, 0.005)
    assert m.controller.rate_hz == 500.0
    assert m.controller.model == ControllerModel(1.05, 0.2, 0.7)
    # moderate turbulence in a 3 m/s wind: sigma_u / V = 1.003 at rest (issue 17)
    assert [w.split(":")[0] for w in m.warnings] == ["environment.wind.turbulence"]
    # the types the kernel reads: floats and tuples, never ints or lists
    assert isinstance(m.vehicle.rotors.max_speed_radps, float)
    assert isinstance(m.controller.rate_hz, float)
    assert isinstance(env.wind.gusts, tuple) and isinstance(env.wind.gusts[0].peak_mps, tuple)


def test_the_issue_example_block_loads_as_written(mission_dict) -> None:
    """The YAML of the issue's "Mission keys" section, pasted into a mission (ground below the
    path, which starts at z = 0.5)."""
    block = """
cable:
  model: hybrid
environment:
  air_density_kgpm3: 1.225
  ground_altitude_m: 0.0
  wind:
    mean_mps: [3.0, 0.0, 0.0]
    gusts:
      - {start_s: 10.0, duration_s: 2.0, peak_mps: [4.0, 0.0, 0.0]}
    turbulence: {model: dryden, intensity: moderate}
sensors:
  position_noise_m: 0.002
  velocity_noise_mps: 0.01
  cable_direction_noise_rad: 0.01
  attitude_noise_rad: 0.002
  body_rate_noise_radps: 0.005
  delay_s: 0.005
"""
    data = mission_dict()
    data["vehicle"]["rotors"] = ROTORS
    data["vehicle"]["drag"] = DRAG
    data["controller"]["rate_hz"] = 500
    data["controller"]["model"] = {"quad_mass_kg": 1.0, "load_mass_kg": 0.2,
                                   "cable_length_m": 0.7}
    data["sim"]["seed"] = 0
    m = load_mission_text(yaml.safe_dump(data, sort_keys=False) + block, "issue.yaml")
    assert m.environment is not None and m.environment.ground_altitude_m == 0.0
    assert m.sensors is not None and m.sensors.delay_s == 0.005


def test_defaults_without_the_new_keys(mission_dict) -> None:
    m = _load(mission_dict())
    assert m.cable.model == "hybrid"  # new missions: the cable that can go slack
    assert (m.environment, m.sensors) == (None, None)
    assert (m.vehicle.rotors, m.vehicle.drag) == (None, None)
    assert (m.controller.rate_hz, m.controller.model) == (None, None)
    assert m.sim.seed == 0


def test_defaults_of_empty_sections(mission_dict) -> None:
    data = mission_dict()
    data["vehicle"]["drag"] = {}
    data["cable"] = {}
    data["environment"] = {"wind": {"turbulence": {"intensity": "light"}}}
    data["sensors"] = {}
    data["controller"]["model"] = {}
    m = _load(data)
    assert m.vehicle.drag == Drag(None, None, None)  # no drag of any kind
    assert m.cable.model == "hybrid"
    # still air at 1.225 kg/m^3 (ISA sea level), no ground
    assert m.environment == Environment(1.225, None, Wind(
        (0.0, 0.0, 0.0), (), Turbulence("dryden", "light", None, None)))
    assert m.sensors == Sensors(0.0, 0.0, 0.0, 0.0, 0.0, 0.0)  # keys absent: 0
    assert m.controller.model == ControllerModel(None, None, None)  # the true values


def test_sigma_and_length_scale_instead_of_intensity(mission_dict) -> None:
    data = mission_dict()
    data["environment"] = {"wind": {"turbulence": {"sigma_mps": 1.06, "length_scale_m": 200}}}
    turbulence = _load(data).environment.wind.turbulence
    assert turbulence == Turbulence("dryden", None, 1.06, 200.0)


def test_only_quad_or_only_load_drag(mission_dict) -> None:
    data = mission_dict()
    data["vehicle"]["drag"] = {"quad_coefficients": [0.005, 0.005, 0.01]}
    assert _load(data).vehicle.drag == Drag((0.005, 0.005, 0.01), None, None)
    data["vehicle"]["drag"] = {"load_drag_coefficient": 1.0, "load_area_m2": 0.07}
    assert _load(data).vehicle.drag == Drag(None, 1.0, 0.07)


def test_range_edges_of_the_new_keys_are_allowed(full_dict) -> None:
    data = full_dict()
    data["vehicle"]["rotors"].update(min_speed_radps=0.0, max_speed_radps=1e4,
                                     time_constant_s=0.001)  # = sim.dt_s: allowed with rk4
    data["sensors"].update(position_noise_m=0.0, delay_s=0.0, cable_direction_noise_rad=1.0)
    data["controller"]["rate_hz"] = 1000.0  # = 1 / sim.dt_s
    data["environment"]["wind"]["gusts"][0]["start_s"] = 0.0
    data["environment"]["wind"]["mean_mps"] = [60.0, 0.0, 80.0]  # length exactly 100 m/s
    m = _load(data)
    assert m.controller.rate_hz == 1000.0 and m.sensors.delay_s == 0.0
    assert m.vehicle.rotors.time_constant_s == 0.001


def test_controller_rates_and_delays_that_divide(mission_dict) -> None:
    for dt, rate, delay in ((0.001, 500.0, 0.005), (0.001, 250.0, 0.007), (0.002, 100.0, 0.01),
                            (1e-4, 400.0, 0.0123), (0.001, 1.0, 0.0)):
        data = mission_dict()
        data["sim"].update(dt_s=dt, duration_s=2.0, log_rate_hz=10.0)
        data["controller"]["rate_hz"] = rate
        data["sensors"] = {"delay_s": delay}
        m = _load(data)
        assert (m.controller.rate_hz, m.sensors.delay_s) == (rate, delay)


def test_the_motor_lag_shorter_than_a_step_is_fine_with_dop853(full_dict) -> None:
    """rk4 cannot follow a lag shorter than its step (refused below); the error-controlled
    reference integrator can."""
    data = full_dict()
    data["vehicle"]["rotors"]["time_constant_s"] = 0.0005
    data["sim"]["integrator"] = "dop853"
    assert _load(data).vehicle.rotors.time_constant_s == 0.0005


# ---------------------------------------------------------------------------------------------
# resolved mission, digest, round trip


def test_resolved_mission_carries_the_new_keys_and_round_trips(full_dict) -> None:
    m = _load(full_dict())
    data = json.loads(m.to_json())
    assert data["cable"] == {"model": "hybrid"}
    assert data["vehicle"]["rotors"]["max_speed_radps"] == 1500.0
    assert data["vehicle"]["drag"]["quad_coefficients"] == [0.01, 0.01, 0.02]
    assert data["environment"]["wind"]["gusts"][1] == {"start_s": 20.0, "duration_s": 1.0,
                                                       "peak_mps": [0.0, -2.0, 0.5]}
    assert data["environment"]["wind"]["turbulence"]["intensity"] == "moderate"
    assert data["sensors"]["delay_s"] == 0.005
    assert data["controller"]["rate_hz"] == 500.0
    assert data["controller"]["model"]["cable_length_m"] == 0.7
    back = mission_from_dict(data, "m.yaml")
    assert back == m and back.digest() == m.digest()
    # every new key is part of the digest: change one, the digest changes
    digests = {m.digest()}
    for key, value in (("cable.model", "taut"), ("sensors.delay_s", 0.004),
                       ("environment.wind.gusts[1].peak_mps", [0.0, -2.0, 0.6]),
                       ("vehicle.rotors.layout", "plus"), ("controller.rate_hz", 250.0),
                       ("environment.air_density_kgpm3", 1.2)):
        digests.add(m.with_values({key: value}).digest())
    assert len(digests) == 7


def test_missions_without_the_new_keys_resolve_with_nulls(mission_dict) -> None:
    data = json.loads(_load(mission_dict()).to_json())
    assert data["cable"] == {"model": "hybrid"}
    assert (data["environment"], data["sensors"]) == (None, None)
    assert (data["vehicle"]["rotors"], data["vehicle"]["drag"]) == (None, None)
    assert (data["controller"]["rate_hz"], data["controller"]["model"]) == (None, None)
    assert mission_from_dict(data, "m.yaml") == _load(mission_dict())


@pytest.mark.parametrize("number", [1, 2, 3])
def test_the_paper_scenarios_fly_the_taut_cable(number: int) -> None:
    m = load_mission_file(scenario_path(number))
    assert m.cable == Cable("taut")
    assert "cable: {model: taut}" in m.yaml_text
    assert (m.environment, m.sensors, m.vehicle.rotors, m.vehicle.drag) == (None,) * 4
    assert (m.controller.rate_hz, m.controller.model) == (None, None)


def test_a_stored_mission_from_before_the_hybrid_cable_is_taut(mission_dict) -> None:
    """Logs written before issue 10 carry no `cable` key and were flown with the taut model: a
    re-run reads them as taut (a mission file without `cable:` is hybrid)."""
    data = json.loads(_load(mission_dict()).to_json())
    for key in ("cable", "environment", "sensors"):
        del data[key]
    del data["vehicle"]["rotors"], data["vehicle"]["drag"]
    del data["controller"]["rate_hz"], data["controller"]["model"]
    assert mission_from_stored(copy.deepcopy(data), "old.mcap").cable.model == "taut"
    assert mission_from_dict(copy.deepcopy(data), "file").cable.model == "hybrid"
    data["cable"] = {"model": "hybrid"}
    assert mission_from_stored(data, "new.mcap").cable.model == "hybrid"


def test_slung_sim_re_runs_an_old_log_with_the_taut_cable(tmp_path: Path, call_slung) -> None:
    """The real `slung sim OLD.mcap`: the stored mission without `cable` re-runs taut."""
    from slungcli.log.reader_summary import read_text_attachment
    from slungcli.log.writer import encode_run
    from slungcli.sim.closed_loop import run_loop

    m = load_mission_file(scenario_path(1)).with_values({"sim.duration_s": 0.05})
    record = run_loop(m).record
    old = json.loads(record.mission_json)
    del old["cable"]
    old_log = tmp_path / "old.mcap"
    old_log.write_bytes(encode_run(dataclasses.replace(record, mission_json=json.dumps(old))))
    new_log = tmp_path / "new.mcap"
    code, _out, err = call_slung("sim", old_log, "-o", new_log)
    assert code == 0, err
    with new_log.open("rb") as handle:
        assert json.loads(read_text_attachment(handle, "mission.json"))["cable"] == {
            "model": "taut"}


# ---------------------------------------------------------------------------------------------
# Mission.with_values into the new sections


def test_with_values_creates_the_sections_it_reaches(mission_dict) -> None:
    m = _load(mission_dict())
    assert m.environment is None
    m2 = m.with_values({"environment.wind.mean_mps[0]": 2.0, "vehicle.load_mass_kg": 0.3})
    assert m2.environment == Environment(1.225, None, Wind((2.0, 0.0, 0.0), (), None))
    assert m2.vehicle.load_mass_kg == 0.3
    assert m.environment is None and m.vehicle.load_mass_kg == 0.146  # the original unchanged
    m3 = m.with_values({"sensors.delay_s": 0.005, "controller.rate_hz": 250,
                        "controller.model.load_mass_kg": 0.25, "cable.model": "taut",
                        "environment.ground_altitude_m": -5.0})
    assert m3.sensors == Sensors(delay_s=0.005)
    assert m3.controller.rate_hz == 250.0
    assert m3.controller.model == ControllerModel(load_mass_kg=0.25)
    assert m3.cable.model == "taut"
    assert m3.environment.ground_altitude_m == -5.0


def test_with_values_into_gusts_and_rotors(full_dict) -> None:
    m = _load(full_dict())
    m2 = m.with_values({"environment.wind.gusts[1].duration_s": 3.0,
                        "environment.wind.gusts[0].peak_mps[0]": 5.0,
                        "vehicle.rotors.max_speed_radps": 1200.0})
    assert m2.environment.wind.gusts == (Gust(10.0, 2.0, (5.0, 0.0, 0.0)),
                                         Gust(20.0, 3.0, (0.0, -2.0, 0.5)))
    assert m2.vehicle.rotors.max_speed_radps == 1200.0


@pytest.mark.parametrize(("values", "key", "words"), [
    ({"environment.wind.gusts[1].duration_s": -1.0}, "environment.wind.gusts[1].duration_s",
     ("> 0",)),
    ({"environment.wind.gusts[2].start_s": 1.0}, "environment.wind.gusts[2].start_s",
     ("index 2 out of range", "2 items")),
    ({"environment.wind.mean_mps[1]": NAN}, "environment.wind.mean_mps[1]", ("finite",)),
    ({"controller.rate_hz": 300.0}, "controller.rate_hz", ("whole number",)),
    ({"sensors.delay_s": -0.001}, "sensors.delay_s", (">= 0",)),
    ({"environment.wind.turbulence.sigma_mps": 1.0}, "environment.wind.turbulence.sigma_mps",
     ("not with intensity",)),
    ({"vehicle.rotors.spin": 1}, "vehicle.rotors.spin", ("unknown key",)),
], ids=["gust-duration", "gust-index", "mean-nan", "rate", "delay", "turbulence", "rotor-key"])
def test_with_values_validates_the_new_keys(full_dict, values, key, words) -> None:
    with pytest.raises(MissionError) as info:
        _load(full_dict()).with_values(values)
    assert info.value.key == key, str(info.value)
    for word in words:
        assert word in str(info.value)


def test_with_values_cannot_make_half_a_rotor_section(mission_dict) -> None:
    with pytest.raises(MissionError) as info:
        _load(mission_dict()).with_values({"vehicle.rotors.layout": "plus"})
    assert info.value.key == "vehicle.rotors.arm_length_m"
    assert "missing" in str(info.value)
    with pytest.raises(MissionError, match="out of range"):
        _load(mission_dict()).with_values({"environment.wind.gusts[0].start_s": 1.0})


# ---------------------------------------------------------------------------------------------
# bad values: one line naming the file and the key, exit 2

GUSTS = "environment.wind.gusts"
TURB = "environment.wind.turbulence"

# (id, edits on the full mission, key the message must name, words it must contain)
BAD: list[tuple[str, list[tuple[str, Any]], str, tuple[str, ...]]] = [
    # non-finite numbers
    ("nan-thrust-coefficient", [("vehicle.rotors.thrust_coefficient", NAN)],
     "vehicle.rotors.thrust_coefficient", ("finite",)),
    ("inf-air-density", [("environment.air_density_kgpm3", INF)],
     "environment.air_density_kgpm3", ("finite",)),
    ("nan-ground", [("environment.ground_altitude_m", NAN)], "environment.ground_altitude_m",
     ("finite",)),
    ("nan-in-mean-wind", [("environment.wind.mean_mps", [0.0, NAN, 0.0])],
     "environment.wind.mean_mps[1]", ("finite",)),
    ("inf-in-gust-peak", [(f"{GUSTS}[1].peak_mps", [INF, 0.0, 0.0])],
     f"{GUSTS}[1].peak_mps[0]", ("finite",)),
    ("nan-drag", [("vehicle.drag.quad_coefficients", [0.01, 0.01, NAN])],
     "vehicle.drag.quad_coefficients[2]", ("finite",)),
    ("inf-sensor-noise", [("sensors.attitude_noise_rad", -INF)], "sensors.attitude_noise_rad",
     ("finite",)),
    ("nan-rate", [("controller.rate_hz", NAN)], "controller.rate_hz", ("finite",)),
    ("inf-model-mass", [("controller.model.quad_mass_kg", INF)],
     "controller.model.quad_mass_kg", ("finite",)),
    # negative, zero, out of range
    ("negative-noise", [("sensors.position_noise_m", -0.001)], "sensors.position_noise_m",
     (">= 0 m", "0 .. 10 m")),
    ("negative-delay", [("sensors.delay_s", -0.005)], "sensors.delay_s", (">= 0 s",)),
    ("long-delay", [("sensors.delay_s", 2.0)], "sensors.delay_s", ("<= 1 s",)),
    ("negative-load-area", [("vehicle.drag.load_area_m2", -0.01)], "vehicle.drag.load_area_m2",
     (">= 0 m^2",)),
    ("negative-quad-drag", [("vehicle.drag.quad_coefficients", [0.01, -0.01, 0.02])],
     "vehicle.drag.quad_coefficients[1]", (">= 0 N/(m/s)^2",)),
    ("huge-drag-coefficient", [("vehicle.drag.load_drag_coefficient", 50.0)],
     "vehicle.drag.load_drag_coefficient", ("<= 5",)),
    ("zero-time-constant", [("vehicle.rotors.time_constant_s", 0.0)],
     "vehicle.rotors.time_constant_s", ("> 0",)),
    ("zero-max-speed", [("vehicle.rotors.max_speed_radps", 0)],
     "vehicle.rotors.max_speed_radps", ("> 0",)),
    ("negative-min-speed", [("vehicle.rotors.min_speed_radps", -10.0)],
     "vehicle.rotors.min_speed_radps", (">= 0 rad/s",)),
    ("fast-rotor", [("vehicle.rotors.max_speed_radps", 2e4)], "vehicle.rotors.max_speed_radps",
     ("<= 1e4 rad/s",)),
    ("negative-arm", [("vehicle.rotors.arm_length_m", -0.2)], "vehicle.rotors.arm_length_m",
     ("> 0",)),
    ("zero-torque-coefficient", [("vehicle.rotors.torque_coefficient", 0.0)],
     "vehicle.rotors.torque_coefficient", ("> 0",)),
    ("zero-air-density", [("environment.air_density_kgpm3", 0.0)],
     "environment.air_density_kgpm3", ("> 0",)),
    ("zero-rate", [("controller.rate_hz", 0)], "controller.rate_hz", ("> 0",)),
    ("negative-model-load", [("controller.model.load_mass_kg", -0.2)],
     "controller.model.load_mass_kg", ("> 0",)),
    ("zero-model-cable", [("controller.model.cable_length_m", 0.0)],
     "controller.model.cable_length_m", ("> 0",)),
    ("zero-sigma", [(TURB, {"sigma_mps": 0.0, "length_scale_m": 100.0})], f"{TURB}.sigma_mps",
     ("> 0",)),
    ("huge-sigma", [(TURB, {"sigma_mps": 50.0, "length_scale_m": 100.0})], f"{TURB}.sigma_mps",
     ("<= 30 m/s",)),
    ("short-length-scale", [(TURB, {"sigma_mps": 1.0, "length_scale_m": 0.5})],
     f"{TURB}.length_scale_m", (">= 1 m",)),
    ("hurricane-mean", [("environment.wind.mean_mps", [90.0, 50.0, 0.0])],
     "environment.wind.mean_mps", ("length must be <= 100 m/s",)),
    # wrong types
    ("layout-number", [("vehicle.rotors.layout", 4)], "vehicle.rotors.layout",
     ("must be a string",)),
    ("layout-choice", [("vehicle.rotors.layout", "h")], "vehicle.rotors.layout",
     ("not allowed", "x, plus")),
    ("cable-model-choice", [("cable.model", "elastic")], "cable.model",
     ("not allowed", "hybrid, taut")),
    ("cable-string", [("cable", "taut")], "cable", ("mapping",)),
    ("rotors-list", [("vehicle.rotors", [1, 2])], "vehicle.rotors", ("mapping",)),
    ("environment-string", [("environment", "windy")], "environment", ("mapping",)),
    ("sensors-number", [("sensors", 0.01)], "sensors", ("mapping",)),
    ("rate-quoted", [("controller.rate_hz", "500")], "controller.rate_hz",
     ("must be a number", "string")),
    ("delay-bool", [("sensors.delay_s", True)], "sensors.delay_s", ("must be a number",
                                                                    "boolean")),
    ("drag-vector-short", [("vehicle.drag.quad_coefficients", [0.01, 0.01])],
     "vehicle.drag.quad_coefficients", ("3 numbers",)),
    ("intensity-choice", [(f"{TURB}.intensity", "strong")], f"{TURB}.intensity",
     ("not allowed", "light, moderate, severe")),
    ("turbulence-model-choice", [(f"{TURB}.model", "von-karman")], f"{TURB}.model",
     ("not allowed", "dryden")),
    # unknown keys, with the nearest
    ("unknown-rotor-key", [("vehicle.rotors.arm_length", 0.2)], "vehicle.rotors.arm_length",
     ("unknown key", "did you mean 'arm_length_m'")),
    ("unknown-sensor-key", [("sensors.position_noise", 0.01)], "sensors.position_noise",
     ("unknown key", "did you mean 'position_noise_m'")),
    ("unknown-turbulence-key", [(f"{TURB}.sigma", 1.0)], f"{TURB}.sigma",
     ("unknown key", "did you mean 'sigma_mps'")),
    ("unknown-environment-key", [("environment.density", 1.2)], "environment.density",
     ("unknown key",)),
    ("unknown-cable-key", [("cable.length_m", 1.0)], "cable.length_m", ("unknown key",)),
    ("unknown-model-key", [("controller.model.inertia_kgm2", [0.1, 0.1, 0.2])],
     "controller.model.inertia_kgm2", ("unknown key",)),
    ("unknown-gust-key", [(f"{GUSTS}[0].peak", [1.0, 0.0, 0.0])], f"{GUSTS}[0].peak",
     ("unknown key", "did you mean 'peak_mps'")),
    # bad gusts
    ("gusts-mapping", [(GUSTS, {"start_s": 1.0, "duration_s": 1.0, "peak_mps": [1, 0, 0]})],
     GUSTS, ("list of mappings", "start_s, duration_s, peak_mps")),
    ("gust-not-mapping", [(GUSTS, [5.0])], f"{GUSTS}[0]", ("mapping",)),
    ("gust-missing-duration", [(f"{GUSTS}[1].duration_s", DELETE)], f"{GUSTS}[1].duration_s",
     ("missing",)),
    ("gust-missing-peak", [(f"{GUSTS}[0].peak_mps", DELETE)], f"{GUSTS}[0].peak_mps",
     ("missing",)),
    ("gust-zero-duration", [(f"{GUSTS}[1].duration_s", 0.0)], f"{GUSTS}[1].duration_s",
     ("> 0",)),
    ("gust-negative-start", [(f"{GUSTS}[0].start_s", -1.0)], f"{GUSTS}[0].start_s",
     (">= 0 s",)),
    ("gust-string-start", [(f"{GUSTS}[1].start_s", "soon")], f"{GUSTS}[1].start_s",
     ("must be a number",)),
    ("too-many-gusts", [(GUSTS, [{"start_s": 1.0, "duration_s": 1.0,
                                  "peak_mps": [1.0, 0.0, 0.0]}] * 1001)],
     GUSTS, ("1001 entries", "at most 1000")),
    # cross-key checks
    ("min-speed-at-max", [("vehicle.rotors.min_speed_radps", 1500.0)],
     "vehicle.rotors.min_speed_radps", ("below vehicle.rotors.max_speed_radps",)),
    ("min-speed-above-max", [("vehicle.rotors.min_speed_radps", 1600.0)],
     "vehicle.rotors.min_speed_radps", ("below",)),
    ("lag-shorter-than-step", [("vehicle.rotors.time_constant_s", 0.0005)],
     "vehicle.rotors.time_constant_s", ("shorter than one step", "sim.dt_s")),
    ("rate-not-dividing", [("controller.rate_hz", 300.0)], "controller.rate_hz",
     ("whole number", "3.33333", "sim.dt_s")),
    ("rate-above-step-rate", [("controller.rate_hz", 2000.0)], "controller.rate_hz",
     ("at most the step rate", "1000 Hz")),
    ("rate-not-dividing-slightly", [("controller.rate_hz", 499.0)], "controller.rate_hz",
     ("whole number",)),
    ("delay-half-step", [("sensors.delay_s", 0.0015)], "sensors.delay_s",
     ("whole number", "1.5")),
    ("delay-too-many-steps", [("sim.dt_s", 1e-6), ("sim.duration_s", 1.0),
                              ("controller.rate_hz", 500.0), ("sensors.delay_s", 0.2),
                              ("vehicle.rotors.time_constant_s", 0.02)],
     "sensors.delay_s", ("2e5 steps", "at most 1e5")),
    ("turbulence-empty", [(TURB, {"model": "dryden"})], TURB,
     ("needs intensity", "sigma_mps", "length_scale_m")),
    ("turbulence-both", [(f"{TURB}.sigma_mps", 1.0)], f"{TURB}.sigma_mps",
     ("not with intensity",)),
    ("turbulence-length-with-intensity", [(f"{TURB}.length_scale_m", 100.0)],
     f"{TURB}.length_scale_m", ("not with intensity",)),
    ("turbulence-sigma-only", [(TURB, {"sigma_mps": 1.0})], f"{TURB}.length_scale_m",
     ("missing",)),
    ("turbulence-length-only", [(TURB, {"length_scale_m": 100.0})], f"{TURB}.sigma_mps",
     ("missing",)),
    ("load-drag-without-area", [("vehicle.drag.load_area_m2", DELETE)],
     "vehicle.drag.load_area_m2", ("missing", "load_drag_coefficient and load_area_m2")),
    ("load-area-without-drag", [("vehicle.drag.load_drag_coefficient", DELETE)],
     "vehicle.drag.load_drag_coefficient", ("missing",)),
    # the ground: the conftest path starts at z 0.5 (quadrotor 1.15), safety 6, final 2.5
    ("ground-at-the-load", [("environment.ground_altitude_m", 0.5)],
     "initial_state.load_position_m", ("at or below the ground", "crash")),
    ("ground-above-the-load", [("environment.ground_altitude_m", 1.0)],
     "initial_state.load_position_m", ("z = 0.5 m",)),
    ("ground-above-the-quadrotor", [("initial_state.cable_direction", [0.0, 0.0, 1.0]),
                                    ("sim.allow_load_above", True),
                                    ("environment.ground_altitude_m", -0.1)],
     "initial_state.cable_direction", ("quadrotor", "z = -0.15 m")),
    ("ground-above-the-final-point", [("reference.final_m", [9.0, 8.0, 0.3]),
                                      ("environment.ground_altitude_m", 0.4)],
     "reference.final_m", ("reference",)),
    ("ground-above-a-safety-altitude", [("reference.safety_altitudes_m", [0.3]),
                                        ("environment.ground_altitude_m", 0.4)],
     "reference.safety_altitudes_m[0]", ("z = 0.3 m",)),
    ("ground-above-a-waypoint", [("reference", {"kind": "waypoints", "waypoints_m": [
        [1.0, 2.0, 3.0], [4.0, 4.0, 0.2]]}), ("environment.ground_altitude_m", 0.3)],
     "reference.waypoints_m[1]", ("z = 0.2 m",)),
    ("ground-above-the-hover-point", [("reference", {"kind": "hover", "position_m": [
        1.0, 2.0, 0.2]}), ("environment.ground_altitude_m", 0.3)],
     "reference.position_m", ("z = 0.2 m",)),
]

ROTOR_KEYS = list(ROTORS)
BAD += [(f"missing-rotor-{name}", [(f"vehicle.rotors.{name}", DELETE)],
         f"vehicle.rotors.{name}", ("missing",)) for name in ROTOR_KEYS]
BAD += [(f"null-rotor-{ROTOR_KEYS[0]}", [(f"vehicle.rotors.{ROTOR_KEYS[0]}", None)],
         f"vehicle.rotors.{ROTOR_KEYS[0]}", ("empty",))]


def test_the_full_mission_is_valid(full_dict) -> None:
    """Every case below breaks the full mission: unbroken, it loads (else they prove nothing),
    and so do the ground cases' geometry without the ground."""
    _load(full_dict())
    for _id, edits, _key, _words in BAD:
        if _id.startswith("ground-"):
            data = full_dict()
            for key, value in edits:
                _set(data, key, value)
            del data["environment"]["ground_altitude_m"]
            _load(data)


@pytest.mark.parametrize(("edits", "key", "words"), [c[1:] for c in BAD],
                         ids=[c[0] for c in BAD])
def test_bad_new_key_is_refused(full_dict, write_mission, call_slung, edits, key,
                                words) -> None:
    data = full_dict()
    for k, value in edits:
        _set(data, k, value)
    text = yaml.safe_dump(data, sort_keys=False)
    with pytest.raises(MissionError) as info:
        load_mission_text(text, "m.yaml")
    err = info.value
    assert err.key == key, str(err)
    assert str(err).startswith(f"m.yaml: {key}: ")
    assert "\n" not in str(err)
    for word in words:
        assert word in str(err), str(err)
    # the same file through the real CLI entry point: exit 2, one line, file and key
    path = write_mission(text, "bad.yaml")
    code, _out, stderr = call_slung("check", path)
    assert code == 2, stderr
    lines = stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in stderr, stderr
    assert lines[0].startswith("slung: error: ") and str(path) in lines[0] and key in lines[0]


@pytest.mark.parametrize(("case", "command"), [
    ("rate-not-dividing", "sim"), ("missing-rotor-time_constant_s", "sim"),
    ("gust-missing-duration", "check"), ("nan-in-mean-wind", "check"),
    ("unknown-sensor-key", "sim"), ("turbulence-both", "check"),
])
def test_real_commands_exit_2_on_a_bad_new_key(full_dict, write_mission, run_slung,
                                               tmp_path: Path, case: str, command: str) -> None:
    """`slung sim` and `slung check` as a user runs them (a subprocess): exit 2, one line naming
    the file and the key, no log written."""
    _id, edits, key, words = next(c for c in BAD if c[0] == case)
    data = full_dict()
    for k, value in edits:
        _set(data, k, value)
    path = write_mission(yaml.safe_dump(data, sort_keys=False), f"{case}.yaml")
    out = tmp_path / "out.mcap"
    args = (command, path, *(("-o", out) if command == "sim" else ()))
    code, stdout, stderr = run_slung(*args, timeout=60.0)
    assert code == 2, (stdout, stderr)
    lines = stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in stderr, stderr
    assert str(path) in lines[0] and key in lines[0]
    for word in words:
        assert word in lines[0]
    assert not out.exists()


# ---------------------------------------------------------------------------------------------
# warnings


def _rotor_warnings(mission_dict, max_speed_radps: float) -> tuple[str, ...]:
    data = mission_dict()
    data["vehicle"]["rotors"] = {**ROTORS, "max_speed_radps": max_speed_radps}
    return tuple(w for w in _load(data).warnings if w.startswith("vehicle.rotors"))


def test_thrust_to_weight_warnings(mission_dict) -> None:
    weight_n = (1.0 + 0.146) * 9.81  # the conftest mission
    # 4 k w^2 / W with k = 1e-5: 1500 rad/s -> 8.0; 600 -> 1.28 (fine, just above 1.2)
    assert _rotor_warnings(mission_dict, 1500.0) == ()
    assert 4e-5 * 600.0**2 / weight_n > 1.2
    assert _rotor_warnings(mission_dict, 600.0) == ()
    # 570 rad/s: 12.996 N for 11.242 N of weight, 1.156: hovers, with little margin
    ratio = 4e-5 * 570.0**2 / weight_n
    assert 1.0 < ratio < 1.2
    (warning,) = _rotor_warnings(mission_dict, 570.0)
    assert f"{ratio:.3g}" == "1.16" and "= 1.16 " in warning and "little" in warning
    # 500 rad/s: 10 N for 11.242 N: cannot hover
    (warning,) = _rotor_warnings(mission_dict, 500.0)
    assert "= 0.89 " in warning and "cannot lift" in warning


def test_the_below_ground_warning_only_without_a_ground() -> None:
    m = load_mission_file(scenario_path(3))  # its load starts at z = -2
    assert any("below the ground (z = 0)" in w for w in m.warnings)
    with_ground = m.with_values({"environment.ground_altitude_m": -10.0})
    assert with_ground.warnings == ()
    # a ground above the load's start is an error, not a warning
    with pytest.raises(MissionError) as info:
        m.with_values({"environment.ground_altitude_m": -2.0})
    assert info.value.key == "initial_state.load_position_m"


def test_the_schema_reference_shows_every_new_key(call_slung) -> None:
    from slungcli.mission.schema import SCHEMA

    code, out, err = call_slung("mission", "--schema")
    assert code == 0, err
    for key in ("vehicle.rotors.layout", "vehicle.rotors.time_constant_s",
                "vehicle.drag.quad_coefficients", "vehicle.drag.load_area_m2", "cable.model",
                "environment.air_density_kgpm3", "environment.ground_altitude_m",
                "environment.wind.mean_mps", "environment.wind.gusts",
                "environment.wind.gusts[i].start_s", "environment.wind.gusts[i].duration_s",
                "environment.wind.gusts[i].peak_mps", "environment.wind.turbulence.intensity",
                "environment.wind.turbulence.sigma_mps",
                "environment.wind.turbulence.length_scale_m", "sensors.position_noise_m",
                "sensors.delay_s", "controller.rate_hz", "controller.model.quad_mass_kg",
                "controller.model.cable_length_m"):
        assert f"| `{key}` |" in out, key
    assert "every random source" in out  # sim.seed is now used
    rows = [line for line in out.splitlines() if line.startswith("| `")]
    assert all(row.count("|") == 6 for row in rows)  # no '|' inside a cell
    # every number of every section has a stated physical range (unit vectors and fractions:
    # their rule is the range)
    for section, keys in SCHEMA.items():
        for name, key in keys.items():
            numeric = key.kind in ("number", "numbers", "points", "int", "vec3", "quat")
            if numeric and key.rule not in ("unit", "fraction"):
                assert key.range is not None, f"{section}.{name}"


def test_seed_is_documented_as_used() -> None:
    from slungcli.mission.schema import SCHEMA

    assert "reserved" not in SCHEMA["sim"]["seed"].doc
    assert math.isfinite(float(SCHEMA["sim"]["seed"].range.hi))
