"""The hostile-input suite (issue 16): every command against a generated corpus of bad missions,
sweep files, logs, options, output paths and special files, asserting the contract

  exit 2, one line on stderr (`slung: error: ...`), in under a second, no file changed but the
  named output (here: none, since the command fails), no partial (`.part`, `.partial`) file.

Logs are made by `slung sim` and broken by truncation and byte flips (whatever their encoding:
nothing here reads a log's bytes); a flipped log the reader cannot tell from a good one (a flip
in a sample's value) must give what the good log gives, never a crash. Full disks are a
file-size limit (RLIMIT_FSIZE): root passes every permission check. The commands run in this
process (the real `slungcli.cli.main`), so that a case costs its own time, not an interpreter's
start; the whole suite takes well under 60 s.
"""

from __future__ import annotations

import contextlib
import io
import os
import random
import resource
import signal
import stat
import sys
import time
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import pytest
import yaml

from slungcli.mission.files import SCENARIO_DIR

BUDGET_S = 1.0  # per case
SWEEP_OF = "mission: {mission}\nmethod: grid\nmode: check\nvary:\n  controller.alpha: " \
           "{{values: [900, 1000]}}\n"
GOOD_SWEEP = SWEEP_OF.format(mission="good.yaml")


@dataclass
class Result:
    code: int
    out: str
    err: str
    seconds: float


def run_cli(*args: object, fsize: int | None = None) -> Result:
    """`slung ARGS` through the real entry point, in this process; `fsize`: no file may grow past
    that many bytes while it runs (a full disk)."""
    from slungcli.cli import main

    out, err = io.StringIO(), io.StringIO()
    argv = sys.argv
    sys.argv = ["slung", *map(str, args)]
    limits = resource.getrlimit(resource.RLIMIT_FSIZE)
    old_xfsz = signal.getsignal(signal.SIGXFSZ)
    if fsize is not None:
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)  # EFBIG, not death by the signal
        resource.setrlimit(resource.RLIMIT_FSIZE, (fsize, limits[1]))
    start = time.perf_counter()
    try:
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            try:
                main()
                code = 0
            except SystemExit as exc:
                code = 0 if exc.code is None else int(exc.code)
    finally:
        seconds = time.perf_counter() - start
        if fsize is not None:
            resource.setrlimit(resource.RLIMIT_FSIZE, limits)
            signal.signal(signal.SIGXFSZ, old_xfsz)
        sys.argv = argv
    return Result(code, out.getvalue(), err.getvalue(), seconds)


def snapshot(*folders: Path) -> dict[str, tuple]:
    """Every entry under the folders: its kind, size, inode and modification time (a rewrite in
    place changes the time, an atomic replace the inode), a symlink's target."""
    seen: dict[str, tuple] = {}
    for folder in folders:
        for path in folder.rglob("*"):
            st = path.lstat()
            seen[str(path)] = (os.readlink(path),) if path.is_symlink() else \
                (stat.S_IFMT(st.st_mode), st.st_size, st.st_ino, st.st_mtime_ns)
    return seen


# ---------------------------------------------------------------------------------------------
# The corpus


@pytest.fixture(scope="module")
def corpus(tmp_path_factory) -> Path:
    """Inputs every case reads (none may change): missions, sweep files, logs, criteria."""
    root = tmp_path_factory.mktemp("corpus")
    good = yaml.safe_load((SCENARIO_DIR / "scenario2.yaml").read_text())
    good["sim"]["duration_s"] = 0.5
    (root / "good.yaml").write_text(yaml.safe_dump(good))
    (root / "good-sweep.yaml").write_text(GOOD_SWEEP)
    for name, text in bad_missions(good).items():
        path = root / "missions" / name
        path.parent.mkdir(exist_ok=True)
        if isinstance(text, bytes):
            path.write_bytes(text)
        else:
            path.write_text(text)
    (root / "missions" / "a-folder.yaml").mkdir()
    os.mkfifo(root / "missions" / "a-fifo.yaml")
    (root / "missions" / "dev-zero.yaml").symlink_to("/dev/zero")
    for path in sorted((root / "missions").iterdir()):
        (root / "sweeps").mkdir(exist_ok=True)
        (root / "sweeps" / path.name).write_text(SWEEP_OF.format(mission=path))
    for name, text in bad_sweeps().items():
        (root / "sweeps" / f"bad-{name}.yaml").write_text(text)
    # a log by `slung sim`, and the good commands once (imports, caches: the cases are timed)
    log = root / "r.mcap"
    done = run_cli("sim", root / "good.yaml", "-q", "-o", log)
    assert done.code == 0, done.err
    for args in (("analyze", log), ("plan", root / "good.yaml"), ("check", root / "good.yaml"),
                 ("export", log, "-o", root / "warm.csv"), ("layout", log, "-o", "-"),
                 ("sweep", root / "good-sweep.yaml", "-q", "-j", "1", "-o", root / "warm.csv"),
                 ("mission", "--schema")):
        assert run_cli(*args).code in (0, 1)
    (root / "warm.csv").unlink()
    data = log.read_bytes()
    logs = root / "logs"
    logs.mkdir()
    for cut in sorted({0, 1, 7, 8, 64, 1000, len(data) // 3, len(data) // 2, len(data) - 100,
                       len(data) - 1}):
        (logs / f"cut-{cut}.mcap").write_bytes(data[:cut])
    rng = random.Random(16)
    for k in range(10):
        flipped = bytearray(data)
        at = rng.randrange(len(flipped))
        flipped[at] ^= 1 << rng.randrange(8)
        (logs / f"flip-{k}-{at}.mcap").write_bytes(bytes(flipped))
    (logs / "zeros.mcap").write_bytes(bytes(1 << 20))
    (logs / "text.mcap").write_text("name: not a log\n")
    (logs / "dev-zero.mcap").symlink_to("/dev/zero")
    (logs / "folder.mcap").mkdir()
    os.mkfifo(logs / "fifo.mcap")
    crit = root / "criteria"
    crit.mkdir()
    for name, text in {"dup": "swing.peak_deg: {max: 1}\nswing.peak_deg: {max: 90}\n",
                       "nan": "swing.peak_deg: {max: .nan}\n",
                       "unknown": "no.such_metric: {max: 1}\n",
                       "minmax": "swing.peak_deg: {min: 5, max: 1}\n",
                       "list": "- 1\n- 2\n", "binary": "\x00\x01\x02",
                       "bomb": _bomb()}.items():
        (crit / f"{name}.yaml").write_text(text)
    os.mkfifo(crit / "fifo.yaml")
    (crit / "folder.yaml").mkdir()
    (root / "a-file").write_text("a file, not a folder\n")
    return root


def _bomb() -> str:
    lines = ["a0: &a0 [x, x, x, x, x, x, x, x, x, x]"]
    lines += [f"a{k}: &a{k} [{', '.join([f'*a{k - 1}'] * 10)}]" for k in range(1, 9)]
    return "\n".join(lines) + "\n"


NUMERIC = (("vehicle", "quad_mass_kg"), ("vehicle", "load_mass_kg"),
           ("vehicle", "cable_length_m"), ("sim", "dt_s"), ("sim", "duration_s"),
           ("sim", "log_rate_hz"))
NUMERIC_KEYS = tuple(f"{key}-" for _, key in NUMERIC)


def bad_missions(good: dict) -> dict[str, str | bytes]:
    out: dict[str, str | bytes] = {}
    text = yaml.safe_dump(good)
    for section, key in NUMERIC:
        for label, value in (("nan", ".nan"), ("inf", ".inf"), ("-inf", "-.inf"), ("neg", "-1"),
                             ("text", "abc"), ("list", "[1]"), ("bool", "true"),
                             ("huge", "1e308"), ("zero", "0")):
            if key == "duration_s" and label == "huge":
                continue
            changed = yaml.safe_load(text)
            changed[section][key] = yaml.safe_load(value)
            out[f"{key}-{label}.yaml"] = yaml.safe_dump(changed)
    out["bomb.yaml"] = _bomb()
    out["recursive.yaml"] = "a: &a [*a]\n"
    out["python-tag.yaml"] = "!!python/object/apply:os.system ['echo pwned']\n"
    out["deep.yaml"] = "[" * 1000 + "]" * 1000 + "\n"
    out["bigint.yaml"] = text.replace("quad_mass_kg: 1.0", "quad_mass_kg: " + "9" * 5000)
    out["duplicate.yaml"] = text + "name: again\n"
    out["unknown-key.yaml"] = text + "no_such_key: 1\n"
    out["binary.yaml"] = bytes(range(256))
    out["nul.yaml"] = text.encode() + b"\x00"
    out["latin1.yaml"] = text.encode() + b"# \xe9\n"
    out["empty.yaml"] = ""
    out["list.yaml"] = "- 1\n- 2\n"
    out["too-big.yaml"] = text + "#" * (2 << 20) + "\n"
    out["no-reference.yaml"] = yaml.safe_dump({k: v for k, v in good.items()
                                               if k != "reference"})
    return out


def bad_sweeps() -> dict[str, str]:
    return {
        "no-mission": "method: grid\nvary: {controller.alpha: {values: [1]}}\n",
        "both": "scenario: 3\nmission: good.yaml\nmethod: grid\n"
                "vary: {controller.alpha: {values: [1]}}\n",
        "unknown-method": "scenario: 3\nmethod: magic\nvary: {controller.alpha: {values: [1]}}\n",
        "unknown-key": "scenario: 3\nmethod: grid\nvary: {no.such: {values: [1]}}\n",
        "runs-huge": "scenario: 3\nmethod: monte-carlo\nruns: 1e300\n"
                     "vary: {controller.alpha: {normal: [20, 1]}}\n",
        "nan-range": "scenario: 3\nmethod: grid\nvary: {controller.alpha: {range: [.nan, 2, 3]}}\n",
        "dup": "scenario: 3\nscenario: 2\nmethod: grid\nvary: {controller.alpha: {values: [1]}}\n",
        "bomb": _bomb(),
        "require-2": "scenario: 3\nmethod: grid\nmode: check\nvary: {controller.alpha: "
                     "{values: [20]}}\nrequire: {pass_rate: 2}\n",
    }


# ---------------------------------------------------------------------------------------------
# The cases: (id, args, fsize); "{out}" in an argument is the case's own folder


def _mission_cases(corpus_names: list[str]) -> Iterator[tuple[str, tuple, int | None]]:
    """Each broken file against every command that loads a mission; a key's bad values (which
    the same validator refuses for every command) against `mission` and one other in turn."""
    for k, name in enumerate(corpus_names):
        m = f"{{corpus}}/missions/{name}"
        commands = {
            "mission": ("mission", m),
            "plan": ("plan", m, "-o", "{out}/p.csv"),
            "check": ("check", m, "--json"),
            "sim": ("sim", m, "-q", "-o", "{out}/r.mcap"),
            "sweep": ("sweep", f"{{corpus}}/sweeps/{name}", "-q", "-o", "{out}/r.csv"),
        }
        if name.startswith(NUMERIC_KEYS):
            others = ["plan", "check", "sim", "sweep"]
            commands = {c: commands[c] for c in ("mission", others[k % 4])}
        for command, args in commands.items():
            yield f"{command}-{name}", args, None


MISSION_NAMES = sorted([*bad_missions(yaml.safe_load((SCENARIO_DIR / "scenario2.yaml")
                                                     .read_text())),
                        "a-folder.yaml", "a-fifo.yaml", "dev-zero.yaml", "missing.yaml"])
LOG_NAMES = ["cut-0", "cut-1", "cut-7", "cut-8", "cut-64", "cut-1000", "cut-third", "cut-half",
             "cut-end-100", "cut-end-1", "zeros", "text", "dev-zero", "folder", "fifo",
             "missing"]


def _log_cases() -> Iterator[tuple[str, tuple, int | None]]:
    for name in LOG_NAMES:
        log = f"{{logs}}/{name}"
        yield f"analyze-{name}", ("analyze", log, "--json", "{out}/a.json"), None
        yield f"export-{name}", ("export", log, "-o", "{out}/e.csv"), None
        yield f"layout-{name}", ("layout", log, "-o", "{out}/l.json"), None
        yield f"sim-{name}", ("sim", log, "-q", "-o", "{out}/s.mcap"), None


OPTION_CASES = [
    ("sim-duration-nan", ("sim", "{corpus}/good.yaml", "--duration", "nan", "-o", "{out}/r.mcap")),
    ("sim-duration-neg", ("sim", "{corpus}/good.yaml", "--duration", "-1", "-o", "{out}/r.mcap")),
    ("sim-duration-inf", ("sim", "{corpus}/good.yaml", "--duration", "inf", "-o", "{out}/r.mcap")),
    ("sim-dt-zero", ("sim", "{corpus}/good.yaml", "--dt", "0", "-o", "{out}/r.mcap")),
    ("sim-dt-text", ("sim", "{corpus}/good.yaml", "--dt", "fast", "-o", "{out}/r.mcap")),
    ("sim-rate-odd", ("sim", "{corpus}/good.yaml", "--log-rate", "70", "-o", "{out}/r.mcap")),
    ("sim-integrator", ("sim", "{corpus}/good.yaml", "--integrator", "euler", "-o",
                        "{out}/r.mcap")),
    ("sim-both", ("sim", "{corpus}/good.yaml", "--scenario", "2", "-o", "{out}/r.mcap")),
    ("sim-scenario-9", ("sim", "--scenario", "9", "-o", "{out}/r.mcap")),
    ("sim-speed-no-live", ("sim", "{corpus}/good.yaml", "--speed", "2", "-o", "{out}/r.mcap")),
    ("plan-rate-zero", ("plan", "{corpus}/good.yaml", "--rate", "0")),
    ("plan-rate-inf", ("plan", "{corpus}/good.yaml", "--rate", "inf")),
    ("plan-suffix", ("plan", "{corpus}/good.yaml", "-o", "{out}/p.txt")),
    ("analyze-from-neg", ("analyze", "{corpus}/r.mcap", "--from", "-1")),
    ("analyze-from-after-to", ("analyze", "{corpus}/r.mcap", "--from", "0.4", "--to", "0.1")),
    ("analyze-max-unknown", ("analyze", "{corpus}/r.mcap", "--max", "no.such=1")),
    ("analyze-max-text", ("analyze", "{corpus}/r.mcap", "--max", "swing.peak_deg=abc")),
    ("analyze-max-nan", ("analyze", "{corpus}/r.mcap", "--max", "swing.peak_deg=nan")),
    ("analyze-window-zero", ("analyze", "{corpus}/r.mcap", "--residual-window", "0")),
    ("analyze-junit-suffix", ("analyze", "{corpus}/r.mcap", "--junit", "{out}/j.txt")),
    ("analyze-nothing", ("analyze",)),
    ("export-topics-empty", ("export", "{corpus}/r.mcap", "--topics", ",", "-o", "{out}/e.csv")),
    ("export-suffix", ("export", "{corpus}/r.mcap", "-o", "{out}/e.txt")),
    ("layout-suffix", ("layout", "-o", "{out}/l.txt")),
    ("sweep-j-zero", ("sweep", "{corpus}/good-sweep.yaml", "-j", "0", "-o", "{out}/r.csv")),
    ("sweep-run-neg", ("sweep", "{corpus}/good-sweep.yaml", "--run", "-1", "-o", "{out}/r.mcap")),
    ("sweep-run-big", ("sweep", "{corpus}/good-sweep.yaml", "--run", "99", "-o", "{out}/r.mcap")),
    ("sweep-suffix", ("sweep", "{corpus}/good-sweep.yaml", "-o", "{out}/r.txt")),
    ("sweep-logs-check", ("sweep", "{corpus}/good-sweep.yaml", "--logs", "{out}/logs", "-o",
                          "{out}/r.csv")),
    ("unknown-command", ("simulate", "{corpus}/good.yaml")),
    ("unknown-option", ("plan", "{corpus}/good.yaml", "--frobnicate")),
    ("nul-argument", ("plan", "{corpus}/good\x00.yaml")),
] + [(f"analyze-criteria-{name}", ("analyze", "{corpus}/r.mcap", "--criteria",
                                   f"{{corpus}}/criteria/{name}.yaml"))
     for name in ("dup", "nan", "unknown", "minmax", "list", "binary", "bomb", "fifo", "folder",
                  "missing")] + [
    (f"sweep-{name}", ("sweep", f"{{corpus}}/sweeps/bad-{name}.yaml", "-o", "{out}/r.csv"))
    for name in bad_sweeps()]

# Outputs: each command's output named as a folder, past PATH_MAX / NAME_MAX, an input, in a
# folder that does not exist or is a file, a link to /dev/full, on a full disk
LONG = "/".join(["d" * 200] * 25)
WRITERS = [
    ("sim", ("sim", "{corpus}/good.yaml", "-q", "-o"), "r.mcap", "{corpus}/good.yaml"),
    ("plan-o", ("plan", "{corpus}/good.yaml", "-o"), "p.csv", "{corpus}/good.yaml"),
    ("plan-plot", ("plan", "{corpus}/good.yaml", "--plot"), "p.png", "{corpus}/good.yaml"),
    ("analyze-json", ("analyze", "{corpus}/r.mcap", "--json"), "a.json", "{corpus}/r.mcap"),
    ("analyze-junit", ("analyze", "{corpus}/r.mcap", "--junit"), "a.xml", None),
    ("analyze-plots", ("analyze", "{corpus}/r.mcap", "--plots"), "figs", None),
    ("layout", ("layout", "{corpus}/r.mcap", "-o"), "l.json", None),
    ("export", ("export", "{corpus}/r.mcap", "-o"), "e.csv", None),
    ("sweep-o", ("sweep", "{corpus}/good-sweep.yaml", "-q", "-j", "1", "-o"), "r.csv", None),
    ("sweep-json", ("sweep", "{corpus}/good-sweep.yaml", "-q", "-j", "1", "-o", "{out}/r.csv",
                    "--json"), "s.json", "{corpus}/good-sweep.yaml"),
    ("sweep-junit", ("sweep", "{corpus}/good-sweep.yaml", "-q", "-j", "1", "-o", "{out}/r.csv",
                     "--junit"), "s.xml", "{corpus}/good.yaml"),
    ("sweep-plots", ("sweep", "{corpus}/good-sweep.yaml", "-q", "-j", "1", "-o", "{out}/r.csv",
                     "--plots"), "figs", None),
]


def _output_cases() -> Iterator[tuple[str, tuple, int | None]]:
    for name, args, file, an_input in WRITERS:
        folder_output = "." not in file
        yield f"{name}-too-long", (*args, f"{{out}}/{LONG}/{file}"), None
        yield f"{name}-name-too-long", (*args, "{out}/" + "n" * 300 + file), None
        yield f"{name}-under-a-file", (*args, f"{{corpus}}/a-file/{file}"), None
        yield f"{name}-full-disk", (*args, f"{{out}}/{file}"), 0
        if not folder_output:
            yield f"{name}-a-folder", (*args, "{out}/folder"), None
            yield f"{name}-missing-folder", (*args, f"{{out}}/no/such/{file}"), None
            if name not in ("sim", "sweep-o"):  # written in place: the device refuses
                yield f"{name}-dev-full", (*args, "{out}/full-link"), None
        if an_input is not None:
            yield f"{name}-onto-its-input", (*args, an_input), None


CASES = [*_mission_cases(MISSION_NAMES), *_log_cases(),
         *((name, args, None) for name, args in OPTION_CASES), *_output_cases()]


def _expand(arg: object, corpus: Path, out: Path) -> str:
    logs = corpus / "logs"
    text = str(arg).replace("{corpus}", str(corpus)).replace("{out}", str(out))
    if text.startswith("{logs}/"):
        name = text.removeprefix("{logs}/")
        data_len = (corpus / "r.mcap").stat().st_size
        cuts = {"cut-third": data_len // 3, "cut-half": data_len // 2,
                "cut-end-100": data_len - 100, "cut-end-1": data_len - 1}
        if name in cuts:
            name = f"cut-{cuts[name]}"
        text = str(logs / f"{name}.mcap")
    return text


@pytest.mark.parametrize(("args", "fsize"), [pytest.param(a, f, id=i) for i, a, f in CASES])
def test_hostile_input(corpus: Path, tmp_path: Path, args: tuple, fsize: int | None) -> None:
    out = tmp_path / "out"
    out.mkdir()
    (out / "folder").mkdir()
    (out / "full-link").symlink_to("/dev/full")
    argv = [_expand(a, corpus, out) for a in args]
    before = snapshot(corpus, out)
    done = run_cli(*argv, fsize=fsize)
    lines = done.err.strip().splitlines()
    assert done.code == 2, (argv, done.code, done.err)
    assert len(lines) == 1 and lines[0].startswith("slung: error: "), done.err
    assert "Traceback" not in done.err
    assert done.seconds < BUDGET_S, done.seconds
    partial = [p for p in tmp_path.rglob("*") if p.name.endswith((".part", ".partial"))]
    if fsize is None and argv[0] == "sweep" and str(out / "full-link") in argv:
        # a device that fails the write at the end (nothing tells /dev/full from /dev/null
        # before): the runs are done, their rows kept for --resume, and the line says so
        assert partial == [out / "r.csv.partial"] and "kept in" in lines[0], lines
        partial[0].unlink()
        partial = []
    assert snapshot(corpus, out) == before  # nothing written, nothing removed
    assert not partial


@pytest.mark.parametrize("command", ["analyze", "export", "layout", "sim"])
def test_flipped_logs_are_refused_or_read_as_the_good_one(corpus: Path, tmp_path: Path,
                                                          command: str) -> None:
    """A flip the reader detects: exit 2, one line. One it cannot (in a sample's value, where the
    encoding has no checksum): the good log's exit code, never a crash or a partial file."""
    outputs = {"analyze": ("--json", "a.json"), "export": ("-o", "e.csv"),
               "layout": ("-o", "l.json"), "sim": ("-q", "-o", "s.mcap")}[command]
    *flags, name = outputs
    expected = run_cli(command, corpus / "r.mcap", *flags, tmp_path / f"good-{name}").code
    for log in sorted((corpus / "logs").glob("flip-*.mcap")):
        before = snapshot(corpus)
        done = run_cli(command, log, *flags, tmp_path / name)
        assert "Traceback" not in done.err and "internal error" not in done.err, done.err
        if done.code == 2:
            assert len(done.err.strip().splitlines()) == 1, done.err
            assert not (tmp_path / name).exists()
        else:
            assert done.code == expected, (log.name, done.err)
        assert done.seconds < 5 * BUDGET_S
        assert snapshot(corpus) == before
        assert not [p for p in tmp_path.rglob("*") if p.name.endswith((".part", ".partial"))]
        (tmp_path / name).unlink(missing_ok=True)
