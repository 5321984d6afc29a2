"""`slung layout`: the Foxglove / Lichtblick layout against a real log and the apps' own rules.

The logs are written by the real `slung sim` (scenario 1, 2 s, and the real-flight missions)
and read back with the `mcap` package's reader and mcap-protobuf-support, independently of
slung's reader: every message path of the layout must name a numeric field of every message on
its topic, every topic the layout names must be a channel of the log, and every scene topic of
the log must be switched on in the 3D panel.

The structure checks follow Lichtblick's source (lichtblick-suite/lichtblick, commit 66adecb):
`validateLayoutData` (packages/suite-base/src/util/layout.ts) is ported below; the key names
come from `LayoutData` (context/CurrentLayoutContext/actions.ts), `PlotConfig` and `PlotPath`
(panels/Plot/utils/config.ts), `RendererConfig` and `FollowMode` (panels/ThreeDeeRender/
IRenderer.ts), `DEFAULT_CAMERA_STATE` (ThreeDeeRender/camera.ts), `LayerSettingsGrid`
(ThreeDeeRender/renderables/Grids.ts) and the Log panel's `Config` (panels/Log/types.ts; its
panel type is "RosOut", panels/Log/index.tsx). A key outside those lists would be ignored by
the app, i.e. a setting that silently does nothing.
"""

from __future__ import annotations

import json
import math
import os
import re
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest
from mcap.reader import make_reader
from mcap_protobuf.decoder import DecoderFactory

from slungcli.log import layout as viewer_layout

REPO = Path(__file__).resolve().parents[1]

# ---- key names from Lichtblick's type definitions (see the module docstring) ----------------
LAYOUT_KEYS = {"configById", "layout", "globalVariables", "playbackConfig", "userNodes",
               "version"}
TITLE_KEYS = {"lichtblickPanelTitle", "foxglovePanelTitle"}  # Lichtblick's, Foxglove's
PLOT_KEYS = {"paths", "minXValue", "maxXValue", "minYValue", "maxYValue", "showLegend",
             "legendDisplay", "showPlotValuesInLegend", "showXAxisLabels", "showYAxisLabels",
             "isSynced", "xAxisVal", "xAxisPath", "xAxisLabel", "yAxisLabel",
             "followingViewWidth", "sidebarDimension"} | TITLE_KEYS
PLOT_PATH_KEYS = {"value", "enabled", "color", "label", "timestampMethod", "showLine",
                  "lineSize"}
TIMESTAMP_METHODS = {"receiveTime", "headerStamp"}
LEGEND_DISPLAYS = {"floating", "top", "left", "none"}
X_AXIS_VALS = {"timestamp", "index", "custom", "currentCustom"}
THREE_D_KEYS = {"cameraState", "followTf", "followMode", "scene", "transforms", "topics",
                "layers", "publish", "imageMode"} | TITLE_KEYS
FOLLOW_MODES = {"follow-pose", "follow-position", "follow-none"}
CAMERA_KEYS = {"distance", "perspective", "phi", "target", "targetOffset", "targetOrientation",
               "thetaOffset", "fovy", "near", "far", "logDepth"}
SCENE_KEYS = {"enableStats", "backgroundColor", "labelScaleFactor", "ignoreColladaUpAxis",
              "meshUpAxis", "mainLightMode", "directionalLightIntensity",
              "hemisphereLightIntensity", "transforms", "syncCamera", "topicsVisible"}
GRID_KEYS = {"visible", "frameLocked", "label", "instanceId", "layerId", "frameId", "size",
             "divisions", "lineWidth", "color", "position", "rotation", "order"}
LOG_PANEL_KEYS = {"searchTerms", "minLogLevel", "topicToRender", "nameFilter"} | TITLE_KEYS
PANEL_TYPES = {"3D", "Plot", "RosOut"}

# a plain-field message path: topic, then one or more ".field", an array item at most [k] (no
# {filter}, @function)
PLAIN_PATH = re.compile(
    r"^(/[A-Za-z0-9_]+(?:/[A-Za-z0-9_]+)*)((?:\.[A-Za-z_][A-Za-z0-9_]*)+(?:\[[0-3]\])?)$")


def _env(**extra: str) -> dict[str, str]:
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join(p for p in (str(REPO), env.get("PYTHONPATH")) if p)
    env.update(extra)
    return env


def slung(*args: Any, cwd: Path | None = None, **env: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "slungcli", *map(str, args)],
                          capture_output=True, cwd=cwd, env=_env(**env), timeout=120,
                          check=False)


class LogData:
    """What the `mcap` package's reader says a log holds: channels, schemas, messages."""

    def __init__(self, path: Path) -> None:
        self.path = path
        self.schema_of: dict[str, str] = {}
        self.messages: dict[str, list[Any]] = {}
        with path.open("rb") as handle:
            reader = make_reader(handle)
            summary = reader.get_summary()
            assert summary is not None
            for channel in summary.channels.values():
                self.schema_of[channel.topic] = summary.schemas[channel.schema_id].name
                self.messages[channel.topic] = []
            decoded = make_reader(handle, decoder_factories=[DecoderFactory()])
            handle.seek(0)
            for _, channel, _, message in decoded.iter_decoded_messages():
                self.messages[channel.topic].append(message)


MISSIONS = REPO / "slungcli" / "missions"
KINDS = {"scenario1": ("--scenario", 1), "delivery": (MISSIONS / "delivery.yaml",),
         "winch-delivery": (MISSIONS / "winch-delivery.yaml",)}


@pytest.fixture(scope="module", params=sorted(KINDS))
def log(request, tmp_path_factory: pytest.TempPathFactory) -> LogData:
    """A log of each kind: the paper's model, every real-flight feature, the winch."""
    path = tmp_path_factory.mktemp("layout") / f"{request.param}.mcap"
    proc = slung("sim", *KINDS[request.param], "--duration", 1, "-q", "-o", path)
    assert proc.returncode == 0, proc.stderr
    return LogData(path)


@pytest.fixture(scope="module")
def layouts(log: LogData) -> dict[str, dict]:
    """The default layout and the one fitted to the log, both from the real command."""
    default = slung("layout", "-o", "-")
    fitted = slung("layout", log.path, "-o", "-")
    assert default.returncode == 0 and fitted.returncode == 0, (default.stderr, fitted.stderr)
    return {"default": json.loads(default.stdout), "fitted": json.loads(fitted.stdout)}


def panels(layout: dict, panel_type: str) -> list[dict]:
    return [config for pid, config in layout["configById"].items()
            if pid.split("!")[0] == panel_type]


def plot_paths(layout: dict) -> list[dict]:
    return [path for config in panels(layout, "Plot") for path in config["paths"]]


def is_reference_line(value: str) -> bool:
    """Lichtblick's isReferenceLinePlotPathType: a path that parses as a number."""
    try:
        float(value)
    except ValueError:
        return False
    return True


def message_paths(layout: dict) -> list[str]:
    return [p["value"] for p in plot_paths(layout) if not is_reference_line(p["value"])]


def resolve(message: Any, fields: list[str]) -> Any:
    """The value a path's fields name in a decoded protobuf message (a field must be one the
    message's type declares, an array item one it has)."""
    for name in fields:
        index = None
        if name.endswith("]"):
            name, index = name[:-3], int(name[-2])
        assert name in message.DESCRIPTOR.fields_by_name, name
        message = getattr(message, name)
        if index is not None:
            assert len(message) > index, (name, index)
            message = message[index]
    return message


# ---------------------------------------------------------------------------------------------
# Against a real log


@pytest.mark.parametrize("which", ["default", "fitted"])
def test_every_message_path_names_a_numeric_field_of_every_message(
        log: LogData, layouts: dict[str, dict], which: str) -> None:
    paths = message_paths(layouts[which])
    assert len(paths) >= 12
    for path in paths:
        match = PLAIN_PATH.match(path)
        assert match, f"{path}: not a plain-field message path"
        topic, fields = match.group(1), match.group(2)[1:].split(".")
        assert topic == "/sample", path
        assert log.messages[topic], f"{path}: topic {topic} has no messages"
        for message in log.messages[topic]:
            value = resolve(message, fields)
            assert isinstance(value, (int, float)) and not isinstance(value, bool), path
            assert math.isfinite(value), path


@pytest.mark.parametrize("which", ["default", "fitted"])
def test_every_topic_the_layout_names_is_a_channel_of_the_log(
        log: LogData, layouts: dict[str, dict], which: str) -> None:
    layout = layouts[which]
    named = {PLAIN_PATH.match(p).group(1) for p in message_paths(layout)}
    (three_d,) = panels(layout, "3D")
    named |= set(three_d["topics"])
    named |= {config["topicToRender"] for config in panels(layout, "RosOut")}
    missing = named - set(log.schema_of)
    assert not missing, f"topics named in the layout but not in the log: {sorted(missing)}"


@pytest.mark.parametrize("which", ["default", "fitted"])
def test_3d_panel_follows_the_quadrotor_with_every_scene_topic_on(
        log: LogData, layouts: dict[str, dict], which: str) -> None:
    (three_d,) = panels(layouts[which], "3D")
    assert three_d["followMode"] == "follow-pose"
    assert three_d["followTf"] == "quad"
    children = {tf.child_frame_id for msg in log.messages["/tf"] for tf in msg.transforms}
    parents = {tf.parent_frame_id for msg in log.messages["/tf"] for tf in msg.transforms}
    assert three_d["followTf"] in children  # a frame the log moves, not a name made up here
    # every scene and transform topic of the log (/scene, /scene/static, /tf) on: the apps
    # subscribe a 3D topic only when it is visible
    wanted = {t for t, schema in log.schema_of.items()
              if schema in ("foxglove.SceneUpdate", "foxglove.FrameTransforms")}
    assert {"/scene", "/tf", "/scene/static"} <= wanted
    shown = {t for t, s in three_d["topics"].items() if s.get("visible") is True}
    assert wanted <= shown, f"scene topics of the log not shown: {sorted(wanted - shown)}"
    (grid,) = three_d["layers"].values()
    assert grid["layerId"] == "foxglove.Grid" and grid["frameId"] in parents


@pytest.mark.parametrize("which", ["default", "fitted"])
def test_log_panel_reads_the_events_topic(log: LogData, layouts: dict[str, dict],
                                          which: str) -> None:
    (log_panel,) = panels(layouts[which], "RosOut")
    assert log_panel["topicToRender"] == "/events"
    assert log.schema_of["/events"] == "foxglove.Log"
    assert log_panel["minLogLevel"] == 1  # DEBUG and up: every event


def test_plots_cover_swing_tension_tracking_thrust_and_body_rates(
        layouts: dict[str, dict]) -> None:
    paths = set(message_paths(layouts["default"]))
    assert {"/sample.cable.swing_angle_deg", "/sample.cable.tension_n",
            "/sample.control.thrust_n", "/sample.load.position_error.x",
            "/sample.load.position_error.y", "/sample.load.position_error.z",
            "/sample.quad.body_rate.x", "/sample.quad.body_rate.y",
            "/sample.quad.body_rate.z"} <= paths
    # the tension plot marks 0 N, below which the taut-cable model does not hold
    (tension,) = [c for c in panels(layouts["default"], "Plot")
                  if any(p["value"] == "/sample.cable.tension_n" for p in c["paths"])]
    assert [float(p["value"]) for p in tension["paths"] if is_reference_line(p["value"])] == [0]


def test_fitted_layout_has_the_lines_of_the_fields_the_log_has(
        log: LogData, layouts: dict[str, dict]) -> None:
    """A feature's plot lines (rotor speeds, wind, winch) appear when, and only when, the log
    has the feature's fields; the default layout has the lines every run has."""
    fitted = set(message_paths(layouts["fitted"]))
    default = set(message_paths(layouts["default"]))
    sample = log.messages["/sample"][0]
    for spec in viewer_layout.PLOTS:
        for series in spec.series:
            part = series.column.split(".")[0]
            has = part in {f.name for f, _ in sample.ListFields()} and (
                series.column.split(".")[1].split("[")[0]
                in getattr(sample, part).DESCRIPTOR.fields_by_name)
            assert (series.path in fitted) == has, series.path
    assert default <= fitted
    assert not any(p.startswith(("/sample.motors", "/sample.wind", "/sample.winch"))
                   for p in default)


def test_lines_follow_the_features_given() -> None:
    plain = set(message_paths(viewer_layout.build_layout(())))
    winch = set(message_paths(viewer_layout.build_layout(("hybrid_cable", "winch"))))
    assert winch - plain == {"/sample.winch.length_m", "/sample.winch.rate_mps",
                             "/sample.winch.command_mps"}
    motors = set(message_paths(viewer_layout.build_layout(("motors",))))
    assert {f"/sample.motors.speed_radps[{k}]" for k in range(4)} | {
        "/sample.motors.thrust_n"} == motors - plain


# ---------------------------------------------------------------------------------------------
# Structure: what Lichtblick accepts and reads


def validate_layout_data(data: Any) -> None:
    """A port of Lichtblick's validateLayoutData: the check "Import from file" runs."""
    assert isinstance(data, dict), "expected an object"
    for field in ("configById", "globalVariables"):
        assert isinstance(data.get(field), dict), f'missing or invalid "{field}"'
    playback = data.get("playbackConfig")
    assert isinstance(playback, dict), 'missing or invalid "playbackConfig"'
    assert isinstance(playback.get("speed"), (int, float)) and not isinstance(
        playback["speed"], bool), 'missing or invalid "playbackConfig"'
    if "userNodes" in data:
        assert isinstance(data["userNodes"], dict), 'invalid "userNodes"'
    if data.get("layout") is not None:
        assert isinstance(data["layout"], (str, dict)), 'invalid "layout"'
    if data.get("version") is not None:
        assert isinstance(data["version"], (int, float)), 'invalid "version"'


def mosaic_leaves(node: Any) -> list[str]:
    if isinstance(node, str):
        return [node]
    assert set(node) <= {"first", "second", "direction", "splitPercentage"}, node
    assert node["direction"] in ("row", "column"), node
    assert 0 < node["splitPercentage"] < 100, node
    return mosaic_leaves(node["first"]) + mosaic_leaves(node["second"])


@pytest.mark.parametrize("which", ["default", "fitted"])
def test_structure_is_what_lichtblick_expects(layouts: dict[str, dict], which: str) -> None:
    layout = layouts[which]
    validate_layout_data(layout)
    assert set(layout) <= LAYOUT_KEYS
    assert layout["userNodes"] == {} and layout["globalVariables"] == {}
    leaves = mosaic_leaves(layout["layout"])
    assert len(leaves) == len(set(leaves)), "a panel twice in the mosaic"
    assert set(leaves) == set(layout["configById"]), "mosaic and configById differ"
    for panel_id, config in layout["configById"].items():
        panel_type, _, name = panel_id.partition("!")
        assert panel_type in PANEL_TYPES and name, panel_id
        assert isinstance(config, dict)
    (three_d,) = panels(layout, "3D")
    assert set(three_d) <= THREE_D_KEYS
    assert set(three_d["cameraState"]) <= CAMERA_KEYS
    assert set(three_d["scene"]) <= SCENE_KEYS
    assert three_d["followMode"] in FOLLOW_MODES
    for settings in three_d["topics"].values():
        assert set(settings) <= {"visible", "frameLocked"}
    for layer_id, grid in three_d["layers"].items():
        assert set(grid) <= GRID_KEYS and grid["instanceId"] == layer_id
    plots = panels(layout, "Plot")
    assert len(plots) >= 5  # swing, tension, tracking, thrust, rates; and the features' plots
    for config in plots:
        assert set(config) <= PLOT_KEYS
        assert config["xAxisVal"] in X_AXIS_VALS
        assert config["legendDisplay"] in LEGEND_DISPLAYS
        for path in config["paths"]:
            assert set(path) <= PLOT_PATH_KEYS
            assert {"value", "enabled", "timestampMethod"} <= set(path)
            assert path["timestampMethod"] in TIMESTAMP_METHODS
            assert path["enabled"] is True and path["label"]
    (log_panel,) = panels(layout, "RosOut")
    assert set(log_panel) <= LOG_PANEL_KEYS


def test_receive_time_is_the_simulated_time(log: LogData) -> None:
    """The plots use receiveTime (log_time): slung logs each sample at its own timestamp, and
    its messages have no ROS header for headerStamp to read."""
    with log.path.open("rb") as handle:
        reader = make_reader(handle, decoder_factories=[DecoderFactory()])
        for _, _, message, sample in reader.iter_decoded_messages(topics=["/sample"]):
            assert message.log_time == sample.timestamp.ToNanoseconds()
            assert "header" not in sample.DESCRIPTOR.fields_by_name


def test_json_is_strict_and_matches_the_function(layouts: dict[str, dict]) -> None:
    text = slung("layout", "-o", "-").stdout.decode()

    def no_constants(name: str) -> None:
        raise AssertionError(f"{name} in the layout (JavaScript's JSON.parse rejects it)")

    assert json.loads(text, parse_constant=no_constants) == viewer_layout.build_layout()
    assert text.endswith("}\n")


def test_deterministic_across_runs_and_hash_seeds(tmp_path: Path) -> None:
    outputs = []
    for seed in ("1", "2", "3"):
        out = tmp_path / f"layout{seed}.json"
        proc = slung("layout", "-o", out, PYTHONHASHSEED=seed)
        assert proc.returncode == 0, proc.stderr
        outputs.append(out.read_bytes())
    assert outputs[0] == outputs[1] == outputs[2]
    assert viewer_layout.layout_json(viewer_layout.build_layout()).encode() == outputs[0]
    # with several scene topics (as logs with /scene/static have), set order must not leak in
    code = ("from slungcli.log.layout import build_layout, layout_json; print(layout_json("
            "build_layout(topics=['/tf', '/scene/static', '/scene', '/scene/b', '/scene/a', "
            "'/events', '/sample'])), end='')")
    texts = {subprocess.run([sys.executable, "-c", code], capture_output=True, check=True,
                            env=_env(PYTHONHASHSEED=seed)).stdout for seed in ("1", "2", "3")}
    assert len(texts) == 1


def test_static_scene_topic_is_shown_when_the_log_has_it() -> None:
    topics = ["/scene", "/scene/static", "/tf", "/sample", "/events"]
    (three_d,) = panels(viewer_layout.build_layout(topics=topics), "3D")
    assert three_d["topics"] == {"/scene": {"visible": True}, "/scene/static": {"visible": True},
                                 "/tf": {"visible": True}}
    (three_d,) = panels(viewer_layout.build_layout(topics=["/scene", "/tf"]), "3D")
    assert "/scene/static" not in three_d["topics"]


# ---------------------------------------------------------------------------------------------
# The command


def one_line_error(proc: subprocess.CompletedProcess) -> str:
    err = proc.stderr.decode()
    assert proc.returncode == 2, err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("slung: error: "), err
    assert "Traceback" not in err
    return lines[0]


def test_default_file_name_and_stdout_agree(tmp_path: Path) -> None:
    proc = slung("layout", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    written = tmp_path / "slung-layout.json"
    assert written.read_bytes() == slung("layout", "-o", "-").stdout
    assert "wrote slung-layout.json" in proc.stderr.decode()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["slung-layout.json"]  # no .part left


def test_overwrites_an_existing_layout(tmp_path: Path) -> None:
    out = tmp_path / "mine.JSON"  # the suffix in any case
    out.write_text("old")
    assert slung("layout", "-o", out).returncode == 0
    validate_layout_data(json.loads(out.read_text()))


@pytest.mark.parametrize("name", ["layout.txt", "layout", "layout.json.bak", "run.mcap"])
def test_refuses_a_name_that_is_not_json(tmp_path: Path, name: str) -> None:
    line = one_line_error(slung("layout", "-o", tmp_path / name))
    assert name in line and ".json" in line
    assert list(tmp_path.iterdir()) == []


def test_bad_outputs_and_logs(tmp_path: Path, log: LogData) -> None:
    assert "does not exist" in one_line_error(slung("layout", "-o", tmp_path / "no" / "a.json"))
    (tmp_path / "dir.json").mkdir()
    assert "folder" in one_line_error(slung("layout", "-o", tmp_path / "dir.json"))
    assert "no such file" in one_line_error(slung("layout", tmp_path / "none.mcap"))
    text = tmp_path / "text.mcap"
    text.write_text("not a log\n")
    assert "not an MCAP file" in one_line_error(slung("layout", text))
    # a damaged chunk (the summary intact): the one that holds the first /sample message
    data = bytearray(log.path.read_bytes())
    with log.path.open("rb") as handle:
        summary = make_reader(handle).get_summary()
    cable = next(cid for cid, ch in summary.channels.items() if ch.topic == "/sample")
    chunk = min((c for c in summary.chunk_indexes if cable in c.message_index_offsets),
                key=lambda c: c.message_start_time)
    middle = chunk.chunk_start_offset + chunk.chunk_length // 2
    data[middle:middle + 64] = bytes(b ^ 0xFF for b in data[middle:middle + 64])
    damaged = tmp_path / "damaged.mcap"
    damaged.write_bytes(bytes(data))
    assert "corrupt" in one_line_error(slung("layout", damaged, "-o", tmp_path / "x.json"))
    assert not (tmp_path / "x.json").exists()
