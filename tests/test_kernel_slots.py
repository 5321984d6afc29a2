"""Every slot of the C kernel's layouts (the enums of sim/_ckernel.c and its headers) has the
value of its Python twin of the same name (sim/flight.py, rk4.py, model.py, ...): the vectors
the two kernels share are laid out alike, slot by slot."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from slungcli.sim import control, delivery, flight, model, rk4, rotors, winch, wind

SIM = Path(__file__).resolve().parents[1] / "slungcli" / "sim"
SOURCES = sorted(SIM.glob("_c*.[ch]"))
PYTHON = (flight, rk4, model, control, rotors, wind, winch, delivery)


def _enums(text: str) -> dict[str, int]:
    """name -> value of every enum constant (C's rule: one more than the one before)."""
    text = re.sub(r"/\*.*?\*/", " ", text, flags=re.S)
    text = re.sub(r"//[^\n]*", " ", text)
    out: dict[str, int] = {}
    for body in re.findall(r"enum\s*\w*\s*\{([^}]*)\}", text):
        value = -1
        for item in body.split(","):
            item = item.strip()
            if not item:
                continue
            name, _, given = (part.strip() for part in item.partition("="))
            value = int(given, 0) if given else value + 1
            out[name] = value
    return out


# the headers' own names for the same slots (a header sees the layouts through its prefix)
ALIASES = {"WIND_FP_W20": "FP_TURB_W20", "WIND_FP_SIGMA": "FP_TURB_SIGMA",
           "WIND_FP_LENGTH": "FP_TURB_LENGTH", "WIND_W_TURB0": "W_TURB",
           "WIND_W_OUT0": "W_TURB_OUT", "WIND_FP_DIR_X": "FP_TURB_DIR_X",
           "WIND_FP_DIR_Y": "FP_TURB_DIR_Y"}


def _python_value(name: str):
    name = ALIASES.get(name, "FP_" + name[4:] if name.startswith("FPR_") else name)
    for module in PYTHON:
        if hasattr(module, name):
            value = getattr(module, name)
            return value.start if isinstance(value, slice) else value
    return None


def test_every_c_slot_has_its_python_value() -> None:
    assert SOURCES, "no C sources found"
    checked = 0
    missing = []
    for source in SOURCES:
        for name, value in _enums(source.read_text()).items():
            twin = _python_value(name)
            if twin is None:
                missing.append(f"{source.name}: {name}")
                continue
            assert int(twin) == value, f"{source.name}: {name} is {value} in C, {twin} in Python"
            checked += 1
    assert checked > 100
    # C-only names (none should be left without a twin but the few listed)
    assert not [m for m in missing if not m.split(": ")[1].startswith(ALLOWED_C_ONLY)], missing


# constants that exist in C only, each for a reason given here
ALLOWED_C_ONLY = (
    "N_",  # array sizes: checked by the kernel's shape checks (kernel.py)
    "TURB_",  # the Dryden filter's own state order (u, v1, v2, w1, w2), inside W_TURB only
)


@pytest.mark.parametrize("text,expected", [("enum { A, B = 5, C };", {"A": 0, "B": 5, "C": 6})])
def test_the_parser(text: str, expected: dict) -> None:
    assert _enums(text) == expected
