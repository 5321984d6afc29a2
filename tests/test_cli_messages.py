"""What the CLI says (issue 8, E): the right refusal for each case, the flags the user typed,
"did you mean" for commands, labelled numbers, lines that a pipe sees whole, the integrator's
wording, the progress bar's phases and the mission's own warnings."""

from __future__ import annotations

import json
import math
import re
from pathlib import Path

import pytest

from slungcli.cli import sim as cli_sim
from slungcli.log.reader import read_run
from slungcli.log.reader_summary import read_metadata
from slungcli.mission import scenario_path


def one_line_error(code: int, err: str) -> str:
    assert code == 2, err
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith("slung: error: "), err
    return lines[0]


@pytest.mark.parametrize("command", ["plan", "sim", "check", "mission"])
def test_no_mission_and_both_say_different_things(call_slung, command: str) -> None:
    none = one_line_error(*call_slung(command)[::2])
    assert "no mission given" in none and "--scenario" in none and "not both" not in none
    both = one_line_error(*call_slung(command, scenario_path(1), "--scenario", "3")[::2])
    assert "not both" in both and "scenario1.yaml" in both and "--scenario 3" in both


@pytest.mark.parametrize(("args", "typed", "absent"), [
    (["--dt", "0.003"], ["--dt 0.003", "sim.log_rate_hz", "100 Hz"], ["--log-rate"]),
    (["--log-rate", "70"], ["--log-rate 70", "sim.dt_s", "0.001 s"], ["--dt"]),
    (["--dt", "0.002", "--log-rate", "70"], ["--dt 0.002 and --log-rate 70"],
     ["sim.dt_s", "sim.log_rate_hz"]),
])
def test_an_override_that_breaks_the_log_rate_names_the_flags(call_slung, tmp_path: Path,
                                                              args: list[str], typed: list[str],
                                                              absent: list[str]) -> None:
    code, _, err = call_slung("sim", "--scenario", "3", *args, "-o", tmp_path / "x.mcap")
    line = one_line_error(code, err)
    for word in typed:
        assert word in line, (word, line)
    for word in absent:
        assert word not in line, (word, line)
    assert "scenario3.yaml" not in line  # the installed file the user never typed
    # the number of steps per sample it reports: 1 / (dt * rate)
    dt = float(args[args.index("--dt") + 1]) if "--dt" in args else 0.001
    rate = float(args[args.index("--log-rate") + 1]) if "--log-rate" in args else 100.0
    assert f"{1.0 / (dt * rate):.6g}" in line
    assert not (tmp_path / "x.mcap").exists()


def test_log_rate_option_sets_the_sample_rate(call_slung, tmp_path: Path) -> None:
    out = tmp_path / "r.mcap"
    code, _, err = call_slung("sim", "--scenario", "3", "--duration", "1", "--log-rate", "20",
                              "-o", out)
    assert code == 0, err
    with out.open("rb") as handle:
        record = read_run(handle, ["/sample"])
        handle.seek(0)
        meta = read_metadata(handle)
    assert float(meta["log_rate_hz"]) == 20.0
    assert record.n_samples == 21  # 1 s at 20 Hz, both ends
    assert record.time_s[1] == pytest.approx(0.05)
    code, _, err = call_slung("sim", "--scenario", "3", "--log-rate", "-5", "-o", out)
    assert "--log-rate" in one_line_error(code, err)


@pytest.mark.parametrize(("typo", "meant"), [
    ("simulate", "sim"), ("simulation", "sim"), ("analyse", "analyze"), ("plans", "plan"),
    ("chek", "check"), ("missions", "mission"), ("ana", "analyze"),
])
def test_unknown_command_suggests_the_nearest(call_slung, typo: str, meant: str) -> None:
    line = one_line_error(*call_slung(typo)[::2])
    assert f"No such command '{typo}'. Did you mean '{meant}'?" in line


def test_mission_line_labels_the_duration(call_slung) -> None:
    code, out, err = call_slung("mission", "--scenario", "3")
    assert code == 0, err
    duration = math.dist((0.0, 0.0), (15.0, -10.0)) / 0.1 + 60.0  # path time + 60 s of hover
    assert out.strip() == (f"{scenario_path(3)}: ok (scenario-3: path reference, duration "
                           f"{duration:.2f} s)")


def test_piped_output_is_never_wrapped(run_slung, tmp_path: Path) -> None:
    """A long verdict line stays one line in a pipe, whatever COLUMNS says."""
    log = tmp_path / "s.mcap"
    assert run_slung("sim", "--scenario", "3", "--duration", "2", "-o", log, "-q")[0] == 0
    limits = ["--max", "swing.peak_deg=0.001", "--max", "tension.max_n=0.1", "--max",
              "thrust.max_n=1"]
    for columns in ("60", "200"):
        import subprocess
        import sys

        from tests.conftest import _env

        env = {**_env(), "COLUMNS": columns}
        proc = subprocess.run([sys.executable, "-m", "slungcli", "analyze", str(log), *limits],
                              capture_output=True, text=True, env=env, check=False, timeout=120)
        assert proc.returncode == 1, proc.stderr
        verdict = [line for line in proc.stdout.splitlines() if line.startswith("FAIL: ")]
        assert len(verdict) == 1, proc.stdout
        assert verdict[0].count("> max") >= 3 and len(verdict[0]) > 200, verdict
        assert verdict[0].rstrip().endswith(")")  # the whole line, not cut


def test_dop853_summary_says_control_period(call_slung, tmp_path: Path) -> None:
    code, _, err = call_slung("sim", "--scenario", "3", "--duration", "0.2", "--integrator",
                              "dop853", "-o", tmp_path / "d.mcap")
    assert code == 0, err
    summary = err.strip().splitlines()[-1]
    assert "dop853, control period 0.001 s)" in summary and " dt " not in summary
    code, _, err = call_slung("sim", "--scenario", "3", "--duration", "0.2", "-o",
                              tmp_path / "r.mcap")
    assert "rk4, dt 0.001 s)" in err


class FakeBar:
    def __init__(self) -> None:
        self.updates: list[dict] = []

    def update(self, task, **fields) -> None:
        self.updates.append(fields)


def test_progress_phases() -> None:
    """The bar names its phase: planning (set by the CLI), simulating (a plain fraction
    callback), writing; a callback that reports its phase names it itself."""
    bar = FakeBar()
    phases = cli_sim._PhaseBar(bar, 0)
    phases(0.25)
    phases.phase("writing", 1.0)
    phases(0.5, "writing")
    phases(0.1, phase="planning")
    assert bar.updates == [{"description": "simulating", "completed": 0.25},
                           {"description": "writing", "completed": 1.0},
                           {"description": "writing", "completed": 0.5},
                           {"description": "planning", "completed": 0.1}]


def test_progress_bar_on_a_terminal_shows_the_phases(tmp_path: Path) -> None:
    """A real terminal (a pty): the bar appears, goes through its phases, and is gone at the
    end (transient), leaving the summary line."""
    import os
    import pty
    import subprocess
    import sys

    from tests.conftest import _env

    primary, secondary = pty.openpty()
    env = {**_env(), "COLUMNS": "120", "TERM": "xterm"}
    env.pop("NO_COLOR", None)
    proc = subprocess.Popen([sys.executable, "-m", "slungcli", "sim", "--scenario", "3",
                             "--duration", "300", "-o", str(tmp_path / "r.mcap")],
                            stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=secondary,
                            env=env)
    os.close(secondary)
    chunks = []
    while True:
        try:
            data = os.read(primary, 65536)
        except OSError:
            break
        if not data:
            break
        chunks.append(data)
    proc.wait(timeout=120)
    os.close(primary)
    text = b"".join(chunks).decode("utf-8", "replace")
    assert proc.returncode == 0, text
    seen = [p for p in ("planning", "simulating", "writing") if p in text]
    assert "simulating" in seen and ("planning" in seen or "writing" in seen), text[-3000:]
    assert re.search(r"scenario-3: simulated 300\.00 s in", text), text[-3000:]


def test_mission_warnings_are_printed_by_every_command(call_slung, monkeypatch, tmp_path):
    """`Mission.warnings` (the mission module's): one `warning:` line each, in each command
    that loads a mission, counted in sim's summary."""
    from slungcli import mission as mission_module

    real = mission_module.load_mission_file

    def with_warnings(path):
        m = real(path)
        object.__setattr__(m, "warnings", ("cable very long for this load", "second one"))
        return m

    monkeypatch.setattr(mission_module, "load_mission_file", with_warnings)
    for args in (["mission"], ["plan"], ["check"], ["plan", "--json"],
                 ["sim", "--duration", "0.2", "-o", tmp_path / "r.mcap"]):
        code, out, err = call_slung(*args, "--scenario", "3")
        assert code == 0, err
        lines = err.strip().splitlines()
        assert lines[:2] == ["warning: cable very long for this load", "warning: second one"], err
        if args[0] == "sim":  # --duration makes a new mission: its own (real) warnings too
            n = sum(line.startswith("warning: ") for line in lines)
            assert lines[-1].endswith(f", {n} warnings"), err
        if "--json" in args:
            json.loads(out)  # stdout stays one JSON document


@pytest.mark.parametrize("args", [["--help"], ["sim", "--help"], ["analyze", "--help"], []],
                         ids=["help", "sim-help", "analyze-help", "no-args"])
def test_help_imports_neither_rich_nor_numpy(run_python, args: list[str]) -> None:
    """`slung --help` within 0.15 s: rich's help formatter alone costs ~0.07 s of CPU (it
    imports rich.markdown and rich.traceback), numpy ~0.1 s; help needs neither."""
    probe = (
        "import atexit, sys\n"
        "atexit.register(lambda: sys.stderr.write('LOADED=' + ','.join(sorted(\n"
        "    m for m in ('rich', 'numpy', 'yaml', 'mcap') if m in sys.modules)) + '\\n'))\n"
        f"sys.argv = ['slung'] + {args!r}\n"
        "from slungcli.cli import main\n"
        "main()\n")
    code, out, err = run_python(probe)
    assert code == (2 if not args else 0), err
    assert "Usage: slung" in out
    assert "LOADED=\n" in err, err
