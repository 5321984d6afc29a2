"""The mission-file reference of `slung mission --schema` and docs/missions.md, from the schema."""

from __future__ import annotations

from typing import Any

from slungcli.mission.checks import OTHER_CHECKS, WARNINGS
from slungcli.mission.schema import FILE_CHECKS, REQUIRED_BY_KIND, SCHEMA, _join


def schema_reference() -> str:
    """The mission-file reference as Markdown, for `slung mission --schema` and docs/missions.md."""
    lines = ["| key | type | meaning, unit | default | allowed |", "|---|---|---|---|---|"]
    for section, keys in SCHEMA.items():
        for name, key in keys.items():
            if key.required:
                default = "required"
            elif key.default is not None:
                default = f"`{_fmt_default(key.default)}`"
            else:
                default = "optional"
            lines.append(f"| `{_join(section, name)}` | {key.kind} | {key.doc} | {default} | "
                         f"{key.rule_text()} |")
    lines.append("")
    lines.append("A reference of kind " + "; ".join(
        f"`{k}` needs {', '.join(f'`{n}`' for n in v)}" for k, v in REQUIRED_BY_KIND.items())
        + ".")
    lines.append("")
    lines.append("Other checks:")
    lines.append("")
    lines += [f"- {text}" for text in FILE_CHECKS]
    lines += [f"- {text}" for text, _ in OTHER_CHECKS]
    lines.append("")
    lines.append("Warnings (the mission loads; the commands say so):")
    lines.append("")
    lines += [f"- {text}" for text, _ in WARNINGS]
    return "\n".join(lines)


def _fmt_default(value: Any) -> str:
    if isinstance(value, tuple):
        return "[" + ", ".join(f"{v:g}" for v in value) + "]"
    if isinstance(value, bool):
        return str(value).lower()
    if value == "":
        return '""'
    return str(value)
