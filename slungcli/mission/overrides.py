"""Dotted-key overrides of a mission (`Mission.with_values`), validated like a file."""

from __future__ import annotations

import dataclasses
import re
from collections.abc import Mapping
from typing import Any

from slungcli.mission.schema import SCHEMA, _join
from slungcli.mission.text import _type_name
from slungcli.mission.types import Mission, MissionError, _plain
from slungcli.mission.validate import mission_from_dict

_DOTTED_KEY = re.compile(r"[A-Za-z_][A-Za-z0-9_]*(?:\[[0-9]+\])*"
                         r"(?:\.[A-Za-z_][A-Za-z0-9_]*(?:\[[0-9]+\])*)*")
_KEY_PART = re.compile(r"([A-Za-z_][A-Za-z0-9_]*)|\[([0-9]+)\]")
WITH_VALUES_SOURCE = " (with values)"


def _key_parts(key: str) -> list[str | int]:
    """'controller.kp[2]' -> ['controller', 'kp', 2]; under `criteria`, the metric name is one
    part: 'criteria.swing.peak_deg.max' -> ['criteria', 'swing.peak_deg', 'max']."""
    parts: list[str | int] = [m.group(1) if m.group(1) is not None else int(m.group(2))
                              for m in _KEY_PART.finditer(key)]
    if parts and parts[0] == "criteria" and len(parts) > 1 and all(
            isinstance(p, str) for p in parts):
        bound = parts[-1] if parts[-1] in ("max", "min") and len(parts) > 2 else None
        metric = ".".join(str(p) for p in (parts[1:-1] if bound else parts[1:]))
        parts = ["criteria", metric, *([bound] if bound else [])]
    return parts


def _set_value(data: dict[str, Any], key: str, value: Any, source: str) -> None:
    if not isinstance(key, str) or not _DOTTED_KEY.fullmatch(key):
        raise MissionError(source, str(key), "not a dotted key (allowed: section.key, "
                           "section.key[i], e.g. vehicle.load_mass_kg or controller.kp[2])")
    parts = _key_parts(key)
    node: Any = data
    where = ""
    for k, part in enumerate(parts):
        last = k == len(parts) - 1
        if isinstance(part, int):
            if not isinstance(node, list):
                raise MissionError(source, key, f"{where} is not a list: [{part}] indexes nothing")
            if part >= len(node):
                raise MissionError(source, key, f"index {part} out of range ({where} has "
                                   f"{len(node)} item{'s' if len(node) != 1 else ''})")
            where += f"[{part}]"
        else:
            if not isinstance(node, dict):
                raise MissionError(source, key, f"{where} is a value, not a section: it has no "
                                   f"key '{part}'")
            section = where
            where = _join(where, part)
            if not last and node.get(part) is None:
                node[part] = _absent_value(section, part, parts[k + 1])
        if last:
            # numpy values (a notebook's usual numbers) as the plain ones a file gives
            node[part] = _plain(value.tolist() if hasattr(value, "tolist") else value)
        else:
            node = node[part]


def _absent_value(section: str, name: str, next_part: str | int) -> Any:
    """What a key the mission leaves out holds when a dotted key reaches through it: its
    default list where an index follows (`environment.wind.mean_mps[0]` in a mission without
    wind: [0, 0, 0]), else an empty section (filled with its defaults by the validator, or
    named as unknown, with the nearest, when it is not one)."""
    key = SCHEMA.get(re.sub(r"\[[0-9]+\]", "[i]", section), {}).get(name)
    if isinstance(next_part, int) and key is not None and isinstance(key.default, tuple):
        return list(key.default)
    return {}


def with_values(mission: Mission, values: Mapping[str, Any]) -> Mission:
    """`Mission.with_values`: the mission with the dotted keys of `values` set, validated."""
    base = mission.source.removesuffix(WITH_VALUES_SOURCE)
    source = base + WITH_VALUES_SOURCE
    if not isinstance(values, Mapping):
        raise MissionError(source, "", f"values must be a mapping of dotted keys to values, "
                           f"got {_type_name(values)}")
    data = mission.given_data()
    for key, value in values.items():
        _set_value(data, key, value, source)
    changed = mission_from_dict(data, source)
    if not values and mission.yaml_text:  # nothing changed: the file as it was
        return dataclasses.replace(changed, yaml_text=mission.yaml_text)
    return dataclasses.replace(changed, yaml_text=changed_yaml(data, values))


def changed_yaml(data: Mapping[str, Any], values: Mapping[str, Any]) -> str:
    """The YAML text of a changed mission (`data`, as given, the changes made): what the log's
    mission.yaml attachment holds, so that a log says what was flown; loading it gives the
    same mission. The original's comments cannot follow the data; a header says where it
    came from and what changed."""
    import yaml

    changes = ", ".join(f"{k} = {_plain(v.tolist() if hasattr(v, 'tolist') else v)!r}"
                        for k, v in values.items())
    # no path in it: the same mission from another folder gives the same log, byte for byte
    header = (f"# the mission file with {changes} (changed by slung; its comments are not kept)"
              if changes else "# the mission (written by slung)")
    header = " ".join(header.splitlines())  # a value with a newline stays one comment line
    body = yaml.safe_dump(_plain(dict(data)), sort_keys=False, allow_unicode=True,
                          default_flow_style=None, width=100)
    return f"{header}\n{body}"
