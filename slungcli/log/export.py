"""Log export: a run's samples as one table, one row per sample, its columns made from the field
table (`fields.py`).

Columns (name -> numpy array, in order): `time_s` (simulated time: the messages' log time minus
`schemas.EPOCH_NS`, in whole nanoseconds), then each field's columns as its message path under
`/sample` (`load.position.x`, `quad.orientation.w`, `cable.tension_n`, `motors.speed_radps[0]`),
and `reference.phase` (a string) after the reference's acceleration. Numbers are the log's
float64, exactly (the CSV writes `repr`, which round-trips); booleans are bool columns.
"""

from __future__ import annotations

import io
import os
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, BinaryIO

import numpy as np

from slungcli.log.fields import PARTS, PHASE_FIELD, fields_of
from slungcli.log.schemas import LogError

if TYPE_CHECKING:
    from slungcli.log.record import RunRecord

TIME_COLUMN = "time_s"


def shown(text: str, limit: int = 80) -> str:
    """`text` for a one-line message: control characters escaped, cut at `limit`."""
    text = text.encode("unicode_escape", "backslashreplace").decode("ascii")
    return text if len(text) <= limit else text[: limit - 3] + "..."


def record_columns(record: RunRecord, parts: Sequence[str] | None = None
                   ) -> dict[str, np.ndarray]:
    """The columns of a run (`parts`: of `fields.PARTS`, default all the run has)."""
    from slungcli.log.record import features_of

    wanted = list(PARTS) if parts is None else list(parts)
    out: dict[str, np.ndarray] = {TIME_COLUMN: np.asarray(record.time_s)}
    for f in fields_of(features_of(record)):
        if f.part not in wanted:
            continue
        value = np.asarray(getattr(record, f.attr))
        if value.shape[0] != record.n_samples:
            continue  # a format-1 log's missing extremes
        block = value.reshape(value.shape[0], -1)
        for k, name in enumerate(f.columns):
            column = block[:, k]
            out[name] = column != 0.0 if f.kind == "bool" else np.ascontiguousarray(column)
        if f.name == "reference.acceleration":
            names = np.array(record.phase_names, dtype=object)
            out[PHASE_FIELD] = names[np.asarray(record.phase_index, dtype=np.int64)] \
                if record.n_samples else np.zeros(0, dtype=object)
    return out


def export_columns(source: str | os.PathLike | BinaryIO, parts: Sequence[str] | None = None,
                   notes: list[str] | None = None) -> dict[str, np.ndarray]:
    """The samples of the log at `source` (a path or a binary stream) as columns.

    `parts`: the parts of /sample to export (`load`, `cable`, ...; a leading slash is allowed),
    in that order of preference, default all. Raises LogError (one line) for a file that is not
    a complete slung log or an unknown part; `notes` gets a line for a log read slowly."""
    from slungcli.log.reader import read_run

    if isinstance(source, str | os.PathLike):
        with Path(source).open("rb") as handle:
            return export_columns(handle, parts, notes)
    stream = source if source.seekable() else io.BytesIO(source.read())
    wanted = None
    if parts is not None:
        wanted = [p.removeprefix("/") for p in parts]
        unknown = [p for p in wanted if p not in PARTS]
        if unknown:
            raise LogError(f"no part {shown(unknown[0])} in /sample (its parts: "
                           f"{', '.join(PARTS)})")
    record = read_run(stream, topics=["/sample"], notes=notes)
    if wanted is not None:
        from slungcli.log.record import features_of

        present = {f.part for f in fields_of(features_of(record))}
        missing = [p for p in wanted if p not in present]
        if missing:
            raise LogError(f"the log has no part {missing[0]} (the run has no such feature)")
    return record_columns(record, wanted)


def field_table() -> list[dict[str, str]]:
    """The field table as rows (name, unit, kind, feature, description): `slung export
    --fields` and the docs' log section."""
    from slungcli.log.fields import FIELDS, PHASE_DESCRIPTION

    rows = [{"name": f.name, "unit": f.unit, "kind": f.kind, "feature": f.feature or "every run",
             "description": f.description} for f in FIELDS]
    at = next(k for k, r in enumerate(rows) if r["name"] == "reference.acceleration") + 1
    rows.insert(at, {"name": PHASE_FIELD, "unit": "", "kind": "phase",
                     "feature": "every run", "description": PHASE_DESCRIPTION})
    return rows


def markdown_field_table() -> str:
    """The field table as a Markdown table (docs/log.md holds it; a test keeps them equal)."""
    lines = ["| field | unit | kind | feature | description |", "|---|---|---|---|---|"]
    lines += [f"| `{r['name']}` | {r['unit']} | {r['kind']} | {r['feature']} | "
              f"{r['description']} |" for r in field_table()]
    return "\n".join(lines) + "\n"
