"""Signals during start-up, closed streams and broken pipes (issue 16 items 19-21), against the
real command in a subprocess, and the small input checks of items 10 and 15."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from conftest import REPO, _env

from slungcli.analysis.criteria import CriteriaError, parse_criteria_yaml


def _slung(*args: object) -> list[str]:
    return [sys.executable, "-m", "slungcli", *map(str, args)]


def _stderr_lines(err: str) -> list[str]:
    """stderr without Python's -X importtime lines (used to know where the start-up is)."""
    return [line for line in err.splitlines() if line.strip()
            and not line.startswith("import time:")]


# ---------------------------------------------------------------------------------------------
# 19. A signal while the command is still importing: one line and 130 / 143, never a traceback


@pytest.mark.parametrize(("sig", "code"), [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
@pytest.mark.parametrize("module", ["typer", "slungcli.cli.plan", "slungcli.cli.sim"])
def test_signal_during_the_imports(sig: int, code: int, module: str) -> None:
    """The signal is sent as the import of `module` (typer's, the CLI's) is reported by
    PYTHONPROFILEIMPORTTIME: the command is past the interpreter's own start and in the middle
    of its imports."""
    env = {**_env(), "PYTHONPROFILEIMPORTTIME": "1"}
    proc = subprocess.Popen(_slung("plan", "--scenario", "3"), env=env, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    seen = []
    try:
        for line in proc.stderr:
            seen.append(line)
            name = line.rstrip().split("|")[-1].strip()
            if line.startswith("import time:") and (name == module
                                                    or name.startswith(module + ".")):
                proc.send_signal(sig)
                break
        _, rest_err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    err = "".join(seen) + rest_err
    assert any(module in line for line in seen), "the import was never reported"
    lines = _stderr_lines(err)
    assert "Traceback" not in err and "Fatal Python error" not in err, err
    assert proc.returncode == code, (proc.returncode, lines)
    assert len(lines) <= 1, lines


def test_the_console_script_starts_with_the_signal_handlers() -> None:
    text = (REPO / "pyproject.toml").read_text()
    assert 'slung = "slungcli._startup:run"' in text
    # _startup imports only the standard library (and _signals, the same) before it installs
    # the handlers
    for name in ("_startup", "_signals"):
        source = (REPO / "slungcli" / f"{name}.py").read_text()
        imports = [line.split()[1] for line in source.splitlines()
                   if line.startswith(("import ", "from "))]
        assert set(imports) <= {"__future__", "contextlib", "errno", "os", "signal", "sys",
                                "slungcli._signals"}, imports


# ---------------------------------------------------------------------------------------------
# 20. Closed streams


def _closed(fd: int):
    return lambda: os.close(fd)


def test_json_to_a_closed_stdout_is_one_line(tmp_path: Path) -> None:
    proc = subprocess.run(_slung("plan", "--scenario", "2", "--json"), env=_env(),
                          stderr=subprocess.PIPE, text=True, timeout=60,
                          preexec_fn=_closed(1), check=False)
    lines = proc.stderr.strip().splitlines()
    assert proc.returncode == 2, proc.stderr
    assert len(lines) == 1 and lines[0].startswith("slung: error: ") and "stdout" in lines[0]


def test_sim_with_a_closed_stderr_writes_its_log(tmp_path: Path) -> None:
    out = tmp_path / "r.mcap"
    proc = subprocess.run(_slung("sim", "--scenario", "2", "--duration", "0.2", "-o", out),
                          env=_env(), stdout=subprocess.PIPE, timeout=60,
                          preexec_fn=_closed(2), check=False)
    assert proc.returncode == 0
    assert out.stat().st_size > 0


def test_a_closed_stdout_is_not_reused_for_a_file(tmp_path: Path) -> None:
    """With fd 1 closed, the first file slung opens would get number 1: it is held on
    /dev/null instead, so the log receives nothing meant for stdout."""
    out = tmp_path / "r.mcap"
    proc = subprocess.run(_slung("sim", "--scenario", "2", "--duration", "0.2", "-o", out),
                          env=_env(), stderr=subprocess.PIPE, text=True, timeout=60,
                          preexec_fn=_closed(1), check=False)
    assert proc.returncode == 0, proc.stderr
    import slungcli as slung

    assert slung.read_log(out).record.time_s.shape[0] > 0


# ---------------------------------------------------------------------------------------------
# 21. A reader that leaves (`| head`): 141, silent, for every command that prints


@pytest.mark.parametrize("args", [
    ("mission", "--schema"),
    ("mission", "--scenario", "2", "--resolved"),
    ("plan", "--scenario", "2", "--json"),
    ("plan", "--scenario", "2"),
    ("check", "--scenario", "2"),
    ("check", "--scenario", "2", "--json"),
    ("layout", "-o", "-"),
])
def test_a_broken_pipe_exits_141_silently(args) -> None:
    read, write = os.pipe()
    os.close(read)  # the reader has gone before the first byte
    try:
        proc = subprocess.run(_slung(*args), env=_env(), stdout=write, stderr=subprocess.PIPE,
                              text=True, timeout=60, check=False)
    finally:
        os.close(write)
    assert proc.returncode == 141, proc.stderr
    assert [line for line in proc.stderr.splitlines()
            if not line.startswith("warning: ")] == [], proc.stderr


# ---------------------------------------------------------------------------------------------
# 10. Duplicate keys in a criteria file are refused, as in mission and sweep files


@pytest.mark.parametrize("text", [
    "swing.peak_deg: {max: 10}\nswing.peak_deg: {max: 90}\n",
    "swing.peak_deg: {max: 10, max: 90}\n",
    "criteria:\n  swing.peak_deg: {max: 10}\n  swing.peak_deg: {max: 90}\n",
])
def test_duplicate_criteria_keys_are_refused(text: str) -> None:
    with pytest.raises(CriteriaError, match=r"c\.yaml: .*duplicate key 'swing\.peak_deg'|"
                       r"c\.yaml: .*duplicate key 'max'"):
        parse_criteria_yaml(text, "c.yaml")


def test_duplicate_criteria_keys_on_the_command_line(call_slung, tmp_path: Path) -> None:
    criteria = tmp_path / "c.yaml"
    criteria.write_text("swing.peak_deg: {max: 0.001}\nswing.peak_deg: {max: 90}\n")
    code, _, err = call_slung("analyze", tmp_path / "nolog.mcap", "--criteria", criteria)
    assert code == 2 and "duplicate key" in err and len(err.strip().splitlines()) == 1, err


# ---------------------------------------------------------------------------------------------
# 15. -j is capped at the number of runs, and says so


def test_jobs_capped_at_the_runs(call_slung, tmp_path: Path, monkeypatch) -> None:
    from slungcli.sweep import local

    sweep = tmp_path / "s.yaml"
    sweep.write_text("scenario: 3\nmethod: grid\nmode: check\n"
                     "vary:\n  controller.alpha: {range: [15, 25, 3]}\n")
    seen = []
    real = local.run_local

    def spy(spec, tasks, jobs, *args):
        seen.append(jobs)
        return real(spec, tasks, 1, *args)

    monkeypatch.setattr(local, "run_local", spy)
    start = time.perf_counter()
    code, _, err = call_slung("sweep", sweep, "-j", "10000", "-o", tmp_path / "r.csv")
    assert code == 0, err
    assert seen == [3]
    assert "-j 10000: the sweep has 3 runs, so 3 workers" in err
    assert time.perf_counter() - start < 30


def test_analyze_json_to_a_closed_stdout_is_refused_before_the_work(tmp_path: Path) -> None:
    log = tmp_path / "r.mcap"
    made = subprocess.run(_slung("sim", "--scenario", "2", "--duration", "0.2", "-q", "-o", log),
                          env=_env(), capture_output=True, timeout=60, check=False)
    assert made.returncode == 0
    for args in (("analyze", log, "--json", "-"), ("layout", "-o", "-")):
        proc = subprocess.run(_slung(*args), env=_env(), stderr=subprocess.PIPE, text=True,
                              timeout=60, preexec_fn=_closed(1), check=False)
        lines = proc.stderr.strip().splitlines()
        assert proc.returncode == 2 and len(lines) == 1, proc.stderr  # no table first
        assert "stdout is closed" in lines[0]
