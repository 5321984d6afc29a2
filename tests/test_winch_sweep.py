"""Issue 19's sweep (examples/sweep-winch-delivery.yaml) at 20 of its 100 seeds, as CI runs it:
every delivery touches down and releases; the 95 % gate on placement (0.3 m) and touchdown speed
(0.6 m/s) is not met by the paper's controller in moderate turbulence (see the test)."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

REPO = Path(__file__).resolve().parents[1]
SWEEP = REPO / "examples" / "sweep-winch-delivery.yaml"


@pytest.fixture(scope="module")
def summary(tmp_path_factory) -> dict:
    folder = tmp_path_factory.mktemp("winch-sweep")
    data = yaml.safe_load(SWEEP.read_text())
    data["runs"] = 20
    data["mission"] = str(REPO / "slungcli" / "missions" / "winch-delivery.yaml")
    sweep = folder / "sweep.yaml"
    sweep.write_text(yaml.safe_dump(data))
    out = folder / "summary.json"
    proc = subprocess.run([sys.executable, "-m", "slungcli", "sweep", str(sweep), "-o",
                           str(folder / "r.csv"), "-j", "2", "-q", "--json", str(out)],
                          capture_output=True, text=True, timeout=600, check=False)
    assert proc.returncode in (0, 1), proc.stderr  # 1: the pass rate is below the requirement
    return json.loads(out.read_text())


def test_every_delivery_of_the_sweep_touches_down_and_releases(summary) -> None:
    assert summary["runs"] == 20 and summary["status_counts"] == {"ok": 20}
    by_metric = {c["metric"]: c for c in summary["criteria"]}
    for name in ("delivery.touched_down", "delivery.released"):
        assert by_metric[name]["failed"] == 0 and by_metric[name]["undefined"] == 0, name


@pytest.mark.xfail(strict=True, reason="the paper's law (no integral action, one set of gains "
                   "for cables of 2.5 to 10.5 m) leaves the parcel 0.3-4 m downwind in moderate "
                   "turbulence: 12 % of 100 seeds pass (issue 19's 95 % is not met)")
def test_the_sweep_meets_the_95_percent_gate(summary) -> None:
    assert summary["pass_rate"] >= 0.95
