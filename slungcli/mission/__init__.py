"""Mission files: YAML -> frozen dataclasses, with validation that names the file and the key.

Every error is a `MissionError` whose `str()` is one line: ``FILE: key.path: what is wrong (what is
allowed)``. The loader never lets a YAML or Python exception through.

The reference of each key (type, unit, default, allowed range) lives in `SCHEMA` below, and every
check that involves more than one key lives in `OTHER_CHECKS` (and the warnings in `WARNINGS`), so
the checks, the defaults and `slung mission --schema` (docs/missions.md) come from one place.

Hostile files are refused before they can cost anything: only regular files of at most 1 MiB are
read (a FIFO or a device is never opened for reading), YAML aliases may not expand the document
beyond `MAX_YAML_NODES` nodes, and every number has a physical range, so that no mission can ask
for more than `MAX_STEPS` integration steps or `MAX_LOG_SAMPLES` log samples.
"""

from slungcli.mission import overrides, types
from slungcli.mission.checks_rates import steps_per_sample
from slungcli.mission.files import (
    load_mission_file,
    load_mission_text,
    read_mission_file,
    scenario_path,
)
from slungcli.mission.reference_doc import schema_reference
from slungcli.mission.types import (
    Cable,
    Controller,
    ControllerModel,
    Delivery,
    Drag,
    Environment,
    Ground,
    Gust,
    InitialState,
    Mission,
    MissionError,
    Rotors,
    Sensors,
    SimSettings,
    Turbulence,
    Vehicle,
    Winch,
    Wind,
)
from slungcli.mission.validate import mission_from_dict, mission_from_stored
from slungcli.planning.reference import (
    HoverReference,
    PathReference,
    Reference,
    Timing,
    Vec3,
    WaypointsReference,
    first_reference_point,
)

types._with_values.append(overrides.with_values)  # Mission.with_values (see mission.types)

__all__ = [
    "Cable", "Controller", "ControllerModel", "Delivery", "Drag", "Environment", "Ground",
    "Gust", "HoverReference", "InitialState", "Mission", "MissionError", "PathReference",
    "Reference", "Rotors", "Sensors", "SimSettings", "Timing", "Turbulence", "Vec3", "Vehicle",
    "WaypointsReference", "Winch", "Wind",
    "first_reference_point", "load_mission_file", "load_mission_text", "mission_from_dict",
    "mission_from_stored", "read_mission_file", "scenario_path", "schema_reference",
    "steps_per_sample",
]
