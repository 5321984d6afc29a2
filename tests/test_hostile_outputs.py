"""Where the commands write (issue 16 items 1-4, 16-18, 22, 23): an output that is an input is
refused by identity, reports are written after the work and atomically, a device is never
replaced nor its mode copied, outputs are checked before the work, bad output paths and write
errors are one line and exit 2.

Never name /dev/full (or any device) itself as an output here: a regression would rename a
regular file over it. A symlink in tmp_path to the device is what these tests write to.
"""

from __future__ import annotations

import json
import os
import resource
import signal
import stat
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml
from conftest import REPO, _env, other_stderr_lines

from slungcli.cli import common as cli_common

SWEEP = """\
{mission}
method: grid
mode: check
vary:
  controller.alpha: {{range: [15, 25, 3]}}
criteria:
  stability.max_real_part_1ps: {{max: 0}}
"""


def one_line(code: int, err: str, expect: int = 2) -> str:
    lines = other_stderr_lines(err)
    assert code == expect, err
    assert len(lines) == 1, err
    assert lines[0].startswith("slung: error: "), err
    assert "Traceback" not in err
    return lines[0]


@pytest.fixture(scope="module")
def log3(tmp_path_factory) -> Path:
    """A short log of scenario 3 written by `slung sim` (whatever the log encoding is)."""
    folder = tmp_path_factory.mktemp("logs")
    path = folder / "r.mcap"
    proc = subprocess.run([sys.executable, "-m", "slungcli", "sim", "--scenario", "3",
                           "--duration", "0.5", "-q", "-o", str(path)], env=_env(),
                          capture_output=True, text=True, timeout=120, check=False)
    assert proc.returncode == 0, proc.stderr
    return path


@pytest.fixture
def log_copy(log3: Path, tmp_path: Path):
    def make(name: str = "r.mcap") -> Path:
        path = tmp_path / name
        path.write_bytes(log3.read_bytes())
        return path
    return make


def _mission_text() -> str:
    return (REPO / "slungcli" / "missions" / "scenario2.yaml").read_text()


# ---------------------------------------------------------------------------------------------
# 1. An output that is an input is refused, by identity (same inode), for every command


def test_analyze_json_onto_its_log_is_refused(call_slung, log_copy) -> None:
    log = log_copy()
    before = log.read_bytes()
    line = one_line(*(call_slung("analyze", log, "--json", log)[::2]))
    assert "is the input" in line and "--json" in line
    assert log.read_bytes() == before


def test_analyze_json_onto_the_second_log_and_a_hard_link(call_slung, log_copy,
                                                          tmp_path) -> None:
    a, b = log_copy("a.mcap"), log_copy("b.mcap")
    before = b.read_bytes()
    one_line(*(call_slung("analyze", a, b, "--json", b)[::2]))
    link = tmp_path / "other-name.json"
    os.link(b, link)  # another name, the same file
    one_line(*(call_slung("analyze", a, b, "--json", link)[::2]))
    assert b.read_bytes() == before


def test_analyze_json_onto_the_criteria_file(call_slung, log_copy, tmp_path) -> None:
    log = log_copy()
    criteria = tmp_path / "c.yaml"
    criteria.write_text("swing.peak_deg: {max: 90}\n")
    one_line(*(call_slung("analyze", log, "--criteria", criteria, "--json", criteria)[::2]))
    assert criteria.read_text() == "swing.peak_deg: {max: 90}\n"


def test_sweep_outputs_onto_the_sweep_file_or_its_mission(call_slung, tmp_path) -> None:
    mission = tmp_path / "m.yaml"
    mission.write_text(_mission_text())
    sweep = tmp_path / "s.yaml"
    sweep.write_text(SWEEP.format(mission=f"mission: {mission}"))
    csv_mission = tmp_path / "m.csv"  # a mission file whose name a table could have
    csv_mission.write_text(_mission_text())
    sweep_csv = tmp_path / "s2.yaml"
    sweep_csv.write_text(SWEEP.format(mission=f"mission: {csv_mission}"))
    for args in (("--json", sweep), ("--junit", mission), ("--json", mission)):
        one_line(*(call_slung("sweep", sweep, "-q", "-o", tmp_path / "r.csv", *args)[::2]))
    one_line(*(call_slung("sweep", sweep_csv, "-q", "-o", csv_mission)[::2]))
    assert sweep.read_text() == SWEEP.format(mission=f"mission: {mission}")
    assert mission.read_text() == csv_mission.read_text() == _mission_text()
    assert not (tmp_path / "r.csv").exists()


def test_layout_and_plan_onto_their_input(call_slung, log_copy, tmp_path) -> None:
    log = log_copy("x.json")  # a log under a name a layout could have
    before = log.read_bytes()
    one_line(*(call_slung("layout", log, "-o", log)[::2]))
    assert log.read_bytes() == before
    for name in ("M.json", "M.csv"):
        mission = tmp_path / name
        data = yaml.safe_load(_mission_text())
        text = json.dumps(data) if name.endswith(".json") else yaml.safe_dump(data)
        mission.write_text(text)
        one_line(*(call_slung("plan", mission, "-o", mission)[::2]))
        assert mission.read_text() == text


# ---------------------------------------------------------------------------------------------
# 2. Reports are written after the work, atomically: an interrupt leaves them as they were


def test_analyze_interrupted_while_drawing_leaves_every_report(call_slung, log_copy, tmp_path,
                                                               monkeypatch) -> None:
    from slungcli.analysis.figures import run as figures_run

    log = log_copy()
    json_out, junit = tmp_path / "a.json", tmp_path / "a.xml"
    json_out.write_text("old json")
    junit.write_text("old junit")

    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(figures_run, "render_plots", interrupted)
    code, out, err = call_slung("analyze", log, "--json", json_out, "--junit", junit,
                                "--plots", tmp_path / "figs")
    assert code == 130, err
    assert json_out.read_text() == "old json" and junit.read_text() == "old junit"
    assert "PASS" not in out and "FAIL" not in out  # no verdict printed for unwritten reports
    assert not (tmp_path / "figs").exists()


# ---------------------------------------------------------------------------------------------
# 3. sim signalled after its log was renamed into place: the message says it was written


def test_sim_interrupted_after_the_rename_says_the_log_is_written(call_slung, tmp_path,
                                                                  monkeypatch) -> None:
    from slungcli.sim import closed_loop

    real = closed_loop.run_loop_to_file

    def finished_then_signalled(*args, **kwargs):
        real(*args, **kwargs)
        raise cli_common.Terminated()  # SIGTERM right after the rename

    monkeypatch.setattr(closed_loop, "run_loop_to_file", finished_then_signalled)
    out = tmp_path / "race.mcap"
    out.write_bytes(b"an older log")
    code, _, err = call_slung("sim", "--scenario", "3", "--duration", "0.2", "-q", "-o", out)
    assert code == 143, err
    assert out.read_bytes() != b"an older log"
    assert f"{out} had been written already" in err and "not written" not in err
    # and the other way round: interrupted before the rename, the older log is kept
    out.write_bytes(b"an older log")

    def signalled(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(closed_loop, "run_loop_to_file", signalled)
    code, _, err = call_slung("sim", "--scenario", "3", "--duration", "0.2", "-q", "-o", out)
    assert code == 130 and f"{out} not written" in err
    assert out.read_bytes() == b"an older log"


# ---------------------------------------------------------------------------------------------
# 4. A device (or a link to one) is written in place: never replaced, its mode never copied


def test_junit_onto_a_link_to_dev_full_keeps_the_link(call_slung, log_copy, tmp_path) -> None:
    log = log_copy()
    link = tmp_path / "report.xml"
    link.symlink_to("/dev/full")
    line = one_line(*(call_slung("analyze", log, "--junit", link)[::2]))
    assert "No space left on device" in line
    assert link.is_symlink() and os.readlink(link) == "/dev/full"
    assert not list(tmp_path.glob(".*part"))


def test_atomic_output_never_takes_a_device_mode(tmp_path) -> None:
    from slungcli.log.atomic import atomic_output

    link = tmp_path / "null.mcap"
    link.symlink_to("/dev/null")
    with atomic_output(link) as handle:
        handle.write(b"written in place")
    assert link.is_symlink()  # /dev/null is still what it was
    assert stat.S_ISCHR(os.stat("/dev/null").st_mode)
    # a symlink to a regular file: the file is replaced, the link stays, the mode kept
    target = tmp_path / "real.mcap"
    target.write_bytes(b"old")
    os.chmod(target, 0o640)
    alias = tmp_path / "alias.mcap"
    alias.symlink_to(target)
    with atomic_output(alias) as handle:
        handle.write(b"new")
    assert alias.is_symlink() and target.read_bytes() == b"new"
    assert stat.S_IMODE(os.stat(target).st_mode) == 0o640


def test_write_output_to_a_link_to_dev_null(tmp_path) -> None:
    from slungcli.cli.outputs import write_output

    link = tmp_path / "out.json"
    link.symlink_to("/dev/null")
    write_output(link, b"{}")
    assert link.is_symlink()


# ---------------------------------------------------------------------------------------------
# 16. Outputs checked before the work


def test_sim_onto_a_folder_fails_before_simulating(run_slung, tmp_path) -> None:
    (tmp_path / "x.mcap").mkdir()
    start = time.perf_counter()
    code, _, err = run_slung("sim", "--scenario", "3", "--duration", "2000", "-o",
                             tmp_path / "x.mcap", timeout=60)
    assert time.perf_counter() - start < 10
    assert "is a folder" in one_line(code, err)


def _fsize_limit(limit: int):
    def limited() -> None:
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)  # EFBIG, not death by the signal
        resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit))
    return limited


def run_limited(args: list, limit: int, cwd: Path, timeout: float = 60
                ) -> tuple[int, str, str, float]:
    """`slung ARGS` where no file may grow past `limit` bytes: a full disk, as root sees one."""
    start = time.perf_counter()
    proc = subprocess.run([sys.executable, "-m", "slungcli", *map(str, args)], env=_env(),
                          cwd=cwd, capture_output=True, text=True, timeout=timeout,
                          preexec_fn=_fsize_limit(limit), check=False)
    return proc.returncode, proc.stdout, proc.stderr, time.perf_counter() - start


def test_analyze_plots_on_a_full_disk_fails_before_drawing(log3, tmp_path) -> None:
    # checked before any figure is drawn: the line names the option and the folder's problem
    code, _, err, _ = run_limited(["analyze", log3, "--plots", tmp_path / "figs"], 0, tmp_path)
    assert "--plots" in one_line(code, err) and "cannot write in" in err
    assert list(tmp_path.iterdir()) == []


# ---------------------------------------------------------------------------------------------
# 17. Bad output paths: exit 2, one line (not 3); paths past PATH_MAX; nothing left behind


@pytest.fixture
def sweep_file(tmp_path) -> Path:
    path = tmp_path / "s.yaml"
    path.write_text(SWEEP.format(mission="scenario: 3"))
    return path


def test_sweep_output_on_a_full_disk_leaves_nothing(sweep_file, tmp_path) -> None:
    out = tmp_path / "out"
    out.mkdir()
    for args in (["-o", out / "r.csv"], ["-o", out / "r.csv", "--plots", out / "p"],
                 ["-o", out / "r.csv", "--json", out / "s.json"]):
        code, _, err, _ = run_limited(["sweep", sweep_file, "-q", "-j", "1", *args], 20,
                                      tmp_path)
        one_line(code, err)
        assert sorted(p.name for p in out.iterdir()) in ([], ["p"]), err
        assert not (out / "p").exists() or list((out / "p").iterdir()) == []


def test_sweep_resume_with_a_folder_as_output(call_slung, sweep_file, tmp_path) -> None:
    (tmp_path / "r.csv").mkdir()
    assert "is a folder" in one_line(*(call_slung("sweep", sweep_file, "--resume", "-o",
                                                  tmp_path / "r.csv")[::2]))


def test_paths_past_path_max_in_every_command(call_slung, log_copy, sweep_file,
                                              tmp_path) -> None:
    log = log_copy()
    deep = "/".join(["d" * 200] * 25)  # 5000 bytes, past PATH_MAX (4096)
    long_name = "n" * 300  # past NAME_MAX (255)
    for bad in (f"{tmp_path}/{deep}/x", f"{tmp_path}/{long_name}"):
        cases = [
            ("sim", "--scenario", "3", "--duration", "0.1", "-o", bad + ".mcap"),
            ("plan", "--scenario", "3", "-o", bad + ".csv"),
            ("plan", "--scenario", "3", "--plot", bad + ".png"),
            ("analyze", log, "--json", bad + ".json"),
            ("analyze", log, "--junit", bad + ".xml"),
            ("analyze", log, "--plots", bad),
            ("layout", "-o", bad + ".json"),
            ("export", log, "-o", bad + ".csv"),
            ("sweep", sweep_file, "-o", bad + ".csv"),
            ("sweep", sweep_file, "-o", tmp_path / "r.csv", "--plots", bad),
        ]
        for args in cases:
            code, _, err = call_slung(*args)
            assert "limit" in one_line(code, err), args


def test_sweep_logs_or_plots_a_file(call_slung, sweep_file, tmp_path) -> None:
    (tmp_path / "f").write_text("a file")
    for flag in ("--logs", "--plots"):
        one_line(*(call_slung("sweep", sweep_file, "-o", tmp_path / "r.csv", flag,
                              tmp_path / "f" / "sub")[::2]))
    assert (tmp_path / "f").read_text() == "a file"


# ---------------------------------------------------------------------------------------------
# 18. Write errors are one line and exit 2


def test_write_errors_are_one_line(log3, tmp_path) -> None:
    full = tmp_path / "full.json"
    full.symlink_to("/dev/full")
    cases = [
        ("analyze", log3, "--json", full),
        ("layout", "-o", full),
        ("plan", "--scenario", "2", "-o", tmp_path / "full.csv"),
    ]
    (tmp_path / "full.csv").symlink_to("/dev/full")
    for args in cases:
        proc = subprocess.run([sys.executable, "-m", "slungcli", *map(str, args)], env=_env(),
                              capture_output=True, text=True, timeout=60, check=False)
        assert "No space left on device" in one_line(proc.returncode, proc.stderr), args
    assert full.is_symlink()


@pytest.mark.parametrize("args", [
    ("mission", "--schema"),
    ("mission", "--scenario", "2"),
    ("layout", "-o", "-"),
    ("plan", "--scenario", "2", "--json"),
    ("plan", "--scenario", "2"),
    ("check", "--scenario", "2"),
])
def test_stdout_to_dev_full_is_one_line(args) -> None:
    with open("/dev/full", "w") as full:  # opened for writing, as a shell does for > /dev/full
        proc = subprocess.run([sys.executable, "-m", "slungcli", *args], env=_env(),
                              stdout=full, stderr=subprocess.PIPE, text=True, timeout=60,
                              check=False)
    assert "No space left on device" in one_line(proc.returncode, proc.stderr)


# ---------------------------------------------------------------------------------------------
# 22. A bad output when the mission also warns: only the error


def test_bad_output_with_a_mission_warning_prints_only_the_error(run_slung, tmp_path) -> None:
    # scenario 3 warns (its load starts below the ground); the folder does not exist
    code, _, err = run_slung("sim", "--scenario", "3", "-o", tmp_path / "no" / "x.mcap")
    lines = err.strip().splitlines()
    assert code == 2 and len(lines) == 1 and lines[0].startswith("slung: error: "), err


# ---------------------------------------------------------------------------------------------
# 23. An interrupted sweep says what is on disk


def test_sweep_interrupted_during_set_up_says_what_is_true(call_slung, sweep_file, tmp_path,
                                                           monkeypatch) -> None:
    from slungcli.sweep import session

    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(session, "validate_all", interrupted)
    out = tmp_path / "big.csv"
    code, _, err = call_slung("sweep", sweep_file, "-o", out)
    assert code == 130
    assert not out.exists() and not (tmp_path / "big.csv.partial").exists()
    line = err.strip().splitlines()[-1]
    assert f"{out} not written" in line and "finished runs are in" not in line, err


# ---------------------------------------------------------------------------------------------
# 16/17. A read-only file system (a tmpfs mounted read-only: root passes permission checks,
# not EROFS)


@pytest.fixture
def read_only_folder(tmp_path) -> Path:
    folder = tmp_path / "ro"
    folder.mkdir()
    done = subprocess.run(["mount", "-t", "tmpfs", "-o", "ro,size=64k", "tmpfs", str(folder)],
                          capture_output=True, check=False)
    if done.returncode != 0:
        pytest.skip("cannot mount a read-only tmpfs here (not root, or no mount)")
    yield folder
    subprocess.run(["umount", str(folder)], check=False)


def test_read_only_outputs_are_refused_before_the_work(call_slung, log_copy, read_only_folder,
                                                       tmp_path) -> None:
    log = log_copy()
    sweep = tmp_path / "s.yaml"
    sweep.write_text(SWEEP.format(mission="scenario: 3"))
    ro = read_only_folder
    for args in (("sim", "--scenario", "3", "--duration", "0.2", "-o", ro / "r.mcap"),
                 ("analyze", log, "--plots", ro / "figs"),
                 ("analyze", log, "--json", ro / "a.json"),
                 ("plan", "--scenario", "3", "-o", ro / "p.csv"),
                 ("layout", "-o", ro / "l.json"),
                 ("export", log, "-o", ro / "e.csv"),
                 ("sweep", sweep, "-o", ro / "r.csv"),
                 ("sweep", sweep, "-o", tmp_path / "r.csv", "--plots", ro / "p"),
                 ("sweep", sweep, "-o", tmp_path / "r.csv", "--json", ro / "s.json")):
        line = one_line(*(call_slung(*args)[::2]))
        assert "Read-only file system" in line, (args, line)
    assert list(ro.iterdir()) == []
    assert not (tmp_path / "r.csv").exists()


def test_a_sim_sweep_on_a_full_disk_leaves_no_sidecar_and_no_logs_folder(tmp_path) -> None:
    sweep = tmp_path / "s.yaml"
    sweep.write_text("scenario: 3\nmethod: grid\nvary:\n  sim.duration_s: {values: [0.2, 0.3]}\n")
    out = tmp_path / "out"
    out.mkdir()
    code, _, err, _ = run_limited(["sweep", sweep, "-q", "-j", "1", "-o", out / "r.csv",
                                   "--logs", out / "logs"], 20, tmp_path)
    one_line(code, err)
    assert list(out.iterdir()) == [], err  # no 0-byte r.csv.partial, no empty logs folder


def test_a_fifo_without_a_reader_as_output_is_one_line_not_a_hang(run_slung, log_copy,
                                                                   tmp_path) -> None:
    log = log_copy()
    fifo = tmp_path / "out.json"
    os.mkfifo(fifo)
    start = time.perf_counter()
    try:  # a subprocess: a hang fails this test, not the whole run
        code, _, err = run_slung("analyze", log, "--json", fifo, timeout=30)
    except subprocess.TimeoutExpired:
        pytest.fail("analyze --json FIFO waited for a reader")
    line = one_line(code, err)
    assert "no reader" in line and time.perf_counter() - start < 10
