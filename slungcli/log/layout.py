"""A ready layout for viewing slung's logs in Foxglove and Lichtblick (`slung layout`).

A layout file is the JSON document both apps import with Layouts -> Import from file (Lichtblick's
`LayoutData`: `configById`, `layout`, `globalVariables`, `userNodes`, `playbackConfig`). Panel ids
are "<panel type>!<name>"; the apps take the panel type from the part before "!", and the rest
only has to be unique, so the ids here are fixed names: the same slung writes the same bytes.

Panels: a 3D view that follows the quadrotor (`followTf` "quad", follow-pose) with the scene
topics switched on (the apps subscribe a 3D topic only when it is visible), a ground grid fixed
to `world` so that the motion shows while the camera follows; plots of the swing angle, the cable
tension (with a 0 N line: below it the taut-cable model does not hold), the load's position error
(x, y, z), the thrust and the body rates (and, in the layout of a log that has them, the rotor
speeds on /motors and the wind at the quadrotor on /wind); and the Log panel on `/events`.

Message paths are plain fields of `/sample` (`/sample.cable.swing_angle_deg`,
`/sample.load.position_error.x`): Lichtblick does not read every path function that newer
Foxglove versions accept. Each is a column of the field table (`fields.py`), so a path names a
field the log has; tests/test_layout.py resolves every path in real logs.
"""

from __future__ import annotations

import json
from collections.abc import Collection, Iterable, Mapping
from dataclasses import dataclass
from typing import Any, BinaryIO

LAYOUT_FILE_NAME = "slung-layout.json"
FOLLOW_FRAME = "quad"  # the child frame of the quadrotor's transform on /tf
WORLD_FRAME = "world"
TF_TOPIC = "/tf"
SCENE_TOPIC = "/scene"  # the cable at the display rate; static geometry on /scene/static
SAMPLE_TOPIC = "/sample"
EVENTS_TOPIC = "/events"

# The key each app reads a user-set panel title from (Lichtblick renamed Foxglove's); a panel
# config carries both, each app ignores the other's.
TITLE_KEYS = ("lichtblickPanelTitle", "foxglovePanelTitle")
THREE_D_ID = "3D!slung"
LOG_ID = "RosOut!events"  # "RosOut" is the Log panel's type name in both apps (kept for history)
# Camera about the followed quadrotor: the paper's cable is 0.65 m, so 4 m shows the vehicle,
# the cable and the load with room for the swing.
CAMERA_DISTANCE_M = 4.0
GRID_SIZE_M = 20.0
GRID_DIVISIONS = 20  # 1 m squares


@dataclass(frozen=True)
class Series:
    """One line of a plot: a message path (a column of the field table under /sample) and its
    legend label."""

    path: str
    label: str

    @property
    def topic(self) -> str:
        return self.path.split(".", 1)[0]

    @property
    def column(self) -> str:
        """The export column the path names ("load.position_error.x")."""
        return self.path.split(".", 1)[1]


@dataclass(frozen=True)
class PlotSpec:
    panel_id: str
    title: str
    y_label: str
    series: tuple[Series, ...]
    reference_lines: tuple[tuple[float, str], ...] = ()  # (value, label): horizontal lines
    min_y: float | None = None


def _xyz(name: str, what: str) -> tuple[Series, ...]:
    return tuple(Series(f"{SAMPLE_TOPIC}.{name}.{axis}", f"{what} {axis}") for axis in "xyz")


def _one(name: str, label: str) -> Series:
    return Series(f"{SAMPLE_TOPIC}.{name}", label)


PLOTS: tuple[PlotSpec, ...] = (
    PlotSpec("Plot!swing", "Swing angle", "deg", (
        _one("cable.swing_angle_deg", "swing angle"),
        _one("cable.swing_angle_max_deg", "max between samples"),
    ), min_y=0.0),
    PlotSpec("Plot!tension", "Cable tension", "N", (
        _one("cable.tension_n", "tension"),
        _one("cable.tension_min_n", "min between samples"),
        _one("cable.tension_max_n", "max between samples"),
    ), reference_lines=((0.0, "slack below 0 N"),)),
    PlotSpec("Plot!tracking", "Load position error", "m", _xyz("load.position_error", "error")),
    PlotSpec("Plot!thrust", "Thrust", "N", (
        _one("control.thrust_n", "commanded"),
        _one("control.thrust_min_n", "min between samples"),
        _one("control.thrust_max_n", "max between samples"),
        _one("motors.thrust_n", "rotors (applied)"),
    )),
    PlotSpec("Plot!rates", "Body rates", "rad/s", _xyz("quad.body_rate", "rate")),
    # real flight: only in the layout of a log that has these fields
    PlotSpec("Plot!motors", "Rotor speeds", "rad/s", tuple(
        _one(f"motors.speed_radps[{k}]", f"rotor {k + 1}") for k in range(4))),
    PlotSpec("Plot!wind", "Wind at the quadrotor", "m/s", _xyz("wind.at_quad", "wind")),
    PlotSpec("Plot!winch", "Winch", "m, m/s", (
        _one("winch.length_m", "cable length"), _one("winch.rate_mps", "rate (out > 0)"),
        _one("winch.command_mps", "rate command"))),
)


def writer_topics() -> tuple[str, ...]:
    """The topics `slung sim` writes (read from the writer, so the layout follows it)."""
    from slungcli.log.schemas import TOPICS

    return tuple(TOPICS)


def columns_of(features: Iterable[str]) -> frozenset[str]:
    """The /sample columns a log with these real-flight features has."""
    from slungcli.log.fields import columns_of as table_columns

    return frozenset(table_columns(tuple(features)))


def _titled(config: dict[str, Any], title: str) -> dict[str, Any]:
    return {**config, **{key: title for key in TITLE_KEYS}}


def _keep(series: Series, topics: Collection[str], columns: Collection[str]) -> bool:
    return series.topic in topics and series.column in columns


def _plot_config(spec: PlotSpec, series: list[Series]) -> dict[str, Any]:
    paths = [{"value": s.path, "enabled": True, "timestampMethod": "receiveTime",
              "label": s.label} for s in series]
    # a numeric "path" is a reference line in both apps (Lichtblick: isReferenceLinePlotPathType)
    paths += [{"value": repr(float(value)), "enabled": True, "timestampMethod": "receiveTime",
               "label": label} for value, label in spec.reference_lines]
    config: dict[str, Any] = {
        "paths": paths,
        "showXAxisLabels": True,
        "showYAxisLabels": True,
        "showLegend": True,
        "legendDisplay": "floating",
        "showPlotValuesInLegend": False,
        "isSynced": True,  # the plots zoom and pan together
        "xAxisVal": "timestamp",
        "sidebarDimension": 240,
        "yAxisLabel": spec.y_label,
    }
    if spec.min_y is not None:
        config["minYValue"] = spec.min_y
    return _titled(config, spec.title)


def _three_d_config(topics: Collection[str]) -> dict[str, Any]:
    scene_topics = sorted(t for t in topics if t == SCENE_TOPIC or t.startswith(SCENE_TOPIC + "/"))
    shown = [*scene_topics, *([TF_TOPIC] if TF_TOPIC in topics else [])]
    config = {
        "cameraState": {
            "distance": CAMERA_DISTANCE_M, "perspective": True, "phi": 60.0, "thetaOffset": 45.0,
            "target": [0.0, 0.0, 0.0], "targetOffset": [0.0, 0.0, 0.0],
            "targetOrientation": [0.0, 0.0, 0.0, 1.0], "fovy": 45.0, "near": 0.01,
            "far": 5000.0,
        },
        "followMode": "follow-pose",
        "followTf": FOLLOW_FRAME,
        "scene": {"enableStats": False},
        "transforms": {},
        "topics": {topic: {"visible": True} for topic in shown},
        "layers": {
            "slung-grid": {
                "visible": True, "frameLocked": True, "label": "Grid (1 m)",
                "instanceId": "slung-grid", "layerId": "foxglove.Grid", "frameId": WORLD_FRAME,
                "size": GRID_SIZE_M, "divisions": GRID_DIVISIONS, "lineWidth": 1.0,
                "color": "#248eff", "position": [0.0, 0.0, 0.0], "rotation": [0.0, 0.0, 0.0],
                "order": 1,
            },
        },
        "imageMode": {},
    }
    return _titled(config, "Quadrotor and load")


def _stack(ids: list[str], direction: str) -> Any:
    """A mosaic of `ids` one after another along `direction`, equal in size."""
    if len(ids) == 1:
        return ids[0]
    return {"first": ids[0], "second": _stack(ids[1:], direction), "direction": direction,
            "splitPercentage": round(100.0 / len(ids), 3)}


def build_layout(features: Iterable[str] = (), topics: Iterable[str] | None = None
                 ) -> dict[str, Any]:
    """The layout document (a dict ready for `json.dumps`) for a log with these real-flight
    features (`fields.FEATURES`; a log's own: `log_features`). A plot line whose field the log
    does not have is left out, and a plot left with no line too. topics: the log's topics
    (default: those `slung sim` writes).
    """
    topic_set = set(writer_topics() if topics is None else topics)
    columns = columns_of(features)
    config_by_id: dict[str, Any] = {THREE_D_ID: _three_d_config(topic_set)}
    plot_ids = []
    for spec in PLOTS:
        series = [s for s in spec.series if _keep(s, topic_set, columns)]
        if series:
            config_by_id[spec.panel_id] = _plot_config(spec, series)
            plot_ids.append(spec.panel_id)
    left = THREE_D_ID
    if EVENTS_TOPIC in topic_set:
        config_by_id[LOG_ID] = _titled({"topicToRender": EVENTS_TOPIC, "minLogLevel": 1,
                                        "searchTerms": []}, "Events")
        left = {"first": THREE_D_ID, "second": LOG_ID, "direction": "column",
                "splitPercentage": 70.0}
    mosaic = left if not plot_ids else {
        "first": left, "second": _stack(plot_ids, "column"), "direction": "row",
        "splitPercentage": 55.0}
    return {
        "configById": config_by_id,
        "layout": mosaic,
        "globalVariables": {},
        "userNodes": {},
        "playbackConfig": {"speed": 1.0},
    }


def layout_json(layout: Mapping[str, Any]) -> str:
    """The layout as the file's text: indented, key order as built, no NaN, newline at the end."""
    return json.dumps(layout, indent=2, allow_nan=False) + "\n"


def log_features(stream: BinaryIO) -> tuple[str, ...]:
    """The real-flight features of a slung log, read as `slung analyze` reads it (LogError for
    a file that is not a complete, intact slung log)."""
    from slungcli.log.reader import read_run
    from slungcli.log.record import features_of

    return features_of(read_run(stream, topics=["/sample"]))
