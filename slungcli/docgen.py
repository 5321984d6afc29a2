"""The generated parts of the documentation pages in docs/ (issue 17, E).

The mission key reference (docs/missions.md, from the schema: `slung mission --schema`), the
metric list (docs/metrics.md, from the registry: `slung analyze --list-metrics`) and the log's
field table (docs/log.md, from slungcli/log/fields.py: `slung export --fields`) are written
from the code, never by hand, between two marker lines (HTML comments, which MkDocs does not
show). `make docs-reference` rewrites them; tests/test_docs.py fails when a page is stale.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path


def _mission_reference() -> str:
    from slungcli.mission.reference_doc import schema_reference

    return schema_reference()


def _metric_reference() -> str:
    from slungcli.analysis.metrics import metric_info, metric_names

    lines = ["| metric | unit | heading | meaning | n/a when |", "|---|---|---|---|---|"]
    for name in metric_names():
        info = metric_info(name)
        assert info is not None  # metric_names() lists only registered names
        unit = info.unit or ""
        cells = (f"`{name}`", unit, info.heading, info.description, info.undefined_when)
        lines.append("| " + " | ".join(cell.replace("|", "\\|") for cell in cells) + " |")
    return "\n".join(lines)


def _field_table() -> str:
    from slungcli.log.export import markdown_field_table

    return markdown_field_table().rstrip("\n")


# page (in docs/) -> (the block's name in its markers, the function that writes the block)
GENERATED: dict[str, tuple[str, Callable[[], str]]] = {
    "missions.md": ("mission reference", _mission_reference),
    "metrics.md": ("metric list", _metric_reference),
    "log.md": ("field table", _field_table),
}


def markers(block: str) -> tuple[str, str]:
    """The two marker lines around a generated block."""
    return (f"<!-- generated: {block} (make docs-reference), begin -->",
            f"<!-- generated: {block}, end -->")


def with_block(text: str, block: str, body: str) -> str:
    """`text` with the part between `block`'s markers replaced by `body`; ValueError when the
    markers are missing, repeated or out of order."""
    begin_mark, end_mark = markers(block)
    begin, end = text.find(begin_mark), text.find(end_mark)
    if begin < 0 or end < begin or text.count(begin_mark) != 1 or text.count(end_mark) != 1:
        raise ValueError(f"the page needs the lines {begin_mark!r} and {end_mark!r}, once each, "
                         "in that order")
    return f"{text[:begin + len(begin_mark)]}\n\n{body}\n\n{text[end:]}"


def regenerated(page: str, text: str) -> str:
    """The page `page` (its file name in docs/) with its generated block current."""
    block, make = GENERATED[page]
    return with_block(text, block, make())


def write_pages(docs_dir: str | Path = "docs") -> list[Path]:
    """Rewrite every generated block under `docs_dir`; the pages that changed."""
    changed = []
    for page in GENERATED:
        path = Path(docs_dir) / page
        text = path.read_text(encoding="utf-8")
        new = regenerated(page, text)
        if new != text:
            path.write_text(new, encoding="utf-8")
            changed.append(path)
    return changed
