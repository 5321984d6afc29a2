"""Reading a log of format 1 or 2 (JSON messages, one topic per part: `/load`, `/cable`, ...):
the plain path, through `mcap`'s reader and `json`, slow but correct. Each field of the table
is the part's topic and the field's name in it (`cable.tension_n` is `/cable`'s `tension_n`);
quaternions were `{x, y, z, w}`, the phase a string, booleans true / false.
"""

from __future__ import annotations

import json
import math
from typing import Any, BinaryIO

import numpy as np

from slungcli.log.fields import FEATURE_FIELDS, FIELDS, Field
from slungcli.log.reader_summary import _attachment, _Summary, _text
from slungcli.log.record import EVENT_LEVELS, Event, RunRecord
from slungcli.log.schemas import EPOCH_NS, LogError

PART_TOPICS = ("/load", "/cable", "/quad", "/control", "/reference")
FEATURE_TOPICS = {"motors": "/motors", "wind": "/wind", "measured": "/measured"}


def _at(log_ns: int) -> str:
    return f"t = {(log_ns - EPOCH_NS) / 1e9:.9g} s"


def _messages(stream: BinaryIO, summary: _Summary, topics: list[str]
              ) -> dict[str, list[tuple[int, Any]]]:
    """Each topic's (log time, decoded JSON) in log-time order."""
    out: dict[str, list[tuple[int, Any]]] = {t: [] for t in topics}
    if summary.messages is not None:
        for topic in topics:
            times, datas = summary.messages.get(topic, ([], []))
            out[topic] = list(zip(times, datas, strict=True))
    else:
        from mcap.reader import make_reader

        stream.seek(0)
        reader = make_reader(stream, validate_crcs=True)
        for _, channel, message in reader.iter_messages(topics=topics, log_time_order=False):
            out[channel.topic].append((message.log_time, message.data))
    decoded = {}
    for topic, items in out.items():
        items.sort(key=lambda item: item[0])
        rows = []
        for log_ns, data in items:
            try:
                rows.append((log_ns, json.loads(data)))
            except ValueError:
                raise LogError(f"{topic}: the message at {_at(log_ns)} is not valid JSON") from None
        decoded[topic] = rows
    return decoded


def _number(value: Any, where: str) -> float:
    if type(value) not in (int, float) or not math.isfinite(value):
        raise LogError(f"{where} is {str(value)[:40]!r}, not a finite number")
    return float(value)


def _column(rows: list[tuple[int, Any]], topic: str, f: Field) -> np.ndarray:
    out = np.empty((len(rows), f.width) if f.width else len(rows))
    keys = "xyz" if f.kind == "vector" else "wxyz" if f.kind == "quaternion" else ""
    for k, (log_ns, message) in enumerate(rows):
        where = f"{topic}: {f.leaf} of the message at {_at(log_ns)}"
        if not isinstance(message, dict) or f.leaf not in message:
            raise LogError(f"{topic}: the message at {_at(log_ns)} lacks {f.leaf}")
        value = message[f.leaf]
        if f.kind == "bool":
            if type(value) is not bool:
                raise LogError(f"{where} is {str(value)[:40]!r}, not true or false")
            out[k] = 1.0 if value else 0.0
        elif f.kind == "rotors":
            if not isinstance(value, list) or len(value) != 4:
                raise LogError(f"{where} is not an array of 4 numbers")
            out[k] = [_number(v, where) for v in value]
        elif keys:
            if not isinstance(value, dict):
                raise LogError(f"{where} is not an object {{{', '.join(keys)}}}")
            out[k] = [_number(value.get(a), f"{where}.{a}") for a in keys]
        else:
            out[k] = _number(value, where)
    return out


def read_json_run(stream: BinaryIO, summary: _Summary, metadata: dict, wanted: list[str]
                  ) -> RunRecord:
    """The RunRecord of a format 1 or 2 log (`wanted`: /sample for the samples, /events)."""
    present = set(summary.topics.values())
    features: list[str] = []
    topics = [t for t in PART_TOPICS if "/sample" in wanted]
    for feature, topic in FEATURE_TOPICS.items():
        if topic in present and "/sample" in wanted:
            features.append(feature)
            topics.append(topic)
    for topic in topics:
        if topic not in present:
            raise LogError(f"the log has no topic {topic}")
    with_events = "/events" in wanted and "/events" in present
    messages = _messages(stream, summary, topics + (["/events"] if with_events else []))
    arrays: dict[str, np.ndarray] = {}
    log_ns = np.array([t for t, _ in messages["/load"]], np.int64) if topics else np.zeros(0,
                                                                                         np.int64)
    for topic in topics:
        times = np.array([t for t, _ in messages[topic]], np.int64)
        if not np.array_equal(times, log_ns):
            raise LogError(f"{topic} has {times.shape[0]} messages at other times than /load's "
                           f"{log_ns.shape[0]} (one message per sample on every sample topic)")
    cable = messages.get("/cable", [])
    hybrid = bool(cable) and isinstance(cable[0][1], dict) and "taut" in cable[0][1]
    if hybrid:
        features.append("hybrid_cable")
    for f in FIELDS:
        topic = f"/{f.part}"
        if topic not in topics or (f.feature and f.feature not in features):
            continue
        first = messages[topic][0][1] if messages[topic] else {}
        if f.extreme and not f.feature and isinstance(first, dict) and f.leaf not in first:
            continue  # format 1: no per-step extremes
        arrays[f.attr] = _column(messages[topic], topic, f)
    scene = metadata.get("slung.scene", {})
    names = list(json.loads(scene.get("phase_names", "[]")))
    index = np.zeros(len(log_ns), np.int64)
    for k, (t, message) in enumerate(messages.get("/reference", [])):
        phase = message.get("phase") if isinstance(message, dict) else None
        if not isinstance(phase, str):
            raise LogError(f"/reference: phase of the message at {_at(t)} is not a string")
        if phase not in names:
            names.append(phase)
        index[k] = names.index(phase)
    events = []
    for t, message in messages.get("/events", []):
        if not isinstance(message, dict) or not isinstance(message.get("message"), str):
            raise LogError(f"/events: the message at {_at(t)} is not a valid Log message")
        level = message.get("level")
        events.append(Event((t - EPOCH_NS) / 1e9,
                            EVENT_LEVELS[level - 1] if type(level) is int and 1 <= level <= 5
                            else "info", message["message"], str(message.get("name", ""))))
    texts = {}
    for name in ("mission.yaml", "mission.json"):
        data = _attachment(stream, summary, name)
        if data is not None:
            texts[name] = _text(name, data)
    empty = {f.attr: np.zeros((0, f.width) if f.width else 0) for f in FIELDS
             if f.attr not in arrays}
    assert all(f in FEATURE_FIELDS for f in features)
    return RunRecord(
        time_s=(log_ns - EPOCH_NS) / 1e9, **{**empty, **arrays}, phase_index=index,
        phase_names=tuple(names), events=tuple(events), metadata=dict(metadata["slung.run"]),
        mission_yaml=texts.get("mission.yaml", ""), mission_json=texts.get("mission.json", ""),
        cable_length_m=float(scene.get("cable_length_m", "1.0")),
        reference_path_m=np.array(json.loads(scene.get("reference_path_m", "[]")),
                                  float).reshape(-1, 3),
        waypoints_m=np.array(json.loads(scene.get("waypoints_m", "[]")), float).reshape(-1, 3))
