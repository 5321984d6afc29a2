"""Hostile input to the CLI (issue 8, B.1, B.5, B.6): names and logs crafted to escape the
current folder or to reach the terminal as escape codes, option errors, NUL bytes, warnings on
stderr, SIGTERM during a run, the mode of a replaced file.
"""

from __future__ import annotations

import json
import os
import signal
import stat
import warnings
from dataclasses import replace
from pathlib import Path

import pytest
from conftest import other_stderr_lines, signal_long_sim

from slungcli import cli
from slungcli.cli.textsafe import safe_markup, safe_stem, safe_text
from slungcli.log import atomic as log_atomic  # slung sim's log: atomic_output renames
from slungcli.log.reader import read_run
from slungcli.log.record import Event
from slungcli.log.writer import encode_run
from slungcli.mission import load_mission_file, mission_from_dict, scenario_path
from slungcli.sim.closed_loop import run_loop

ESC = "\x1b"
# a title-setting OSC, a screen clear, a bell, a C1 CSI, a bidi override, and rich markup that
# would hide text or make a link if it were interpreted
NASTY = "evil\x1b]0;pwned\x07\x1b[2J\x9b31m\u202egnp.exe [link=http://x]click[/link][conceal]h"


def one_line_error(code: int, err: str) -> str:
    assert code == 2, err
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith("slung: error: "), err
    return lines[0]


def crafted_log(path: Path, name: str, description: str = "", message: str = "") -> Path:
    """A log as `slung sim` writes it, with the stored mission's name (JSON attachment and
    metadata), its description and one event's message replaced: what an attacker can edit."""
    m = load_mission_file(scenario_path(3))
    data = m.to_dict()
    data["sim"]["duration_s"] = 0.2
    result = run_loop(mission_from_dict(data, "crafted"))
    mission = json.loads(result.record.mission_json)
    mission["name"], mission["description"] = name, description
    record = replace(result.record, mission_json=json.dumps(mission),
                     metadata={**result.record.metadata, "mission_name": name},
                     events=(*result.record.events, Event(0.1, "warning", message or name)),
                     mission_yaml=f"name: {json.dumps(name)}\n")
    path.write_bytes(encode_run(record))
    return path


# ---------------------------------------------------------------------------------------------
# B.1: the default file name, and what reaches the terminal


@pytest.mark.parametrize(("name", "stem"), [
    ("scenario-3", "scenario-3"),
    ("../../x", "x"),
    ("/etc/passwd", "etc-passwd"),
    ("..", "run"),
    ("...", "run"),
    (".hidden", "hidden"),
    ("-rf", "rf"),
    ("a/b\\c", "a-b-c"),
    ("a\x00b\x1b[2Jc", "a-b-2Jc"),
    ("", "run"),
    ("日本語", "run"),
    ("x" * 200, "x" * 64),
])
def test_safe_stem(name: str, stem: str) -> None:
    got = safe_stem(name)
    assert got == stem
    assert 0 < len(got) <= 64 and not got.startswith(".")
    assert all(c.isascii() and (c.isalnum() or c in "._-") for c in got)


def test_safe_text_escapes_every_control_character() -> None:
    assert safe_text("a\x1b[2Jb\x07\x00\n\t\x7f\x9b\u202e") == \
        "a\\x1b[2Jb\\x07\\x00\\x0a\\x09\\x7f\\x9b\\u202e"
    assert safe_text("plain ascii, ü and 日本 stay") == "plain ascii, ü and 日本 stay"
    assert safe_markup("[bold]x[/bold]\x1b") == "\\[bold]x\\[/bold]\\x1b"


def _names_in(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.iterdir())


@pytest.mark.parametrize("name", ["../../x", "/tmp/slung-abs-test-x", "..", "a\x00b"])
def test_default_log_name_stays_in_the_current_folder(call_slung, write_mission, mission_dict,
                                                      tmp_path: Path,
                                                      monkeypatch: pytest.MonkeyPatch,
                                                      name: str) -> None:
    """A mission name (from a file, or from a crafted log re-run) never puts the default log
    outside the current folder, nor under a name the user would not find."""
    work = tmp_path / "a" / "b"
    work.mkdir(parents=True)
    monkeypatch.chdir(work)
    log = crafted_log(tmp_path / "crafted.mcap", name)
    before = _names_in(tmp_path), _names_in(tmp_path / "a")
    code, _, err = call_slung("sim", log)
    if "\x00" in name:  # refused at load (mission validation): one line, nothing written
        assert code == 2 and "control character" in err and err.count("\n") == 1, err
        assert _names_in(work) == []
        return
    assert code == 0, err
    assert _names_in(work) == [f"{safe_stem(name)}.mcap"]
    assert (_names_in(tmp_path), _names_in(tmp_path / "a")) == before
    assert not Path("/tmp/slung-abs-test-x.mcap").exists()
    if "\x00" not in name:  # (a YAML file cannot carry a NUL in a name)
        spec = mission_dict()
        spec["name"], spec["sim"]["duration_s"] = name, 0.2
        code, _, err = call_slung("sim", write_mission(spec, "m.yaml"))
        if code == 0:
            assert _names_in(work) == [f"{safe_stem(name)}.mcap"], err
        else:  # the mission file refuses the name itself
            one_line_error(code, err)
        assert (_names_in(tmp_path)[:1], _names_in(tmp_path / "a")) == (["a"], ["b"])


def test_crafted_log_reaches_the_terminal_escaped(call_slung, tmp_path: Path,
                                                  monkeypatch: pytest.MonkeyPatch) -> None:
    """`slung sim crafted.mcap` and `slung analyze crafted.mcap`: no raw control character
    from the log on stdout or stderr, and the log's markup printed as text."""
    monkeypatch.chdir(tmp_path)
    log = crafted_log(tmp_path / "crafted.mcap", NASTY, description=NASTY,
                      message=f"event {NASTY}")
    code, out, err = call_slung("sim", log, "-o", tmp_path / "again.mcap")
    text = out + err
    assert code in (0, 2), err  # 2: the stored name refused, as a mission file would be
    if code == 2:
        assert "control character (U+001B" in err and err.count("\n") == 1, err
    else:
        assert "evil" in text
        assert safe_text(ESC) in text
    for raw in (ESC, "\x07", "\x9b", "\u202e"):
        assert raw not in text, repr(text)
    code, out, err = call_slung("analyze", log)
    assert code in (0, 1), err
    text = out + err
    for raw in (ESC, "\x07", "\x9b", "\u202e"):
        assert raw not in text, repr(text)
    assert "\\x1b]0;pwned" in out  # the title, escaped, not swallowed
    assert "[link=http://x]click[/link]" in out  # markup shown as typed, not interpreted


def test_check_and_plan_tables_escape_the_mission_name(call_slung, write_mission, mission_dict,
                                                       monkeypatch: pytest.MonkeyPatch) -> None:
    """A name with markup (allowed in a mission file: no control characters) is printed as
    typed by the tables of plan and check, and by mission."""
    spec = mission_dict()
    spec["name"] = "cargo [red]x[/red] [link=http://x]y[/link]"
    path = write_mission(spec)
    for command in ("plan", "check", "mission"):
        code, out, err = call_slung(command, path)
        assert code == 0, err
        assert "cargo [red]x[/red] [link=http://x]y[/link]" in out, (command, out)


# ---------------------------------------------------------------------------------------------
# B.5: option errors, NUL, warnings: exit 2 and one line


@pytest.mark.parametrize(("args", "words"), [
    (["sim", "--dt", "abc"], ["--dt", "abc", "(see slung sim --help)"]),
    (["sim", "--scenario", "three"], ["--scenario", "three", "(see slung sim --help)"]),
    (["sim", "--scenario", "3", "--dt"], ["--dt", "(see slung sim --help)"]),
    (["plan", "--no-such-option"], ["--no-such-option", "(see slung plan --help)"]),
    (["analyze", "--swing-threshold", "x", "a.mcap"], ["--swing-threshold"]),
    (["check", "a.yaml", "b.yaml"], ["b.yaml", "(see slung check --help)"]),
    (["simulate"], ["simulate", "Did you mean 'sim'", "(see slung --help)"]),
    (["analyse"], ["analyse", "Did you mean 'analyze'"]),
    (["xyzzy"], ["xyzzy", "(see slung --help)"]),
], ids=["not-a-float", "not-an-int", "missing-value", "unknown-option", "analyze-option",
        "extra-argument", "simulate", "analyse", "unknown-command"])
def test_option_errors_are_one_line(run_slung, tmp_path: Path, args: list[str],
                                    words: list[str]) -> None:
    code, out, err = run_slung(*args, cwd=tmp_path)
    line = one_line_error(code, err)
    for word in words:
        assert word in line, (word, line)
    assert "╭" not in err and "Usage:" not in err
    assert out == ""
    assert _names_in(tmp_path) == []
    if args == ["xyzzy"]:
        assert "Did you mean" not in line


def test_nul_in_a_path_argument(call_slung, tmp_path: Path) -> None:
    """(A real process cannot get a NUL in argv; an embedding program or a test can.)"""
    for args in (["sim", "a\x00b.yaml"], ["plan", "--scenario", "3", "-o", "x\x00.csv"],
                 ["analyze", "run\x00.mcap"]):
        code, out, err = call_slung(*args)
        line = one_line_error(code, err)
        assert "NUL" in line and "\x00" not in err
        assert out == ""


def test_runtime_warnings_never_reach_stderr(call_slung, monkeypatch: pytest.MonkeyPatch,
                                             tmp_path: Path) -> None:
    """numpy's RuntimeWarning inside a command: not printed, with a good run (exit 0, only the
    summary) or with bad input (exit 2, one line)."""
    import numpy as np

    from slungcli.sim import stability

    real = stability.check_hover

    def noisy(mission):
        with np.errstate(all="warn"):
            np.float64(1e308) * 10.0  # overflow: a RuntimeWarning
        warnings.warn("something numeric", RuntimeWarning, stacklevel=1)
        return real(mission)

    monkeypatch.setattr(stability, "check_hover", noisy)
    code, _, err = call_slung("check", "--scenario", "3")
    assert code == 0 and "Warning" not in err and other_stderr_lines(err) == [], err
    code, _, err = call_slung("sim", "--scenario", "3", "--duration", "0.2", "-o",
                              tmp_path / "r.mcap")
    assert code == 0 and len(other_stderr_lines(err)) == 1 and "Warning" not in err, err


def test_log_with_a_non_utf8_attachment(call_slung, tmp_path: Path) -> None:
    """A re-run log whose stored mission is not UTF-8: exit 2 naming the log and attachment."""
    good = tmp_path / "good.mcap"
    assert call_slung("sim", "--scenario", "3", "--duration", "0.2", "-o", good)[0] == 0
    with good.open("rb") as handle:
        record = read_run(handle)
    for name in ("mission.yaml", "mission.json"):
        bad = tmp_path / f"bad-{name}.mcap"
        text = record.mission_yaml if name == "mission.yaml" else record.mission_json
        data = encode_run(record)
        # the attachment's bytes appear once, uncompressed: swap one for an invalid UTF-8 byte
        needle = text.encode()[:40]
        assert data.count(needle) == 1, name
        bad.write_bytes(data.replace(needle, b"\xff" + needle[1:]))
        code, _, err = call_slung("sim", bad, "-o", tmp_path / "x.mcap")
        line = one_line_error(code, err)
        assert str(bad) in line and name in line, line
        assert not (tmp_path / "x.mcap").exists()


# ---------------------------------------------------------------------------------------------
# B.6: SIGTERM and the mode of a replaced file


def _leftovers(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.iterdir() if p.name.endswith(".part"))


def test_sigterm_mid_run_exits_143_and_leaves_no_file(tmp_path: Path) -> None:
    target = tmp_path / "long.mcap"
    target.write_bytes(b"an older log")
    code, err = signal_long_sim(target, signal.SIGTERM)
    assert code == 143, err
    assert "Traceback" not in err
    assert err.strip().splitlines()[-1] == f"slung: interrupted; {target} not written", err
    assert _leftovers(tmp_path) == []
    assert target.read_bytes() == b"an older log"


def test_sigterm_during_the_write_removes_the_part_file(call_slung, tmp_path: Path,
                                                        monkeypatch: pytest.MonkeyPatch) -> None:
    """The handler `main` installs raises Terminated; a SIGTERM while the temporary file is
    being written (here: raised by the real handler from inside the write) leaves nothing."""
    target = tmp_path / "r.mcap"
    real_replace = os.replace

    def replace_then_sigterm(src, dst):
        assert Path(src).name.endswith(".part") and Path(src).exists()
        os.kill(os.getpid(), signal.SIGTERM)  # the handler raises here, before the rename
        real_replace(src, dst)

    monkeypatch.setattr(log_atomic.os, "replace", replace_then_sigterm)
    code, _, err = call_slung("sim", "--scenario", "3", "--duration", "0.2", "-o", target)
    assert code == 143, err
    assert _names_in(tmp_path) == []
    assert signal.getsignal(signal.SIGTERM) is not cli._on_sigterm  # restored after main


def test_replacing_a_file_keeps_its_mode(call_slung, tmp_path: Path) -> None:
    target = tmp_path / "r.mcap"
    target.write_bytes(b"old")
    target.chmod(0o640)
    assert call_slung("sim", "--scenario", "3", "--duration", "0.2", "-o", target)[0] == 0
    assert stat.S_IMODE(target.stat().st_mode) == 0o640
    assert target.read_bytes()[:8] == b"\x89MCAP0\r\n"
    fresh = tmp_path / "new.csv"
    umask = os.umask(0o022)
    try:
        assert call_slung("plan", "--scenario", "3", "-o", fresh)[0] == 0
    finally:
        os.umask(umask)
    assert stat.S_IMODE(fresh.stat().st_mode) == 0o644
