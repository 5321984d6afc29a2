"""Issue 17 D: the shipped missions' comments state what the shipped model gives, and no file
cites a document that is not in the repository."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

from slungcli.mission import load_mission_file

REPO = Path(__file__).resolve().parents[1]
MISSIONS = REPO / "slungcli" / "missions"
DELIVERY = MISSIONS / "delivery.yaml"


def test_no_mission_cites_a_document_the_repository_lacks() -> None:
    for path in [*MISSIONS.glob("*.yaml"), *(REPO / "examples").glob("*.yaml")]:
        for name in re.findall(r"\b([\w.-]+\.md)\b", path.read_text(encoding="utf-8")):
            assert list(REPO.rglob(name)), f"{path.name} cites {name}, not in the repository"


def test_delivery_turbulence_scales_are_the_models() -> None:
    from slungcli.sim.flight import FP_TURB_W20, N_FP
    from slungcli.sim.wind import dryden_scales, w20_mps

    text = DELIVERY.read_text(encoding="utf-8")
    fp = np.zeros(N_FP)
    fp[FP_TURB_W20] = w20_mps("moderate")
    l_u, _, _, s_u, _, s_w = dryden_scales(20.0, fp)
    assert f"sigma_u = sigma_v = {s_u:.1f} m/s, sigma_w = {s_w:.1f} m/s, L_u = L_v = " \
           f"{l_u:.0f} m" in text
    low = [dryden_scales(h, fp) for h in (2.0, 4.0)]
    assert f"L_u = {low[0][0]:.0f}-{low[1][0]:.0f} m" in text
    assert f"sigma_u = {low[0][3]:.1f} m/s" in text


def test_delivery_gustiest_seed_is_the_one_it_names() -> None:
    """'the gustiest is seed 19, air to 15.6 m/s; the shipped seed 1 reaches 12.4 m/s'."""
    from slungcli.analysis.run_metrics import compute_metrics
    from slungcli.sim.closed_loop import run_loop

    text = DELIVERY.read_text(encoding="utf-8")
    said = re.search(r"gustiest is seed (\d+), air to ([\d.]+) m/s; the shipped seed (\d+) "
                     r"reaches ([\d.]+) m/s", " ".join(line.lstrip("# ") for line in
                                                       text.splitlines()))
    assert said, "the comment on the gustiest seed"
    base = load_mission_file(DELIVERY)
    assert int(said[3]) == base.sim.seed
    for seed, speed in ((int(said[1]), float(said[2])), (int(said[3]), float(said[4]))):
        record = run_loop(base.with_values({"sim.seed": seed})).record
        assert compute_metrics(record)["wind.max_speed_mps"] == pytest.approx(speed, abs=0.05)
