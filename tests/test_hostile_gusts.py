"""1000 overlapping gusts, the most a mission may have (issue 16 item 14): the wind table of a
chunk is linear in the gusts (each gust evaluated on the rows it covers), and the same numbers
as the elementwise `gust_wind`."""

from __future__ import annotations

import time
from types import SimpleNamespace

import numpy as np
import yaml

from slungcli.mission import load_mission_text
from slungcli.mission.files import SCENARIO_DIR
from slungcli.mission.schema import MAX_GUSTS
from slungcli.sim import wind


def _gusts(n: int, seed: int = 0) -> SimpleNamespace:
    rng = np.random.default_rng(seed)
    starts = rng.uniform(0.0, 0.4, n).round(3)  # many start on a sample time exactly
    durations = rng.uniform(0.05, 0.5, n).round(3)
    peaks = rng.normal(0.0, 2.0, (n, 3))
    return SimpleNamespace(mean_mps=(1.0, -0.5, 0.0), gusts=tuple(
        SimpleNamespace(start_s=float(s), duration_s=float(d), peak_mps=tuple(p))
        for s, d, p in zip(starts, durations, peaks, strict=True)))


def test_the_sorted_gust_wind_is_the_elementwise_one_to_the_bit() -> None:
    w = _gusts(300)
    t = np.arange(0, 1000) * 0.001
    assert wind.gust_wind_sorted(t, w).tobytes() == wind.gust_wind(t, w).tobytes()
    part = t[137:611]  # a chunk that starts and ends inside gusts
    assert wind.gust_wind_sorted(part, w).tobytes() == wind.gust_wind(part, w).tobytes()


def test_a_flight_with_1000_overlapping_gusts_is_linear_in_the_gusts() -> None:
    from slungcli.sim.closed_loop import run_loop as simulate

    base = yaml.safe_load((SCENARIO_DIR / "hover-gust.yaml").read_text())
    base["sim"]["duration_s"] = 0.5

    def flown(n: int) -> float:
        data = {**base, "environment": {**base.get("environment", {}), "wind": {
            "mean_mps": [1.0, 0.0, 0.0],
            "gusts": [{"start_s": 0.0, "duration_s": 0.5, "peak_mps": [0.001, 0.0, 0.0]}] * n}}}
        m = load_mission_text(yaml.safe_dump(data), "gusts")
        start = time.perf_counter()
        simulate(m)
        return time.perf_counter() - start

    flown(10)  # imports and the plan's caches
    few, many = flown(MAX_GUSTS // 10), flown(MAX_GUSTS)
    # linear: 10x the gusts costs ~10x the gust rows (a small part of the flight), not 100x;
    # the whole 0.5 s flight with 1000 gusts took 16.5 s when every gust was evaluated for
    # each gust's rows
    assert many < 5.0, (few, many)
    assert many < 10 * few + 2.0, (few, many)
