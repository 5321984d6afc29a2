"""The streamed log (run_loop_to_file, LogWriter): the same bytes as the in-memory path
whatever the chunking, interval events at both ends, the part file, permissions, and memory
that does not grow with the flight time.

Expected bytes come from the other path (encode_run of the whole in-memory record), which
shares no chunking with the streamed one; memory bounds from the issue (200 MB for 7200 s).
"""

from __future__ import annotations

import io
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from slungcli.log.reader import read_run
from slungcli.log.writer import LogWriter, encode_run
from slungcli.mission import load_mission_file, mission_from_dict, scenario_path
from slungcli.sim.closed_loop import run_loop, run_loop_to_file

REPO = Path(__file__).resolve().parents[1]


def scenario(k: int, **sim) -> object:
    m = load_mission_file(scenario_path(k))
    if sim:
        data = m.to_dict()
        data["sim"].update(sim)
        m = mission_from_dict(data, m.source)
    return m


@pytest.mark.parametrize(("k", "duration", "chunk_steps"), [
    (1, 6.0, 997),  # hover: slack and tilt intervals, chunks not a multiple of the stride
    (2, 30.0, 3000),  # waypoints: arrivals, load-above intervals
    (3, 20.0, 20000),  # a path (its reference table made per chunk)
    (3, 20.0, 10),  # one stride per chunk: many more chunks than MCAP chunks
])
def test_streamed_log_is_the_in_memory_one(tmp_path: Path, k: int, duration: float,
                                           chunk_steps: int) -> None:
    m = scenario(k, duration_s=duration)
    memory = run_loop(m, mission_yaml="name: x\n")
    path = tmp_path / "run.mcap"
    streamed = run_loop_to_file(m, path, mission_yaml="name: x\n",
                                         chunk_steps=chunk_steps)
    data = path.read_bytes()
    assert data == encode_run(memory.record)
    assert streamed.log_bytes == len(data)
    assert streamed.warnings == memory.warnings and streamed.status == memory.status
    assert streamed.record.events == memory.record.events
    # and the in-memory record does not depend on the chunking either
    assert encode_run(run_loop(m, mission_yaml="name: x\n",
                                        chunk_steps=chunk_steps).record) == data
    back = read_run(io.BytesIO(data))
    assert back.n_samples == memory.record.n_samples


def test_same_mission_same_bytes(tmp_path: Path) -> None:
    m = scenario(2, duration_s=12.0)
    a, b = tmp_path / "a.mcap", tmp_path / "b.mcap"
    run_loop_to_file(m, a)
    run_loop_to_file(m, b, chunk_steps=1234)
    assert a.read_bytes() == b.read_bytes()


def test_interval_events_at_start_and_end() -> None:
    """Scenario 1 starts slack and tilts past 90 deg: each interval is logged when it begins
    (warning) and when it ends (info, "<name>_end", its duration in the message), in time
    order, and the durations add up to the summary warning's total."""
    result = run_loop(scenario(1, duration_s=6.0))
    events = result.record.events
    assert [e.time_s for e in events] == sorted(e.time_s for e in events)
    for name in ("slack", "tilt"):
        starts = [e for e in events if e.name == name]
        ends = [e for e in events if e.name == f"{name}_end"]
        assert starts and len(starts) == len(ends)
        assert all(s.level == "warning" for s in starts)
        for s, e in zip(starts, ends, strict=True):
            assert s.time_s < e.time_s
            assert f"from t = {s.time_s:.3f} s ended at t = {e.time_s:.3f} s" in e.message
        total = sum(e.time_s - s.time_s for s, e in zip(starts, ends, strict=True))
        (summary,) = [w for w in result.warnings if w.startswith(starts[0].message[:10])]
        assert f"{len(starts)} time(s), {total:.3f} s in all" in summary


def test_an_interval_open_at_the_end_is_closed_there() -> None:
    result = run_loop(scenario(1, duration_s=0.02))  # still slack at 0.02 s
    ends = [e for e in result.record.events if e.name == "slack_end"]
    assert len(ends) == 1 and ends[0].time_s == pytest.approx(result.simulated_s)
    assert "to the end of the run" in ends[0].message


def test_part_file_removed_on_interrupt(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    path = tmp_path / "r.mcap"
    path.write_bytes(b"older")
    calls = {"n": 0}
    real_add = LogWriter.add

    def add(self, *args, **kwargs):
        calls["n"] += 1
        if calls["n"] == 3:
            raise KeyboardInterrupt
        return real_add(self, *args, **kwargs)

    monkeypatch.setattr(LogWriter, "add", add)
    with pytest.raises(KeyboardInterrupt):
        run_loop_to_file(scenario(3, duration_s=5.0), path, chunk_steps=1000)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["r.mcap"]
    assert path.read_bytes() == b"older"


def test_replacing_keeps_permissions(tmp_path: Path) -> None:
    path = tmp_path / "r.mcap"
    path.write_bytes(b"older")
    os.chmod(path, 0o640)
    run_loop_to_file(scenario(3, duration_s=0.5), path)
    assert (path.stat().st_mode & 0o777) == 0o640
    new = tmp_path / "new.mcap"
    run_loop_to_file(scenario(3, duration_s=0.5), new)
    umask = os.umask(0)
    os.umask(umask)
    assert (new.stat().st_mode & 0o777) == 0o666 & ~umask


def test_writer_refuses_events_out_of_order() -> None:
    from slungcli.log.record import Event

    writer = LogWriter(io.BytesIO(), ("hover",))
    writer.add(None, [Event(2.0, "info", "b")])
    with pytest.raises(ValueError, match="time order"):
        writer.add(None, [Event(1.0, "info", "a")])
    writer.close()


def test_progress_covers_setup_run_and_end(tmp_path: Path) -> None:
    seen: list[float] = []
    run_loop_to_file(scenario(3, duration_s=10.0), tmp_path / "r.mcap",
                              progress=seen.append, chunk_steps=1000)
    assert seen[0] > 0.0 and seen[-1] == 1.0 and seen == sorted(seen)
    assert len(seen) >= 10 and max(np.diff(seen)) < 0.2


def _max_rss_mb(duration_s: float, out: Path) -> float:
    code = (
        "import resource, sys\n"
        "from slungcli import cli\n"
        "sys.argv = ['slung', 'sim', '--scenario', '3', '--duration', sys.argv[1], '-q',"
        " '-o', sys.argv[2]]\n"
        "try:\n    cli.main()\nexcept SystemExit:\n    pass\n"
        # VmHWM: the peak of this process's own memory (ru_maxrss would carry over the peak
        # of the forking pytest process on Linux)
        "try:\n"
        "    hwm = [l for l in open('/proc/self/status') if l.startswith('VmHWM')][0]\n"
        "    print(int(hwm.split()[1]) / 1024)\n"
        "except OSError:\n"
        "    print(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024)\n"
    )
    env = {**os.environ, "PYTHONPATH": str(REPO)}
    proc = subprocess.run([sys.executable, "-c", code, str(duration_s), str(out)], env=env,
                          capture_output=True, text=True, timeout=300, check=True)
    return float(proc.stdout.split()[-1])


def test_memory_does_not_grow_with_flight_time(tmp_path: Path) -> None:
    """Max RSS of `slung sim` for 240 s and 1200 s of scenario 3 (B.3: in memory it held
    ~190 kB per simulated second, 230 MB more for the longer run)."""
    short = _max_rss_mb(240.0, tmp_path / "a.mcap")
    long = _max_rss_mb(1200.0, tmp_path / "b.mcap")
    assert long < 200.0
    assert long - short < 25.0, (short, long)
