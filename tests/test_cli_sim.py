"""`slung sim`: exit codes, determinism, atomic output, default name, overrides, summary, --quiet.

Most runs call the real entry point in this process (`call_slung`, fast); a few go through a
subprocess (`run_slung`) to check the exit codes the shell sees and a real Ctrl-C. Runs are kept
short with --duration where the full flight is not the point.
"""

from __future__ import annotations

import re
import signal
from pathlib import Path

import pytest
from conftest import other_stderr_lines, signal_long_sim

from slungcli.log import atomic as log_atomic  # slung sim's log: atomic_output renames
from slungcli.log.reader import read_run
from slungcli.log.reader_summary import read_metadata
from slungcli.log.writer import LogWriter
from slungcli.mission import scenario_path

SUMMARY = re.compile(
    r"^(?P<name>\S+): simulated (?P<sim>[\d.]+) s in (?P<wall>[\d.]+) s wall "
    r"\((?P<rtf>\d+)x real time, (?P<integrator>\w+), dt (?P<dt>[\d.e-]+) s\), "
    r"wrote (?P<path>.+) \((?P<size>[\d.]+) (?P<unit>kB|MB)\), (?P<warnings>\d+) warnings?$")


def metadata(path: Path) -> dict[str, str]:
    with path.open("rb") as handle:
        return read_metadata(handle)


def leftovers(folder: Path) -> list[str]:
    """Temporary files of an atomic write (".NAME.XXXX.part")."""
    return sorted(p.name for p in folder.iterdir() if p.name.endswith(".part"))


def diverging_mission(write_mission) -> Path:
    """Scenario 1 with the paper's alpha = 3 (ERRATA: it diverges)."""
    text = scenario_path(1).read_text()
    text = text.replace("alpha: 1000.0", "alpha: 3.0").replace("k_rate: 6.6", "k_rate: 0.5")
    assert "alpha: 3.0" in text and "k_rate: 0.5" in text
    return write_mission(text, "alpha3.yaml")


def one_line_error(err: str) -> str:
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith("slung: error: "), err
    assert "Traceback" not in err
    return lines[0]


# ---------------------------------------------------------------------------------------------
# Exit codes


def test_exit_codes_seen_by_the_shell(run_slung, tmp_path: Path, write_mission) -> None:
    """0 ok, 1 diverged, 2 bad input: through a real process."""
    code, _, err = run_slung("sim", "--scenario", "3", "--duration", "0.2", "-o",
                             tmp_path / "ok.mcap")
    assert code == 0, err
    code, _, err = run_slung("sim", diverging_mission(write_mission), "-o", tmp_path / "d.mcap")
    assert code == 1, err
    assert "Traceback" not in err
    code, _, err = run_slung("sim", "--scenario", "3", "--dt", "-1", "-o", tmp_path / "b.mcap")
    assert code == 2
    one_line_error(err)


def test_ok_run_writes_the_default_name_in_the_cwd(call_slung, tmp_path: Path,
                                                   monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.chdir(tmp_path)
    code, out, err = call_slung("sim", "--scenario", "3", "--duration", "0.5")
    assert code == 0, err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["scenario-3.mcap"]  # nothing else
    meta = metadata(tmp_path / "scenario-3.mcap")
    assert meta["status"] == "ok" and meta["mission_name"] == "scenario-3"
    assert out == ""  # the summary goes to stderr


def test_summary_line(call_slung, tmp_path: Path) -> None:
    """One line on stderr: simulated time, wall time, real-time factor, file size, warnings."""
    out_file = tmp_path / "run.mcap"
    code, _, err = call_slung("sim", "--scenario", "3", "--duration", "1", "-o", out_file)
    assert code == 0, err
    lines = other_stderr_lines(err)
    assert len(lines) == 1, err  # no progress bar (not a terminal), no warnings
    match = SUMMARY.match(lines[0])
    assert match, lines[0]
    assert match["name"] == "scenario-3" and match["integrator"] == "rk4"
    assert float(match["sim"]) == 1.0 and float(match["dt"]) == 0.001
    # the warnings counted: scenario 3's own (its load starts below z = 0) and that 1 s ends
    # before its 180 s path does (issue 17 A.1)
    assert match["path"] == str(out_file) and match["warnings"] == "2"
    wall = float(match["wall"])
    assert 0.0 < wall < 60.0
    # the factor is 1 s / true wall time, printed to 0 decimals; the wall time to 2
    low, high = 1.0 / (wall + 0.005), 1.0 / max(wall - 0.005, 1e-9)
    assert low - 0.5 <= int(match["rtf"]) <= high + 0.5
    size = out_file.stat().st_size
    scale = 1e3 if match["unit"] == "kB" else 1e6
    digits = 1 if match["unit"] == "kB" else 2
    assert float(match["size"]) == round(size / scale, digits)


def test_warnings_are_printed_and_counted(call_slung, tmp_path: Path) -> None:
    code, _, err = call_slung("sim", "--scenario", "1", "--duration", "0.5", "-o",
                              tmp_path / "s1.mcap")
    assert code == 0, err
    warnings = [line for line in err.splitlines() if line.startswith("warning: ")]
    assert any("projected out" in w for w in warnings)
    assert any("slack" in w for w in warnings)
    match = SUMMARY.match(err.strip().splitlines()[-1])
    assert match and int(match["warnings"]) == len(warnings)


def test_quiet_keeps_warnings_and_drops_the_summary(call_slung, tmp_path: Path) -> None:
    code, out, err = call_slung("sim", "--scenario", "1", "--duration", "0.5", "--quiet", "-o",
                                tmp_path / "q.mcap")
    assert code == 0, err
    assert out == ""
    lines = err.strip().splitlines()
    assert lines and all(line.startswith("warning: ") for line in lines), err
    assert any("projected out" in line for line in lines)
    assert (tmp_path / "q.mcap").exists()


def test_duration_and_dt_override_the_mission(call_slung, tmp_path: Path) -> None:
    out_file = tmp_path / "short.mcap"
    code, _, err = call_slung("sim", "--scenario", "3", "--duration", "0.5", "--dt", "0.002",
                              "-o", out_file)
    assert code == 0, err
    meta = metadata(out_file)
    assert float(meta["dt_s"]) == 0.002 and float(meta["duration_s"]) == 0.5
    assert float(meta["simulated_s"]) == pytest.approx(0.5)
    with out_file.open("rb") as handle:
        record = read_run(handle, ["/sample"])
    assert record.n_samples == 51  # 100 Hz for 0.5 s, both ends
    assert record.time_s[-1] == pytest.approx(0.5)
    assert "dt 0.002 s" in err and "simulated 0.50 s" in err


def test_diverged_run_exits_1_and_keeps_a_log_marked_diverged(call_slung, tmp_path: Path,
                                                              write_mission) -> None:
    out_file = tmp_path / "diverged.mcap"
    code, _, err = call_slung("sim", diverging_mission(write_mission), "-o", out_file)
    assert code == 1
    assert "Traceback" not in err
    lines = err.strip().splitlines()
    final = [line for line in lines if line.startswith("slung: ")]
    assert len(final) == 1 and final[0] == lines[-1]
    assert "diverged at t = " in final[0] and str(out_file) in final[0]
    # `slung sim` checks hover stability first and warns
    assert any(line.startswith("warning: the closed loop is unstable at hover") for line in lines)
    assert out_file.exists() and leftovers(tmp_path) == []
    meta = metadata(out_file)
    assert meta["status"] == "diverged"
    simulated = float(meta["simulated_s"])
    assert 0.0 < simulated < 20.0
    with out_file.open("rb") as handle:
        record = read_run(handle, ["/sample"])
    assert record.time_s[-1] <= simulated + 1e-9
    assert record.n_samples == int(simulated / 0.01 + 1e-9) + 1


def _not_mcap(tmp_path: Path) -> Path:
    path = tmp_path / "notes.mcap"
    path.write_text("this is not an MCAP file\n")
    return path


@pytest.mark.parametrize("case", ["bad mission file", "unknown integrator", "negative dt",
                                  "not an mcap output", "log re-run of a non-MCAP file",
                                  "dt not dividing the log rate", "no such scenario",
                                  "missing mission file", "mission and scenario"])
def test_bad_input_exits_2_with_one_line_and_writes_nothing(call_slung, tmp_path: Path,
                                                            missions_dir: Path,
                                                            case: str) -> None:
    out_file = tmp_path / "out.mcap"
    args = {
        "bad mission file": [missions_dir / "bad_syntax.yaml", "-o", out_file],
        "unknown integrator": ["--scenario", "3", "--integrator", "euler", "-o", out_file],
        "negative dt": ["--scenario", "3", "--dt", "-1", "-o", out_file],
        "not an mcap output": ["--scenario", "3", "--duration", "0.1", "-o", tmp_path / "x.txt"],
        "log re-run of a non-MCAP file": [_not_mcap(tmp_path), "-o", out_file],
        "dt not dividing the log rate": ["--scenario", "3", "--dt", "0.003", "-o", out_file],
        "no such scenario": ["--scenario", "9", "-o", out_file],
        "missing mission file": [tmp_path / "absent.yaml", "-o", out_file],
        "mission and scenario": [missions_dir / "bad_syntax.yaml", "--scenario", "3", "-o",
                                 out_file],
    }[case]
    before = sorted(p.name for p in tmp_path.iterdir())
    code, out, err = call_slung("sim", *args)
    assert code == 2, err
    line = one_line_error(err)
    flag = {"unknown integrator": "--integrator", "negative dt": "--dt",
            "not an mcap output": "x.txt", "bad mission file": "bad_syntax.yaml",
            "log re-run of a non-MCAP file": "notes.mcap"}.get(case)
    if flag:
        assert flag in line
    assert out == ""
    assert sorted(p.name for p in tmp_path.iterdir()) == before  # no log, no .part, no x.txt


def test_rerun_refuses_to_overwrite_its_own_log(call_slung, tmp_path: Path) -> None:
    log = tmp_path / "run.mcap"
    assert call_slung("sim", "--scenario", "3", "--duration", "0.2", "-o", log)[0] == 0
    original = log.read_bytes()
    code, _, err = call_slung("sim", log, "-o", log)
    assert code == 2
    one_line_error(err)
    assert log.read_bytes() == original


# ---------------------------------------------------------------------------------------------
# Determinism


def test_same_mission_gives_byte_identical_logs(call_slung, tmp_path: Path) -> None:
    a, b, c = tmp_path / "a.mcap", tmp_path / "b.mcap", tmp_path / "c.mcap"
    for path in (a, b):
        assert call_slung("sim", "--scenario", "1", "--duration", "1", "-o", path)[0] == 0
    assert a.read_bytes() == b.read_bytes()
    # the same mission file elsewhere under another name: still the same bytes (no paths inside)
    copy = tmp_path / "sub" / "renamed.yaml"
    copy.parent.mkdir()
    copy.write_text(scenario_path(1).read_text())
    assert call_slung("sim", copy, "--duration", "1", "-o", c)[0] == 0
    assert c.read_bytes() == a.read_bytes()
    # and the comparison can fail: another step size gives another file
    assert call_slung("sim", "--scenario", "1", "--duration", "1", "--dt", "0.002", "-o",
                      b)[0] == 0
    assert b.read_bytes() != a.read_bytes()


def test_rerun_from_a_log_is_byte_identical(call_slung, tmp_path: Path) -> None:
    """`slung sim run.mcap -o again.mcap` re-runs the stored mission, including the stored
    --duration override, and writes the same bytes."""
    run, again = tmp_path / "run.mcap", tmp_path / "again.mcap"
    assert call_slung("sim", "--scenario", "2", "--duration", "3", "-o", run)[0] == 0
    code, _, err = call_slung("sim", run, "-o", again)
    assert code == 0, err
    assert "simulated 3.00 s" in err
    assert again.read_bytes() == run.read_bytes()


# ---------------------------------------------------------------------------------------------
# Atomic output


def test_success_leaves_no_temporary_file(call_slung, tmp_path: Path) -> None:
    assert call_slung("sim", "--scenario", "3", "--duration", "0.2", "-o",
                      tmp_path / "r.mcap")[0] == 0
    assert sorted(p.name for p in tmp_path.iterdir()) == ["r.mcap"]


@pytest.mark.parametrize("where", ["encode", "rename"])
def test_interrupted_write_leaves_no_file_under_the_final_name(
        call_slung, tmp_path: Path, monkeypatch: pytest.MonkeyPatch, where: str) -> None:
    """Ctrl-C while the log is encoded or just before the rename: exit 130, no half file under
    the final name, no temporary left, and an older file under that name is untouched."""
    target = tmp_path / "r.mcap"

    def interrupt(*args, **kwargs):
        raise KeyboardInterrupt

    if where == "encode":  # the log is written as the run goes (B.3): stop it mid-way
        monkeypatch.setattr(LogWriter, "add", interrupt)
    else:
        monkeypatch.setattr(log_atomic.os, "replace", interrupt)
    code, _, err = call_slung("sim", "--scenario", "3", "--duration", "0.2", "-o", target)
    # (typer turns Ctrl-C into a silent exit 130: cli.main's "slung: interrupted" never shows)
    assert code == 130 and "Traceback" not in err
    assert sorted(p.name for p in tmp_path.iterdir()) == []
    target.write_bytes(b"an older log")
    code, _, _ = call_slung("sim", "--scenario", "3", "--duration", "0.2", "-o", target)
    assert code == 130
    assert target.read_bytes() == b"an older log"
    assert leftovers(tmp_path) == []


def test_real_ctrl_c_leaves_no_file(tmp_path: Path) -> None:
    """SIGINT to a real `slung sim` in the middle of a long (DOP853) run."""
    target = tmp_path / "long.mcap"
    code, err = signal_long_sim(target, signal.SIGINT)
    assert code == 130, err
    assert "Traceback" not in err
    assert sorted(p.name for p in tmp_path.iterdir()) == []


def test_an_override_that_breaks_another_key_names_the_key_and_the_flag(call_slung,
                                                                         tmp_path: Path) -> None:
    """--dt 0.005 makes delivery's 250 Hz controller faster than the step rate: the error is
    the mission's key, with the flag that broke it."""
    mission = Path(__file__).resolve().parent.parent / "missions" / "delivery.yaml"
    code, _, err = call_slung("sim", mission, "--dt", "0.005", "-o", tmp_path / "d.mcap")
    assert code == 2
    assert "controller.rate_hz" in err and "(with --dt 0.005)" in err
    assert len(err.strip().splitlines()) == 1
    assert not (tmp_path / "d.mcap").exists()
