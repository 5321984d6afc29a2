"""Issue 17 D: Ctrl-C of `slung sweep -j 2` prints one line. A terminal's Ctrl-C reaches the
whole process group (the CLI, its workers, multiprocessing's resource tracker); the pool's
queues must be released, or the tracker warns of leaked semaphores after slung's line."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]


def test_ctrl_c_of_a_parallel_sweep_prints_one_line(tmp_path: Path) -> None:
    sweep = tmp_path / "s.yaml"
    values = ", ".join(str(3000 + k) for k in range(12))
    sweep.write_text("scenario: 3\nmethod: grid\nvary:\n"
                     f"  sim.duration_s: {{values: [{values}]}}\n")
    env = {**os.environ, "PYTHONPATH": str(REPO)}
    proc = subprocess.Popen(
        [sys.executable, "-c", "from slungcli.cli import entry; entry()", "sweep", str(sweep),
         "-o", str(tmp_path / "t.csv"), "-j", "2"],
        env=env, cwd=tmp_path, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
        start_new_session=True,  # its own group, as a terminal's foreground job
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    partial = tmp_path / "t.csv.partial"
    try:
        deadline = time.time() + 60
        while time.time() < deadline and proc.poll() is None:
            if partial.exists() and len(partial.read_text().splitlines()) >= 2:
                break
            time.sleep(0.05)
        assert proc.poll() is None, proc.communicate()
        os.killpg(proc.pid, signal.SIGINT)  # what Ctrl-C does: the whole group
        _, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
    assert proc.returncode == 130, err
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith("slung: interrupted; ") and "--resume runs the rest" in lines[0]
    assert "leaked semaphore" not in err and "Traceback" not in err
