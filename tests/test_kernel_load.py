"""Loading the compiled kernel (issue 8, C.4): any failure falls back to the Python reference,
and `slung --version` says which kernel runs."""

from __future__ import annotations

import ctypes
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

import slungcli
from slungcli.sim import kernel

REPO = Path(__file__).resolve().parents[1]


class _WithoutRk4:
    """A loaded library that lacks slung_rk4_run, as a Windows build exporting only
    PyInit__ckernel would (every other attribute lookup fails the same way there)."""

    def __init__(self, path: str) -> None:
        self.path = path

    def __getattr__(self, name: str):
        raise AttributeError(f"function '{name}' not found")


def test_a_missing_symbol_falls_back(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.delenv("SLUNG_PURE_PYTHON", raising=False)
    monkeypatch.setattr(ctypes, "CDLL", _WithoutRk4)
    if kernel.importlib.util.find_spec("slungcli._ckernel") is None:
        pytest.skip("no compiled kernel to load here")
    lib, why = kernel._load()
    assert lib is None
    assert "AttributeError" in why and "slung_rk4_run" in why


@pytest.mark.parametrize("error", [OSError("cannot open shared object"), RuntimeError("boom"),
                                   ValueError("bad\nsecond line")])
def test_any_failure_to_load_falls_back(monkeypatch: pytest.MonkeyPatch,
                                        error: Exception) -> None:
    monkeypatch.delenv("SLUNG_PURE_PYTHON", raising=False)

    def fail(path: str):
        raise error

    monkeypatch.setattr(ctypes, "CDLL", fail)
    if kernel.importlib.util.find_spec("slungcli._ckernel") is None:
        pytest.skip("no compiled kernel to load here")
    lib, why = kernel._load()
    assert lib is None and type(error).__name__ in why
    assert "\n" not in why  # one line, for `slung --version`


@pytest.mark.fallback
def test_slung_runs_on_the_python_reference_when_the_symbol_is_missing() -> None:
    """In a fresh process whose ctypes.CDLL finds no slung_rk4_run: slung --version names the
    fallback and a short simulation runs, with the numbers of the Python reference."""
    code = textwrap.dedent("""
        import ctypes, dataclasses, sys

        class WithoutRk4:
            def __init__(self, path):
                pass
            def __getattr__(self, name):
                raise AttributeError(f"function '{name}' not found")

        ctypes.CDLL = WithoutRk4
        from slungcli.sim import kernel
        from slungcli.mission import load_mission_file, scenario_path
        from slungcli.sim.closed_loop import run_loop
        assert not kernel.COMPILED
        m = load_mission_file(scenario_path(3))
        m = dataclasses.replace(m, sim=dataclasses.replace(m.sim, duration_s=0.05))
        result = run_loop(m)
        assert result.status == "ok" and result.record.n_samples == 6
        sys.argv = ["slung", "--version"]
        from slungcli.cli import entry
        entry()
    """)
    env = {k: v for k, v in os.environ.items() if k != "SLUNG_PURE_PYTHON"}
    env["PYTHONPATH"] = os.pathsep.join(p for p in (str(REPO), env.get("PYTHONPATH")) if p)
    proc = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True,
                          timeout=60, check=False)
    assert proc.returncode == 0, proc.stderr
    out = proc.stdout.strip()
    assert out.startswith(f"slung {slungcli.__version__} (kernel: pure Python: ")
    if kernel.importlib.util.find_spec("slungcli._ckernel") is not None:
        assert "AttributeError" in out and "slung_rk4_run" in out


def test_version_names_the_kernel() -> None:
    text = kernel.kernel_description()
    if kernel.COMPILED:
        assert text == "compiled C"
    else:
        assert text.startswith("pure Python: ")
    if os.environ.get("SLUNG_PURE_PYTHON") == "1":
        assert text == "pure Python: SLUNG_PURE_PYTHON=1"
