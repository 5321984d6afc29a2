"""Shared fixtures: run the real `slung` command, and write mission files."""

from __future__ import annotations

import copy
import os
import subprocess
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest
import yaml

REPO = Path(__file__).resolve().parents[1]
MISSIONS_DIR = Path(__file__).resolve().parent / "missions"

# A small valid path mission (not one of the paper's): every test that needs a bad file breaks
# one key of a fresh copy of it.
_BASE_MISSION: dict[str, Any] = {
    "name": "test-mission",
    "description": "a path from a start away from the origin over one safety altitude",
    "vehicle": {"quad_mass_kg": 1.0, "load_mass_kg": 0.146, "cable_length_m": 0.65,
                "inertia_kgm2": [0.04352, 0.04352, 0.07072], "gravity_mps2": 9.81},
    "controller": {"kp": [-1.75, -1.75, -4.0], "kd": [-1.5, -1.5, -3.0], "k_swing": -2.0,
                   "alpha": 20.0, "k_f": 1.0, "delta": 0.001},
    "reference": {"kind": "path", "start_m": [1.0, 2.0, 0.5], "final_m": [9.0, 8.0, 2.5],
                  "safety_altitudes_m": [6.0],
                  "timing": {"profile": "constant-speed", "speed_mps": 0.5}},
    "initial_state": {"load_position_m": [1.0, 2.0, 0.5], "cable_direction": [0.0, 0.0, -1.0]},
    "sim": {"duration_s": 30.0, "dt_s": 0.001, "log_rate_hz": 100.0},
}


def _env() -> dict[str, str]:
    env = dict(os.environ)
    # the checkout first, so the tests run against it with or without an installed package
    env["PYTHONPATH"] = os.pathsep.join(p for p in (str(REPO), env.get("PYTHONPATH")) if p)
    env["COLUMNS"] = "200"  # a wide rich table: numbers stay on one line
    env["NO_COLOR"] = "1"
    env["MPLBACKEND"] = "Agg"
    return env


@pytest.fixture
def run_slung() -> Callable[..., tuple[int, str, str]]:
    """Run `python -m slungcli ARGS` in a subprocess; return (exit code, stdout, stderr)."""

    def run(*args: Any, cwd: Path | str | None = None, timeout: float = 120.0,
            python_args: tuple[str, ...] = ()) -> tuple[int, str, str]:
        proc = subprocess.run(
            [sys.executable, *python_args, "-m", "slungcli", *map(str, args)],
            capture_output=True, text=True, cwd=cwd, env=_env(), timeout=timeout, check=False)
        return proc.returncode, proc.stdout, proc.stderr

    return run


@pytest.fixture
def run_python() -> Callable[..., tuple[int, str, str]]:
    """Run `python -c CODE` in a subprocess with the test environment."""

    def run(code: str, cwd: Path | str | None = None) -> tuple[int, str, str]:
        proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                              cwd=cwd, env=_env(), timeout=120.0, check=False)
        return proc.returncode, proc.stdout, proc.stderr

    return run


@pytest.fixture
def call_slung(monkeypatch: pytest.MonkeyPatch,
               capsys: pytest.CaptureFixture[str]) -> Callable[..., tuple[int, str, str]]:
    """Run the real CLI entry point `slungcli.cli.main` in this process (fast).

    Any exception other than SystemExit escapes to pytest, i.e. counts as a traceback.
    """
    from slungcli.cli import main

    monkeypatch.setenv("COLUMNS", "200")
    monkeypatch.setenv("NO_COLOR", "1")

    def call(*args: Any) -> tuple[int, str, str]:
        capsys.readouterr()  # drop anything printed before
        monkeypatch.setattr(sys, "argv", ["slung", *map(str, args)])
        try:
            main()
            code = 0
        except SystemExit as exc:
            code = 0 if exc.code is None else exc.code
        out, err = capsys.readouterr()
        return int(code), out, err

    return call


@pytest.fixture
def mission_dict() -> Callable[[], dict[str, Any]]:
    """A factory of fresh copies of a small valid path mission (a dict)."""
    return lambda: copy.deepcopy(_BASE_MISSION)


@pytest.fixture
def write_mission(tmp_path: Path) -> Callable[..., Path]:
    """Write a mission (a dict, YAML text or raw bytes) to tmp_path/NAME; return its path."""

    def write(content: dict[str, Any] | str | bytes, name: str = "mission.yaml") -> Path:
        path = tmp_path / name
        if isinstance(content, bytes):
            path.write_bytes(content)
        elif isinstance(content, str):
            path.write_text(content, encoding="utf-8")
        else:
            path.write_text(yaml.safe_dump(content, sort_keys=False), encoding="utf-8")
        return path

    return write


@pytest.fixture
def missions_dir() -> Path:
    """tests/missions: hand-written good and bad mission files."""
    return MISSIONS_DIR


# scenario 3 starts its load 2 m below z = 0 (the paper's numbers): every command that loads it
# says so on stderr (mission.py's warnings); tests about other stderr lines leave it out
SCENARIO3_GROUND_WARNING = "warning: initial_state.load_position_m: z = -2 m is below the ground"


def other_stderr_lines(err: str) -> list[str]:
    """stderr's lines without scenario 3's below-the-ground warning, nor the warning that a run
    cut short (the tests' usual --duration) ends before its path does (issue 17 A.1)."""
    return [line for line in err.strip().splitlines()
            if not line.startswith(SCENARIO3_GROUND_WARNING)
            and not (line.startswith("warning: sim.duration_s = ")
                     and "ends before the path does" in line)]


def signal_long_sim(target: Path, sig: int, after_s: float = 2.5) -> tuple[int, str]:
    """Start a real `slung sim --scenario 3 --integrator dop853 -o target` (a run of more than
    10 s), send it `sig` after `after_s` (imports and the start of the run), return its exit
    code and stderr; the process never outlives the call."""
    import time

    proc = subprocess.Popen([sys.executable, "-m", "slungcli", "sim", "--scenario", "3",
                             "--integrator", "dop853", "-o", str(target)], env=_env(),
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        time.sleep(after_s)
        assert proc.poll() is None, proc.communicate()
        proc.send_signal(sig)
        _, err = proc.communicate(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    return proc.returncode, err
