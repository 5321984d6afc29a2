"""`slung plan` and `slung mission` through the real command.

Subprocess runs (`run_slung`) cost ~0.4 s each, so each one checks several things; the many
small refusals go through the same entry point in-process (`call_slung`).
"""

from __future__ import annotations

import csv
import json
import math
import re
from pathlib import Path

import numpy as np
import pytest
from conftest import other_stderr_lines

import slungcli
from slungcli.cli import outputs as cli_outputs  # where write_atomic looks up os.replace

S2 = math.sqrt(15.0**2 + 10.0**2)  # scenario 3's horizontal distance
S1 = math.hypot(7.0, -14.0 / 3.0)  # its safety point, 7/15 of the way
DURATION_3 = S2 / 0.1  # 180.2776 s
JSON_KEYS = {"plane_points", "spline", "duration_s", "length_m", "peak_altitude_m",
             "max_speed_mps", "max_accel_mps2", "max_thrust_n", "max_quasistatic_swing_deg"}
COLUMNS = ["t_s", "x_m", "y_m", "z_m", "vx_mps", "vy_mps", "vz_mps", "ax_mps2", "ay_mps2",
           "az_mps2"]
HEAVY = ("scipy", "matplotlib", "numba")
PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"

_IMPORT_PROBE = """
import atexit, sys
def _report():
    heavy = sorted(m for m in sys.modules if m.split('.')[0] in {heavy!r})
    sys.stderr.write('HEAVY=' + ','.join(heavy) + '\\n')
atexit.register(_report)
sys.argv = ['slung'] + {args!r}
from slungcli.cli import main
main()
"""


def _quadratic() -> tuple[float, float]:
    """b, c of z = b s + c s^2 through (0, 0), (S1, 12), (S2, 3), by a 2x2 solve."""
    b, c = np.linalg.solve([[S1, S1**2], [S2, S2**2]], [12.0, 3.0])
    return float(b), float(c)


def _files(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.iterdir())


# ---------------------------------------------------------------------------------------------
# --version, --help, plan --help, mission --schema: they work, and import no heavy module


@pytest.mark.parametrize(("args", "words"), [
    (["--version"], [f"slung {slungcli.__version__}"]),
    (["--help"], ["plan", "mission", "Usage"]),
    (["plan", "--help"], ["--json", "--output", "--rate", "--plot", "--scenario"]),
    (["mission", "--schema"], ["quad_mass_kg", "cable_length_m", "safety_fractions",
                               "not-a-knot", "max_accel_mps2", "duration_s"]),
], ids=["version", "help", "plan-help", "schema"])
def test_help_and_reference_work_without_heavy_imports(run_python, tmp_path, args, words):
    code, out, err = run_python(_IMPORT_PROBE.format(heavy=HEAVY, args=args), cwd=tmp_path)
    assert code == 0, err
    for word in words:
        assert word in out
    heavy_line = [line for line in err.splitlines() if line.startswith("HEAVY=")]
    assert heavy_line == ["HEAVY="], err  # none of scipy, matplotlib, numba was imported


def test_version_through_the_module_entry_point(run_slung):
    code, out, err = run_slung("--version")
    from slungcli.sim.kernel import kernel_description

    assert (code, out.strip(), err) == (
        0, f"slung {slungcli.__version__} (kernel: {kernel_description()})", "")


# ---------------------------------------------------------------------------------------------
# slung plan --scenario 3: table, JSON, trajectory files; from another folder (package data)


def test_plan_scenario3_table_from_another_folder(run_slung, tmp_path):
    code, out, err = run_slung("plan", "--scenario", "3", cwd=tmp_path)
    assert code == 0, err
    b, c = _quadratic()
    for text in ("scenario-3", "(0.000, 0.000)", f"({S1:.3f}, 12.000)", f"({S2:.3f}, 3.000)",
                 "8.413", "18.028", "not-a-knot", f"b={b:.6g}", f"c={c:.6g}", "180.28",
                 "constant-speed", "max thrust", "max quasi-static swing", "peak altitude"):
        assert text in out, text
    assert "Traceback" not in err
    assert _files(tmp_path) == []  # plan without -o writes nothing


def test_plan_scenario3_json_and_csv(run_slung, tmp_path):
    out_csv = tmp_path / "out.csv"
    code, out, err = run_slung("plan", "--scenario", "3", "--json", "-o", out_csv,
                               "--rate", "10", cwd=tmp_path)
    assert code == 0, err
    doc = json.loads(out)  # the whole of stdout is one JSON document
    assert other_stderr_lines(err) == []
    assert JSON_KEYS.issubset(doc)
    assert np.array(doc["plane_points"]) == pytest.approx(
        np.array([[0.0, 0.0], [S1, 12.0], [S2, 3.0]]), abs=1e-9)
    b, c = _quadratic()
    assert doc["spline"]["kind"] == "not-a-knot"
    segments = doc["spline"]["segments"]
    assert [set(seg) for seg in segments] == [{"s_start", "s_end", "a", "b", "c", "d"}] * 2
    assert [segments[0][k] for k in "abcd"] == pytest.approx([0.0, b, c, 0.0], abs=1e-10)
    assert (segments[0]["s_start"], segments[0]["s_end"]) == pytest.approx((0.0, S1))
    assert (segments[1]["s_start"], segments[1]["s_end"]) == pytest.approx((S1, S2))
    # z = a + b u + c u^2 + d u^3 of the last segment at its end is the final altitude
    last = segments[-1]
    u = last["s_end"] - last["s_start"]
    assert last["a"] + last["b"] * u + last["c"] * u**2 + last["d"] * u**3 == pytest.approx(3.0)
    assert doc["duration_s"] == pytest.approx(DURATION_3, rel=1e-12)
    assert doc["peak_altitude_m"] == pytest.approx(-b * b / (4 * c), abs=1e-6)
    assert doc["max_speed_mps"] == pytest.approx(0.1 * math.sqrt(1 + b * b), rel=1e-9)
    assert doc["max_accel_mps2"] == pytest.approx(2 * abs(c) * 0.01, rel=1e-9)
    assert doc["max_thrust_n"] == pytest.approx(1.146 * 9.81, rel=1e-9)
    assert doc["max_quasistatic_swing_deg"] == pytest.approx(0.0, abs=1e-9)
    assert 29.0 < doc["length_m"] < 29.7  # longer than the chord sqrt(18.03^2 + 3^2) twice over
    # the CSV: header, one row per 1/rate s and the end point
    with out_csv.open() as handle:
        rows = list(csv.reader(handle))
    assert rows[0] == COLUMNS
    data = np.array(rows[1:], dtype=float)
    assert len(data) == math.floor(DURATION_3 * 10) + 2
    assert data[:-1, 0] == pytest.approx(np.arange(len(data) - 1) / 10.0)
    assert data[-1, 0] == pytest.approx(DURATION_3)
    assert data[0, 1:4].tolist() == [0.0, 0.0, 0.0]
    assert data[-1, 1:4].tolist() == [15.0, -10.0, 3.0]
    assert np.hypot(data[:-1, 4], data[:-1, 5]) == pytest.approx(0.1)  # horizontal speed k
    assert _files(tmp_path) == ["out.csv"]  # no temporary file left behind


def test_plan_json_trajectory_file(run_slung, tmp_path):
    out_json = tmp_path / "traj.json"
    code, out, err = run_slung("plan", "--scenario", "3", "-o", out_json, "--rate", "20",
                               cwd=tmp_path)
    assert code == 0, err
    doc = json.loads(out_json.read_text())
    n = math.floor(DURATION_3 * 20) + 2
    for name in COLUMNS:
        assert len(doc[name]) == n, name
    assert doc["t_s"][1] == pytest.approx(0.05)
    assert [doc["x_m"][-1], doc["y_m"][-1], doc["z_m"][-1]] == [15.0, -10.0, 3.0]
    assert "180.28" in out  # the table still goes to stdout
    assert _files(tmp_path) == ["traj.json"]


def test_plan_own_mission_with_plot(run_slung, missions_dir, tmp_path):
    png, out_csv = tmp_path / "x.png", tmp_path / "own.csv"
    code, out, err = run_slung("plan", missions_dir / "own_smooth.yaml", "--plot", png,
                               "-o", out_csv, "--rate", "5", cwd=tmp_path)
    assert code == 0, err
    assert png.read_bytes()[:8] == PNG_SIGNATURE
    assert png.stat().st_size > 10_000
    assert "own-smooth" in out and "smooth" in out and "natural-cubic" in out
    data = np.loadtxt(out_csv, delimiter=",", skiprows=1)
    assert data.shape[1] == len(COLUMNS)
    assert data[0, 1:4].tolist() == [-4.0, 3.0, 1.0] and data[-1, 1:4].tolist() == [20, -4, 2]
    # rest to rest, within the mission's limits (1.5 m/s, 0.4 m/s^2)
    assert np.abs(data[[0, -1], 4:]).max() < 1e-12
    assert np.linalg.norm(data[:, 4:7], axis=1).max() <= 1.5 * (1 + 1e-6)
    assert np.linalg.norm(data[:, 7:10], axis=1).max() <= 0.4 * (1 + 1e-6)
    assert _files(tmp_path) == ["own.csv", "x.png"]


@pytest.mark.parametrize(("scenario", "kind", "words"), [
    ("1", "hover", ["hover point", "(0, 0, 2)", "20.00 s"]),
    ("2", "waypoints", ["waypoints", "(20, 10, 5)", "(-1, 1, 10)", "0.1 m"]),
])
def test_plan_hover_and_waypoints_scenarios(run_slung, call_slung, tmp_path, scenario, kind,
                                            words):
    code, out, err = run_slung("plan", "--scenario", scenario, "--json", cwd=tmp_path)
    assert code == 0, err
    doc = json.loads(out)
    assert doc["kind"] == kind
    assert doc["max_thrust_n"] == pytest.approx(1.146 * 9.81)
    assert doc["max_quasistatic_swing_deg"] == 0.0
    code, out, err = call_slung("plan", "--scenario", scenario)
    assert code == 0, err
    for word in words:
        assert word in out, word


def test_plan_hover_trajectory_file(call_slung, tmp_path):
    out_csv = tmp_path / "hover.csv"
    code, _out, err = call_slung("plan", "--scenario", "1", "-o", out_csv, "--rate", "10")
    assert code == 0, err
    data = np.loadtxt(out_csv, delimiter=",", skiprows=1)
    assert len(data) == 20 * 10 + 1  # the sim's 20 s at 10 Hz, both ends
    assert np.all(data[:, 1:4] == [0.0, 0.0, 2.0]) and np.all(data[:, 4:] == 0.0)


def test_plan_vertical_mission(call_slung, missions_dir):
    code, out, err = call_slung("plan", missions_dir / "vertical.yaml", "--json")
    assert code == 0, err
    doc = json.loads(out)
    assert doc["peak_altitude_m"] >= 10.0 - 1e-9
    assert doc["safety_points_m"] == [[2.0, -3.0, 10.0]]


def test_mission_command_validates(call_slung, missions_dir):
    code, out, err = call_slung("mission", missions_dir / "own_smooth.yaml")
    assert code == 0 and "ok" in out, err
    code, out, err = call_slung("mission", "--scenario", "3", "--resolved")
    assert code == 0, err
    resolved = json.loads(out)
    assert resolved["reference"]["final_m"] == [15.0, -10.0, 3.0]
    assert resolved["sim"]["duration_s"] == pytest.approx(DURATION_3 + 60.0)
    code, _out, err = call_slung("mission", missions_dir / "bad_gain_sign.yaml")
    assert code == 2 and "controller.k_swing" in err and len(err.splitlines()) == 1


# ---------------------------------------------------------------------------------------------
# refusals: exit 2, one line, no traceback, no file left behind


def _refused(code: int, out: str, err: str, *words: str) -> None:
    assert code == 2, (code, out, err)
    assert "Traceback" not in err
    assert len(err.splitlines()) == 1, err
    for word in words:
        assert word in err, (word, err)


def test_scenario_refusals_through_a_real_subprocess(run_slung, missions_dir, tmp_path):
    _refused(*run_slung("plan", "--scenario", "9", cwd=tmp_path), "scenario", "9")
    _refused(*run_slung("plan", missions_dir / "vertical.yaml", "--scenario", "3",
                        cwd=tmp_path), "not both")
    _refused(*run_slung("plan", "--scenario", "3", "-o", tmp_path / "out.txt", cwd=tmp_path),
             "out.txt", ".csv or .json")
    assert _files(tmp_path) == []


def test_plan_refusals(call_slung, missions_dir, tmp_path):
    _refused(*call_slung("plan"), "--scenario")
    _refused(*call_slung("plan", "--scenario", "0"), "scenario")
    _refused(*call_slung("plan", "--scenario", "3", "--rate", "0"), "--rate")
    _refused(*call_slung("plan", "--scenario", "3", "--rate", "-5"), "--rate")
    _refused(*call_slung("plan", "--scenario", "3", "--plot", tmp_path / "x.jpg"), "x.jpg")
    _refused(*call_slung("plan", "--scenario", "3", "-o", tmp_path / "out.txt"), "out.txt")
    # a bad mission with -o and --plot writes nothing
    _refused(*call_slung("plan", missions_dir / "bad_gain_sign.yaml", "-o", tmp_path / "a.csv",
                         "--plot", tmp_path / "a.png"), "bad_gain_sign.yaml")
    # an output folder that does not exist
    missing = tmp_path / "no" / "such" / "out.csv"
    _refused(*call_slung("plan", "--scenario", "3", "-o", missing), str(missing.parent))
    assert _files(tmp_path) == []


def test_write_atomic_leaves_nothing_when_the_write_fails(tmp_path, monkeypatch):

    target = tmp_path / "out.csv"
    target.write_text("old content\n")

    def broken_replace(src, dst):
        raise KeyboardInterrupt  # e.g. Ctrl-C just before the rename

    monkeypatch.setattr(cli_outputs.os, "replace", broken_replace)  # write_atomic's
    with pytest.raises(KeyboardInterrupt):
        cli_outputs.write_atomic(target, b"new content\n")
    assert _files(tmp_path) == ["out.csv"]  # no .part file left
    assert target.read_text() == "old content\n"  # the old file is untouched
    monkeypatch.undo()
    cli_outputs.write_atomic(target, b"new content\n")
    assert target.read_text() == "new content\n"


# ---------------------------------------------------------------------------------------------
# no traceback and no file left behind on refused output options


def test_infinite_rate_is_refused(call_slung, tmp_path):
    _refused(*call_slung("plan", "--scenario", "3", "-o", tmp_path / "out.csv", "--rate",
                         "inf"), "--rate")


def test_failed_plot_leaves_no_trajectory_file(call_slung, tmp_path):
    _refused(*call_slung("plan", "--scenario", "1", "-o", tmp_path / "out.csv", "--plot",
                         tmp_path / "missing" / "x.png"), "missing")
    assert _files(tmp_path) == []


# ---------------------------------------------------------------------------------------------
# waypoints and hover: the file, the figure; the table's coefficients


def _scenario_yaml(n: int) -> dict:
    import yaml

    from slungcli.mission import scenario_path

    return yaml.safe_load(scenario_path(n).read_text())


def test_plan_waypoints_file_is_plain_csv_of_the_waypoints(call_slung, tmp_path):
    out_csv, out_json = tmp_path / "wp.csv", tmp_path / "wp.json"
    code, _, err = call_slung("plan", "--scenario", "2", "-o", out_csv)
    assert code == 0, err
    text = out_csv.read_text()
    assert not any(line.startswith("#") for line in text.splitlines())
    rows = list(csv.reader(text.splitlines()))
    waypoints = _scenario_yaml(2)["reference"]["waypoints_m"]
    assert rows[0] == ["waypoint", "x_m", "y_m", "z_m"]
    assert [int(r[0]) for r in rows[1:]] == list(range(1, len(waypoints) + 1))
    assert [[float(x) for x in r[1:]] for r in rows[1:]] == waypoints
    code, _, err = call_slung("plan", "--scenario", "2", "-o", out_json)
    assert code == 0, err
    doc = json.loads(out_json.read_text())
    assert doc["kind"] == "waypoints" and doc["waypoints_m"] == waypoints
    assert "t_s" not in doc  # no time base to sample
    # --rate cannot apply: refused, not ignored
    _refused(*call_slung("plan", "--scenario", "2", "-o", tmp_path / "r.csv", "--rate", "10"),
             "--rate", "waypoints")
    assert _files(tmp_path) == ["wp.csv", "wp.json"]


def test_plan_table_prints_solver_noise_as_zero(call_slung, missions_dir):
    """A natural cubic through equally spaced knots has c = M_0 / 2 = 0 in its first segment;
    the solve leaves ~1e-17 there. No printed coefficient is a nonzero below 1e-12 of the
    largest one."""
    from pathlib import Path as _Path

    example = _Path(__file__).resolve().parents[1] / "examples" / "my-mission.yaml"
    for path in (example, missions_dir / "own_smooth.yaml"):
        code, out, err = call_slung("plan", path)
        assert code == 0, err
        values = [float(v) for v in re.findall(r"\b[abcd]=(\S+)", out)]
        assert values, out
        largest = max(abs(v) for v in values)
        assert all(v == 0.0 or abs(v) >= 1e-12 * largest for v in values), values
        assert re.search(r"segment 1: .*\bc=0\s", out), out  # natural: M_0 = 0


def _figure_of(monkeypatch, mission_args):
    """The matplotlib figure `plan --plot` draws (its PNG checked too)."""
    from slungcli.analysis.figures.style import _style
    from slungcli.mission import load_mission_file, scenario_path
    from slungcli.planning import report as plan_report
    from slungcli.planning.summary import plan_mission

    m = load_mission_file(scenario_path(mission_args))
    data = plan_report.plan_figure_png(m, plan_mission(m))
    assert data[:8] == PNG_SIGNATURE
    with _style():
        return plan_report.plan_figure(m, plan_mission(m))


@pytest.mark.parametrize("scenario", [1, 2, 3])
def test_plan_figure_panels_have_data_and_legends(monkeypatch, scenario):
    fig = _figure_of(monkeypatch, scenario)
    # a hover straight above the start spans under 1 m horizontally: a side view, not 3D
    ax3d = next(ax for ax in fig.axes if ax.name == "3d" or ax.get_ylabel() == "z [m]")
    labels = [t.get_text() for t in ax3d.get_legend().get_texts()]
    if scenario == 1:
        assert "hover point" in labels and "waypoints" not in labels
    if scenario == 2:
        assert "waypoints" in labels
    panels = [ax for ax in fig.axes if ax is not ax3d and ax.get_ylabel() != "swing [deg]"]
    assert len(panels) >= 2
    for ax in panels:
        lo, hi = ax.get_xlim()
        assert hi - lo > 1.0, (ax.get_ylabel(), lo, hi)  # not an empty -0.04..0.04 axis
        assert ax.lines or ax.patches, ax.get_ylabel()
        assert ax.get_legend() is not None, ax.get_ylabel()
    if scenario != 2:
        accel = next(ax for ax in panels if ax.get_ylabel().startswith("acceleration"))
        names = [t.get_text() for t in accel.get_legend().get_texts()]
        # the swing has its own panel (no twin axis); a hover's, zero throughout, is said
        assert names in (["|a|"], ["|a|", "quasi-static swing:\n0 deg throughout"])
        swing = [ax for ax in fig.axes if ax.get_ylabel() == "swing [deg]"]
        assert len(swing) == (len(names) == 1)
        duration = _scenario_yaml(scenario)["sim"].get("duration_s")
        if scenario == 1:
            assert accel.get_xlim()[1] == pytest.approx(duration)


@pytest.mark.parametrize("scenario", [2, 3])
def test_plan_figure_to_scale_start_and_final_apart_no_twin(monkeypatch, scenario):
    """Issue 17 C: the 3D axes to scale (box aspect = the data's extents), the start and the
    final point drawn as different markers, no twin axis (each panel its own quantity)."""
    fig = _figure_of(monkeypatch, scenario)
    ax3d = next(ax for ax in fig.axes if ax.name == "3d")
    spans = np.array([np.ptp(ax3d.get_xlim()), np.ptp(ax3d.get_ylim()), np.ptp(ax3d.get_zlim())])
    aspect = np.asarray(ax3d.get_box_aspect(), dtype=float)
    assert np.allclose(aspect / aspect.max(), spans / spans.max(), rtol=1e-6)
    labels = [t.get_text() for t in ax3d.get_legend().get_texts()]
    assert "start / final" not in labels
    if scenario == 3:
        assert "start" in labels and "final" in labels
    # no twinx: no two axes share one position
    boxes = [tuple(np.round(ax.get_position().bounds, 6)) for ax in fig.axes]
    assert len(boxes) == len(set(boxes))
    for swing in (ax for ax in fig.axes if ax.get_ylabel() == "swing [deg]"):
        assert np.ptp(swing.lines[0].get_ydata()) > 0.0  # a swing panel drawn is not flat


def test_plan_figure_of_a_vertical_path_is_a_side_view():
    from slungcli.analysis.figures.style import _style
    from slungcli.mission import load_mission_file
    from slungcli.planning import report as plan_report
    from slungcli.planning.summary import plan_mission

    m = load_mission_file(Path(slungcli.__file__).parent / "missions" / "slack-snap.yaml")
    with _style():
        fig = plan_report.plan_figure(m, plan_mission(m))
    assert not any(ax.name == "3d" for ax in fig.axes)
    side = next(ax for ax in fig.axes if ax.get_ylabel() == "z [m]")
    assert side.get_aspect() == 1.0


def test_plan_plot_writes_each_format(call_slung, tmp_path):
    out = tmp_path / "plan.png"
    code, _, err = call_slung("plan", "--scenario", "1", "--plot", out, "--format", "pdf,svg")
    assert code == 0, err
    assert out.read_bytes()[:8] == PNG_SIGNATURE
    assert (tmp_path / "plan.pdf").read_bytes()[:5] == b"%PDF-"
    assert b"<svg" in (tmp_path / "plan.svg").read_bytes()[:400]
    code, _, err = call_slung("plan", "--scenario", "1", "--plot", out, "--format", "jpg")
    assert code == 2 and "--format" in err and "Traceback" not in err
