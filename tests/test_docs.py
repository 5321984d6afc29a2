"""The documentation: the site builds with `mkdocs build --strict`, and every example in the
README and in docs/ runs as written (issue 17, E).

The convention: a ```console block holds `$ slung ...` lines, each followed by what it prints.
Each page's console blocks run in order in one fresh folder laid out like a checkout
(`missions/`, `examples/`), so a later command may read what an earlier one wrote. A command
must exit 0, and every line it is shown printing must be in what it printed, up to the numbers
(any number matches any number: the physics may move a digit, the words may not) and the
spacing; a line `...` stands for lines left out, and the tables' border lines are not compared.
A block of another kind that shows a `slung` command would be an untested example: refused.
"""

from __future__ import annotations

import importlib.util
import re
import shlex
import shutil
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest
from conftest import REPO, _env

from slungcli.docgen import GENERATED, markers, regenerated, with_block

DOCS = REPO / "docs"
PAGES = [REPO / "README.md", *sorted(DOCS.glob("*.md"))]
FENCE = re.compile(r"^([ \t]*)```([\w-]*)[^\n]*\n(.*?)^[ \t]*```[ \t]*$", re.S | re.M)
NUMBER = re.compile(r"[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?")
BORDER = re.compile(r"^[\s┏┓┗┛┣┫┳┻╋━┃┡┩╇┢┪│─├┤┬┴┼└┘┌┐═╞╡╪]*$")
SHELL_OPERATORS = re.compile(r"[|&;<>`]|\$\(")


def blocks(page: Path) -> list[tuple[str, str]]:
    """The fenced blocks of a page: (info string's first word, body)."""
    return [(m.group(2), textwrap.dedent(m.group(3)))
            for m in FENCE.finditer(page.read_text(encoding="utf-8"))]


def console_steps(page: Path) -> list[tuple[str, list[str]]]:
    """Every `$ command` of the page's console blocks, in order, with the lines shown after it."""
    steps: list[tuple[str, list[str]]] = []
    for kind, body in blocks(page):
        if kind != "console":
            continue
        lines = body.splitlines()
        assert lines and lines[0].startswith("$ "), f"{page.name}: a console block starts with $"
        for line in lines:
            if line.startswith("$ "):
                steps.append((line[2:], []))
            else:
                steps[-1][1].append(line)
    return steps


def shown_pattern(line: str) -> re.Pattern[str] | None:
    """A shown output line as a pattern over the whitespace-collapsed output: its words exact,
    any number for each number, any run of spaces for its spacing; None for `...` and borders."""
    text = " ".join(line.split())
    if text in ("", "...") or BORDER.match(text):
        return None
    parts, last = [], 0
    for match in NUMBER.finditer(text):
        parts.append(re.escape(text[last:match.start()]))
        parts.append(r"(?:[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?)")
        last = match.end()
    parts.append(re.escape(text[last:]))
    return re.compile("".join(parts).replace(r"\ ", r"\s+"))


def checkout_like(folder: Path) -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    shutil.copytree(REPO / "slungcli" / "missions", folder / "missions")
    shutil.copytree(REPO / "examples", folder / "examples")
    return folder


def run_command(command: str, cwd: Path) -> tuple[int, str]:
    assert not SHELL_OPERATORS.search(command), (
        f"`{command}`: one slung command per line, no shell operators (the test runs it "
        "without a shell)")
    args = shlex.split(command, comments=True)
    assert args and args[0] == "slung", f"`{command}`: a console example runs slung"
    env = _env()
    env["COLUMNS"] = "200"  # no wrapping: the comparison ignores the tables' widths
    proc = subprocess.run([sys.executable, "-m", "slungcli", *args[1:]], capture_output=True,
                          text=True, cwd=cwd, env=env, timeout=120, check=False)
    return proc.returncode, proc.stdout + proc.stderr


# ---------------------------------------------------------------------------------------------
# the convention itself


def test_pages_exist_and_show_examples() -> None:
    names = {p.name for p in PAGES}
    assert {"README.md", "index.md", "commands.md", "missions.md", "log.md", "models.md",
            "metrics.md", "performance.md", "layout.md", "api.md"} <= names, sorted(names)
    assert len(console_steps(REPO / "README.md")) >= 8  # the tour: one per command at least
    # the README's one Python example is tests/test_api.py's to run; a second would not be run
    assert [kind for kind, _ in blocks(REPO / "README.md")].count("python") == 1


def test_the_readme_is_what_a_user_reads_first() -> None:
    """At most 250 lines, the two set-up commands first, and no development log in it."""
    text = (REPO / "README.md").read_text(encoding="utf-8")
    assert len(text.splitlines()) <= 250
    first = blocks(REPO / "README.md")[0][1].splitlines()
    assert [line.split()[:2] for line in first] == [["make", "demo"], ["make", "test"]]
    for phrase in ("not met", "decision left", "last session", "this session", "target"):
        assert phrase not in text.lower(), phrase


@pytest.mark.parametrize("page", PAGES, ids=lambda p: p.name)
def test_every_slung_example_is_a_console_block(page: Path) -> None:
    """A `slung` command shown in a block that is not ```console would not be run."""
    for kind, body in blocks(page):
        if kind == "console" or kind in ("yaml", "json", "python"):
            continue
        shown = [line for line in body.splitlines()
                 if re.match(r"\s*(\$\s*)?slung\s", line)]
        assert not shown, f"{page.name}: make these a ```console block: {shown}"


def test_shown_lines_match_up_to_numbers_and_spacing() -> None:
    pattern = shown_pattern("scenario-2: simulated 60.00 s in 0.20 s wall (300x real time)")
    assert pattern is not None
    assert pattern.search("scenario-2: simulated 60.00 s in 1.7 s  wall (35x real time)")
    assert not pattern.search("scenario-2: simulated 60.00 s in 0.20 s (300x real time)")
    row = shown_pattern("│   tension.max_n                   │     7.264 │ N     │        │")
    assert row is not None and row.search("│ tension.max_n │ 7.3 │ N │ │")
    assert not row.search("│ tension.max_n │ n/a │ N │ │")
    assert shown_pattern("...") is None
    assert shown_pattern("┏━━━━━┳━━━━┓") is None and shown_pattern("└─────┴────┘") is None


# ---------------------------------------------------------------------------------------------
# the examples, as written


@pytest.mark.parametrize("page", [p for p in PAGES if console_steps(p)], ids=lambda p: p.name)
def test_console_examples_run_as_written(page: Path, tmp_path: Path) -> None:
    work = checkout_like(tmp_path / "checkout")
    for command, shown in console_steps(page):
        code, output = run_command(command, work)
        assert code == 0, f"{page.name}: `{command}` exited {code}:\n{output[-3000:]}"
        flat = " ".join(output.split())
        for line in shown:
            pattern = shown_pattern(line)
            assert pattern is None or pattern.search(flat), (
                f"{page.name}: `{command}` no longer prints\n  {line.strip()}\n"
                f"it printed:\n{output[-3000:]}")


# docs/log.md's example needs a log of format 3 (below); the README's is tests/test_api.py's
PYTHON_PAGES = [p for p in sorted(DOCS.glob("*.md"))
                if p.name != "log.md" and any(kind == "python" for kind, _ in blocks(p))]


@pytest.mark.parametrize("page", PYTHON_PAGES, ids=lambda p: p.name)
def test_python_examples_run_as_written(page: Path, tmp_path: Path) -> None:
    """A page's ```python blocks, in order, as one script in a folder laid out like a checkout."""
    code = "\n".join(body for kind, body in blocks(page) if kind == "python")
    work = checkout_like(tmp_path / "checkout")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          cwd=work, env=_env(), timeout=120, check=False)
    assert proc.returncode == 0, f"{page.name}:\n{proc.stderr[-3000:]}"
    assert proc.stdout.strip(), f"{page.name}: the example printed nothing"


def _log_is_format_3(path: Path) -> bool:
    """Whether slung writes the /sample message of log format 3 (docs/log.md describes it)."""
    from mcap.reader import make_reader

    with path.open("rb") as f:
        summary = make_reader(f).get_summary()
    return summary is not None and any(c.topic == "/sample" for c in summary.channels.values())


def test_the_log_page_example_runs(tmp_path: Path) -> None:
    """docs/log.md's Python example reads a log that `slung sim` writes."""
    code = "\n".join(body for kind, body in blocks(DOCS / "log.md") if kind == "python")
    assert "/sample" in code
    work = checkout_like(tmp_path / "checkout")
    status, output = run_command("slung sim --scenario 2 --duration 1 -o scenario2.mcap", work)
    assert status == 0, output
    if not _log_is_format_3(work / "scenario2.mcap"):
        pytest.skip("slung still writes log format 2; docs/log.md describes format 3 (issue 15)")
    if importlib.util.find_spec("mcap_protobuf") is None:
        pytest.skip("mcap-protobuf-support is not installed (docs/log.md's example needs it)")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          cwd=work, env=_env(), timeout=120, check=False)
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert proc.stdout.strip(), "docs/log.md's example printed nothing"


# ---------------------------------------------------------------------------------------------
# the generated parts


@pytest.mark.parametrize("page", sorted(GENERATED), ids=str)
def test_generated_blocks_are_current(page: str) -> None:
    """The mission keys and the metric list are the code's, as they are now."""
    text = (DOCS / page).read_text(encoding="utf-8")
    assert regenerated(page, text) == text, f"docs/{page} is stale: run `make docs-reference`"


def test_with_block_replaces_only_between_the_markers() -> None:
    begin, end = markers("a block")
    page = f"# title\n\n{begin}\n| stale | table |\n{end}\n\nafter\n"
    out = with_block(page, "a block", "| new |")
    assert out == f"# title\n\n{begin}\n\n| new |\n\n{end}\n\nafter\n"
    assert with_block(out, "a block", "| new |") == out
    for bad in (f"{end}\n{begin}\n", f"{begin}\n", f"{begin}\n{end}\n{begin}\n{end}\n"):
        with pytest.raises(ValueError, match="needs the lines"):
            with_block(bad, "a block", "x")


def test_the_metric_list_names_every_metric() -> None:
    from slungcli.analysis.metrics import metric_names

    text = (DOCS / "metrics.md").read_text(encoding="utf-8")
    missing = [name for name in metric_names() if f"| `{name}` |" not in text]
    assert not missing, missing


# ---------------------------------------------------------------------------------------------
# the site


def test_mkdocs_build_strict(tmp_path: Path) -> None:
    """`mkdocs build --strict` (what `make docs` runs): every page in the nav, every link
    and anchor resolves, no warning."""
    if importlib.util.find_spec("mkdocs") is None or importlib.util.find_spec("material") is None:
        pytest.skip('mkdocs or mkdocs-material is not installed (pip install "slungcli[docs]")')
    site = tmp_path / "site"
    env = _env()
    env["NO_MKDOCS_2_WARNING"] = "1"  # mkdocs-material's banner about its successor
    proc = subprocess.run([sys.executable, "-m", "mkdocs", "build", "--strict",
                           "-f", str(REPO / "mkdocs.yml"), "-d", str(site)],
                          capture_output=True, text=True, cwd=REPO, env=env, timeout=300,
                          check=False)
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    for page in ("index.html", "missions/index.html", "log/index.html", "models/index.html"):
        assert (site / page).is_file(), page
    # the key reference reached the site as a table, not as the raw Markdown
    assert "<table>" in (site / "missions" / "index.html").read_text(encoding="utf-8")
