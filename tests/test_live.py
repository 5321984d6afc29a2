"""Live view (`slung sim --live`, slungcli/sim/live.py): a WebSocket client on 127.0.0.1 gets the
log's topics, schemas and messages; pacing by an injected clock; the server always stopped;
the missing-extra message; the CLI flags.

What the client should see is read from the run's own MCAP log with the `mcap` package's reader
(not slung's), so the tests follow the log layout rather than a list copied here. Every loop has
a time limit and every server is stopped (a `stop` event is set and the thread joined in
`finally`). Network: 127.0.0.1 only, on ports the OS picks (port 0).
"""

from __future__ import annotations

import asyncio
import base64
import io
import json
import os
import re
import signal
import socket
import struct
import subprocess
import sys
import threading
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest

from slungcli.log.reader_summary import read_metadata
from slungcli.log.writer import encode_run
from slungcli.mission import load_mission_file, mission_from_dict, scenario_path
from slungcli.sim import live

pytest.importorskip("foxglove")
websockets = pytest.importorskip("websockets")

# The Foxglove WebSocket protocol v1 messages. foxglove-sdk 0.30's server selects the subprotocol
# foxglove.sdk.v1 and answers HTTP 400 to a client that offers only the older name
# foxglove.websocket.v1 (checked here); the message formats are the same.
SUBPROTOCOLS = ["foxglove.sdk.v1", "foxglove.websocket.v1"]
OP_MESSAGE_DATA, OP_TIME = 0x01, 0x02
NAMED_TOPICS = {"/sample", "/tf", "/scene", "/scene/static", "/events"}
DURATION_S = 1.0
SPEED = 50.0
TIME_LIMIT_S = 30.0  # for any one wait in these tests
REPO = Path(__file__).resolve().parents[1]


# ---------------------------------------------------------------------------------------------
# The run and what its log holds


@pytest.fixture(scope="module")
def record():
    """Scenario 1 for 1 s (100 samples at 100 Hz, a slack-cable event at its start)."""
    from slungcli.sim.closed_loop import run_loop

    m = load_mission_file(scenario_path(1))
    data = m.to_dict()
    data["sim"]["duration_s"] = DURATION_S
    return run_loop(mission_from_dict(data, m.source)).record


class Log:
    """A log read back with the `mcap` package: channels and messages in log-time order."""

    def __init__(self, data: bytes) -> None:
        from mcap.reader import make_reader

        reader = make_reader(io.BytesIO(data))
        summary = reader.get_summary()
        self.channels: dict[str, dict[str, Any]] = {}
        for channel in summary.channels.values():
            schema = summary.schemas[channel.schema_id]
            self.channels[channel.topic] = {
                "encoding": channel.message_encoding, "schemaName": schema.name,
                "schemaEncoding": schema.encoding,
                # a binary schema goes out base64 (the Foxglove WebSocket protocol)
                "schema": base64.b64encode(schema.data).decode()}
        self.messages = [(channel.topic, message.log_time, message.data)
                         for _, channel, message in reader.iter_messages(log_time_order=True)]


@pytest.fixture(scope="module")
def log(record) -> Log:
    return Log(encode_run(record))


# ---------------------------------------------------------------------------------------------
# A Foxglove WebSocket client


async def _client(url: str, deadline: float) -> dict[str, Any]:
    """Connect, subscribe to every advertised channel, collect until the server closes."""
    got: dict[str, Any] = {"server_info": None, "advertised": {}, "messages": [], "times": []}
    by_subscription: dict[int, str] = {}
    async with websockets.connect(url, subprotocols=SUBPROTOCOLS, proxy=None,
                                  max_size=None) as ws:
        while time.monotonic() < deadline:
            try:
                frame = await asyncio.wait_for(ws.recv(), max(0.01, deadline - time.monotonic()))
            except (TimeoutError, asyncio.TimeoutError, websockets.ConnectionClosed):
                break
            if isinstance(frame, str):
                doc = json.loads(frame)
                if doc["op"] == "serverInfo":
                    got["server_info"] = doc
                elif doc["op"] == "advertise":
                    subscriptions = []
                    for channel in doc["channels"]:
                        got["advertised"][channel["topic"]] = channel
                        sub_id = 1000 + channel["id"]  # not the channel id: the mapping is tested
                        by_subscription[sub_id] = channel["topic"]
                        subscriptions.append({"id": sub_id, "channelId": channel["id"]})
                    await ws.send(json.dumps({"op": "subscribe", "subscriptions": subscriptions}))
            elif frame[0] == OP_MESSAGE_DATA:
                sub_id, timestamp_ns = struct.unpack_from("<IQ", frame, 1)
                got["messages"].append((by_subscription[sub_id], timestamp_ns, bytes(frame[13:])))
            elif frame[0] == OP_TIME:
                got["times"].append(struct.unpack_from("<Q", frame, 1)[0])
    return got


def receive(url: str) -> dict[str, Any]:
    return asyncio.run(_client(url, time.monotonic() + TIME_LIMIT_S))


def start_stream(target: Callable[..., Any], *args: Any, **kwargs: Any):
    """Run target(*args, on_ready=..., stop=..., **kwargs) in a thread; return (thread, url,
    stop event, result dict). The caller sets stop and joins in `finally`."""
    ready = threading.Event()
    stop = threading.Event()
    result: dict[str, Any] = {}

    def on_ready(server: live.LiveServer) -> None:
        result["server"] = server
        ready.set()

    def run() -> None:
        try:
            result["stats"] = target(*args, on_ready=on_ready, stop=stop, **kwargs)
        except BaseException as exc:  # reported by the test, not lost in the thread
            result["error"] = exc
            ready.set()

    thread = threading.Thread(target=run, daemon=True)
    thread.start()
    assert ready.wait(TIME_LIMIT_S), "the server did not start"
    assert "error" not in result, result.get("error")
    return thread, result["server"].ws_url, stop, result


def finish(thread: threading.Thread, stop: threading.Event) -> None:
    stop.set()
    thread.join(TIME_LIMIT_S)
    assert not thread.is_alive(), "the stream did not end"


def refused(port: int, within_s: float = 2.0) -> bool:
    """True when nothing listens on 127.0.0.1:port any more, within `within_s`: the SDK's stop()
    returns before its runtime has closed the listening socket (measured: up to ~2 ms later)."""
    deadline = time.monotonic() + within_s
    while True:
        with socket.socket() as s:
            s.settimeout(1.0)
            if s.connect_ex(("127.0.0.1", port)) != 0:
                return True
        if time.monotonic() > deadline:
            return False
        time.sleep(0.01)


# ---------------------------------------------------------------------------------------------
# What the client receives


def test_client_receives_the_logs_topics_schemas_and_messages(record, log: Log) -> None:
    thread, url, stop, result = start_stream(live.stream_run, record, SPEED, "127.0.0.1", 0)
    try:
        got = receive(url)
    finally:
        finish(thread, stop)
    assert "error" not in result, result.get("error")
    port = result["server"].port
    assert port > 0 and url == f"ws://127.0.0.1:{port}"

    # The advertised channels are the log's: topics, schema names and texts, encodings.
    assert set(log.channels) >= NAMED_TOPICS
    assert set(got["advertised"]) == set(log.channels)
    for topic, channel in got["advertised"].items():
        assert {k: channel.get(k) for k in log.channels[topic]} == log.channels[topic], topic
    assert "time" in got["server_info"]["capabilities"]

    # Every message of the log, in the log's order, with its log time and its bytes.
    # (710 messages: below the server's per-client backlog of 1024, so none may be dropped.)
    assert got["messages"] == log.messages
    assert result["stats"].completed and result["stats"].messages == len(log.messages)

    # Each message decodes with the protobuf schema advertised for its channel (the log's own
    # FileDescriptorSet, sent base64 by the server); the physics is there (a unit cable
    # direction, a tension, the two frames) and the in-message time is the message's time.
    from google.protobuf import descriptor_pb2, descriptor_pool, message_factory

    classes = {}
    for topic, channel in got["advertised"].items():
        assert channel["encoding"] == "protobuf" and channel["schemaEncoding"] == "protobuf"
        pool = descriptor_pool.DescriptorPool()
        for fd in descriptor_pb2.FileDescriptorSet.FromString(
                base64.b64decode(channel["schema"])).file:
            pool.Add(fd)
        classes[topic] = message_factory.GetMessageClass(
            pool.FindMessageTypeByName(channel["schemaName"]))
    received: dict[str, list] = {}
    for topic, timestamp_ns, payload in got["messages"]:
        message = classes[topic].FromString(payload)
        received.setdefault(topic, []).append(message)
        if topic in ("/sample", "/events"):
            assert message.timestamp.ToNanoseconds() == timestamp_ns
    n_samples = round(DURATION_S * 100) + 1  # 100 Hz, both ends
    assert len(received["/sample"]) == n_samples
    assert len(received["/tf"]) == len(received["/scene"]) == -(-n_samples // 4)  # 25 Hz
    r = received["/sample"][-1].cable.direction
    assert abs(r.x ** 2 + r.y ** 2 + r.z ** 2 - 1.0) < 1e-12
    assert received["/sample"][-1].cable.tension_n == record.tension_n[-1]
    assert {t.child_frame_id for t in received["/tf"][0].transforms} == {"quad", "load"}
    assert received["/events"] and all(e.message and e.level for e in received["/events"])

    # The clock the app follows: the messages' own times, never going back.
    assert got["times"] and got["times"] == sorted(got["times"])
    assert set(got["times"]) <= {t for _, t, _ in log.messages}
    assert got["times"][0] == log.messages[0][1]

    # The server is stopped at the end.
    assert refused(port)


# ---------------------------------------------------------------------------------------------
# Pacing


class FakeClock:
    """time.monotonic / time.sleep stand-ins: sleeping advances the clock (by `stretch` times
    what was asked, to play a publisher that oversleeps)."""

    def __init__(self, start_s: float = 100.0, stretch: float = 1.0) -> None:
        self.now_s = start_s
        self.stretch = stretch
        self.sleeps: list[float] = []

    def clock(self) -> float:
        return self.now_s

    def sleep(self, seconds: float) -> None:
        assert seconds > 0.0
        self.sleeps.append(seconds)
        self.now_s += seconds * self.stretch


@pytest.mark.parametrize("speed", [1.0, 4.0, 0.5])
def test_messages_go_out_at_sim_time_over_speed(record, log: Log, speed: float) -> None:
    fake = FakeClock()
    sent: list[tuple[str, int, float]] = []
    stats = live.stream_run(record, speed, "127.0.0.1", 0, clock=fake.clock, sleep=fake.sleep,
                            wait_for_client=False,
                            on_publish=lambda topic, ns: sent.append((topic, ns, fake.now_s)))
    assert [(topic, ns) for topic, ns, _ in sent] == [(t, ns) for t, ns, _ in log.messages]
    # Sample k of the 100 Hz log is at t = k / 100 s: it goes out at 100 s + t / speed (the
    # clock's reading at the first message), every topic of that sample at the same moment.
    loads = [at for topic, _, at in sent if topic == "/sample"]
    assert len(loads) == round(DURATION_S * 100) + 1
    for k, at in enumerate(loads):
        assert at == pytest.approx(100.0 + k / 100 / speed, abs=1e-9), k
    first_ns = sent[0][1]
    for _topic, ns, at in sent:
        assert at == pytest.approx(100.0 + (ns - first_ns) / 1e9 / speed, abs=1e-9)
    assert stats.completed and stats.messages == len(log.messages)
    assert stats.simulated_s == pytest.approx(DURATION_S, abs=1e-9)
    assert stats.wall_s == pytest.approx(DURATION_S / speed, abs=1e-9)
    # then the linger for the send queue to drain, and nothing more
    assert fake.now_s == pytest.approx(100.0 + DURATION_S / speed + live.LINGER_S, abs=1e-9)
    assert max(fake.sleeps) <= live.MAX_SLEEP_S + 1e-12


def test_a_late_publisher_sends_at_once_and_skips_nothing(record, log: Log) -> None:
    """Every sleep takes three times as long as asked: each message goes out at or after its
    time, none is dropped, and the order is kept."""
    fake = FakeClock(stretch=3.0)
    sent: list[tuple[str, int, float]] = []
    live.stream_run(record, 2.0, "127.0.0.1", 0, clock=fake.clock, sleep=fake.sleep,
                    wait_for_client=False,
                    on_publish=lambda topic, ns: sent.append((topic, ns, fake.now_s)))
    assert [(topic, ns) for topic, ns, _ in sent] == [(t, ns) for t, ns, _ in log.messages]
    first_ns = sent[0][1]
    late = [at - (100.0 + (ns - first_ns) / 1e9 / 2.0) for _, ns, at in sent]
    assert min(late) >= -1e-9
    assert max(late) > 0.0  # the stretch did make it late


def test_waits_for_a_subscriber_before_the_first_message(record) -> None:
    """No client: nothing is published; stop ends the wait and the server goes away."""
    sent: list[str] = []
    thread, _, stop, result = start_stream(
        live.stream_run, record, SPEED, "127.0.0.1", 0,
        on_publish=lambda topic, ns: sent.append(topic))
    try:
        time.sleep(0.5)
        assert thread.is_alive() and sent == []
    finally:
        finish(thread, stop)
    assert result["stats"] == live.LiveStats(0, 0.0, 0.0, False)
    assert refused(result["server"].port)


# ---------------------------------------------------------------------------------------------
# The server is always stopped


def test_ctrl_c_stops_the_server(record) -> None:
    """KeyboardInterrupt in a sleep (where Ctrl-C lands) passes through, the port is released."""
    ports: list[int] = []

    def interrupt(seconds: float) -> None:
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        live.stream_run(record, SPEED, "127.0.0.1", 0, sleep=interrupt,
                        on_ready=lambda server: ports.append(server.port))
    assert ports and refused(ports[0])


def test_a_port_in_use_is_one_line_error(record) -> None:
    with socket.socket() as busy:
        busy.bind(("127.0.0.1", 0))
        busy.listen()
        port = busy.getsockname()[1]
        with pytest.raises(live.LiveError) as info:
            live.stream_run(record, SPEED, "127.0.0.1", port, wait_for_client=False)
    message = str(info.value)
    assert message.startswith(f"--live: cannot listen on 127.0.0.1:{port}: ")
    assert "\n" not in message


def test_an_unreadable_log_is_one_line_error(tmp_path: Path) -> None:
    bad = tmp_path / "bad.mcap"
    bad.write_bytes(b"not an mcap file")
    for source in (bad, tmp_path / "missing.mcap"):
        with pytest.raises(live.LiveError) as info:
            live.stream_log(source, SPEED, "127.0.0.1", 0, wait_for_client=False)
        assert str(info.value).startswith(f"{source}: ") and "\n" not in str(info.value)


# ---------------------------------------------------------------------------------------------
# The optional extra, and the flags


def _without_sdk(monkeypatch: pytest.MonkeyPatch) -> None:
    for name in list(sys.modules):
        if name == "foxglove" or name.startswith("foxglove."):
            monkeypatch.delitem(sys.modules, name)
    monkeypatch.setitem(sys.modules, "foxglove", None)  # `import foxglove` raises ImportError


def test_missing_sdk_names_the_extra(monkeypatch: pytest.MonkeyPatch, record) -> None:
    _without_sdk(monkeypatch)
    with pytest.raises(live.LiveUnavailableError) as info:
        live.stream_run(record, SPEED, "127.0.0.1", 0)
    assert str(info.value) == ('--live needs the foxglove-sdk package: '
                               'pip install "slungcli[live]"')
    assert isinstance(info.value, ImportError)


def one_line_error(err: str) -> str:
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("slung: error: "), err
    return lines[0]


def test_cli_live_without_the_sdk(call_slung, monkeypatch: pytest.MonkeyPatch,
                                  tmp_path: Path) -> None:
    """Refused before the run: exit 2, one line naming the extra, no log written."""
    _without_sdk(monkeypatch)
    out = tmp_path / "r.mcap"
    code, _, err = call_slung("sim", "--scenario", "1", "--duration", "0.1", "-o", out, "--live")
    assert code == 2
    assert one_line_error(err) == ('slung: error: --live needs the foxglove-sdk package: '
                                   'pip install "slungcli[live]"')
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("speed", ["0", "-1", "nan", "inf", "-inf", "1e7"])
def test_cli_speed_must_be_positive_and_finite(call_slung, tmp_path: Path, speed: str) -> None:
    code, _, err = call_slung("sim", "--scenario", "1", "--duration", "0.1",
                              "-o", tmp_path / "r.mcap", "--live", "--speed", speed)
    assert code == 2
    assert one_line_error(err).startswith("slung: error: --speed must be a positive finite "
                                          "number")
    assert list(tmp_path.iterdir()) == []


def test_cli_speed_not_a_number(call_slung, tmp_path: Path) -> None:
    code, _, err = call_slung("sim", "--scenario", "1", "--live", "--speed", "fast",
                              "-o", tmp_path / "r.mcap")
    assert code == 2 and "--speed" in err and "Traceback" not in err


@pytest.mark.parametrize("args", [("--speed", "2"), ("--port", "9000"), ("--host", "::1")])
def test_cli_live_options_need_live(call_slung, tmp_path: Path, args: tuple[str, str]) -> None:
    for order in ((*args, "--quiet"), ("--quiet", *args)):
        code, _, err = call_slung("sim", "--scenario", "1", "--duration", "0.1",
                                  "-o", tmp_path / "r.mcap", *order)
        assert code == 2
        assert one_line_error(err) == f"slung: error: {args[0]} applies only with --live"
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("port", ["-1", "65536"])
def test_cli_port_range(call_slung, tmp_path: Path, port: str) -> None:
    code, _, err = call_slung("sim", "--scenario", "1", "--live", "--port", port,
                              "-o", tmp_path / "r.mcap")
    assert code == 2 and "--port" in err and "Traceback" not in err


# ---------------------------------------------------------------------------------------------
# The command, through a real process


def _env() -> dict[str, str]:
    return {**os.environ, "PYTHONPATH": os.pathsep.join(
        p for p in (str(REPO), os.environ.get("PYTHONPATH")) if p)}


SERVING = re.compile(r"^live: serving (ws://127\.0\.0\.1:(\d+));")


def _serving_url(proc: subprocess.Popen, lines: list[str]) -> str:
    """Read stderr lines (into `lines`) until the 'live: serving' one; its URL."""
    found: dict[str, str] = {}
    done = threading.Event()

    def read() -> None:
        for line in proc.stderr:
            lines.append(line)
            match = SERVING.match(line)
            if match and not found:
                found["url"] = match.group(1)
                done.set()
        done.set()

    threading.Thread(target=read, daemon=True).start()
    assert done.wait(TIME_LIMIT_S) and "url" in found, "".join(lines)
    return found["url"]


def _sim_live(tmp_path: Path) -> subprocess.Popen:
    return subprocess.Popen(
        [sys.executable, "-m", "slungcli", "sim", "--scenario", "1", "--duration", str(DURATION_S),
         "-o", str(tmp_path / "r.mcap"), "--live", "--speed", str(SPEED), "--port", "0"],
        env=_env(), stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)


def test_cli_sim_live_streams_the_log_it_wrote(tmp_path: Path) -> None:
    proc = _sim_live(tmp_path)
    lines: list[str] = []
    try:
        url = _serving_url(proc, lines)
        got = receive(url)
        code = proc.wait(TIME_LIMIT_S)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    err = "".join(lines)
    assert code == 0, err
    written = Log((tmp_path / "r.mcap").read_bytes())
    assert set(got["advertised"]) == set(written.channels)
    assert got["messages"] == written.messages
    assert re.search(rf"^live: streamed {len(written.messages)} messages \(1\.00 s of flight at "
                     rf"50x\) in [\d.]+ s$", err, re.M), err
    assert refused(int(url.rsplit(":", 1)[1]))


def test_cli_ctrl_c_while_waiting(tmp_path: Path) -> None:
    """SIGINT while the server waits for the app: exit 130, one line, the log is kept."""
    proc = _sim_live(tmp_path)
    lines: list[str] = []
    try:
        url = _serving_url(proc, lines)
        proc.send_signal(signal.SIGINT)
        code = proc.wait(TIME_LIMIT_S)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    time.sleep(0.1)  # the reader thread takes the last lines
    err = "".join(lines)
    assert code == 130, err
    assert "Traceback" not in err
    assert f"slung: interrupted; live view stopped ({tmp_path / 'r.mcap'} is written)" in err
    assert read_metadata((tmp_path / "r.mcap").open("rb"))
    assert refused(int(url.rsplit(":", 1)[1]))
