"""Issue 17 A.3: one quantity per field. With rotors the controller's command (/control:
thrust_n, torque_nm) and what the rotors give (/motors: rotor_thrust_n, rotor_torque_nm)
differ; every per-step extreme is the extreme of its own field's quantity, and commanded and
applied are separate metrics and curves, each labelled."""

from __future__ import annotations

import numpy as np
import pytest

from slungcli.analysis.figures.loads import _thrust_tension_figure, _torque_figure
from slungcli.analysis.params import params_from_mission
from slungcli.analysis.run_metrics import compute_metrics
from slungcli.mission import load_mission_file, scenario_path
from slungcli.sim.closed_loop import run_loop

SNAP = scenario_path(1).parents[0] / "slack-snap.yaml"


@pytest.fixture(scope="module")
def snap():
    # the snap and the braking that saturates the rotors are in the first 4 s
    m = load_mission_file(SNAP).with_values({"sim.duration_s": 4.0})
    return m, run_loop(m).record


def test_each_extreme_bounds_its_own_field(snap) -> None:
    m, r = snap
    assert np.all(r.thrust_min_n <= r.thrust_n) and np.all(r.thrust_n <= r.thrust_max_n)
    assert np.all(np.linalg.norm(r.torque_nm, axis=1) <= r.torque_max_nm)
    # the command and the rotors' output are different quantities here: the command asks for
    # more than the rotors can give while braking
    assert r.thrust_n.max() > m.vehicle.rotors.max_thrust_n >= r.rotor_thrust_n.max()


def test_commanded_and_applied_are_separate_metrics(snap) -> None:
    m, r = snap
    metrics = compute_metrics(r, params_from_mission(m.to_dict()))
    applied_torque = np.linalg.norm(r.rotor_torque_nm, axis=1)
    assert metrics["thrust.max_n"] == r.rotor_thrust_n.max()
    assert metrics["thrust.min_n"] == r.rotor_thrust_n.min()
    assert metrics["thrust.command_max_n"] == r.thrust_max_n.max() >= r.thrust_n.max()
    assert metrics["torque.peak_nm"] == applied_torque.max()
    assert metrics["torque.command_peak_nm"] == r.torque_max_nm.max()
    assert metrics["thrust.command_max_n"] > metrics["thrust.max_n"]
    assert metrics["thrust.max_n"] <= m.vehicle.rotors.max_thrust_n * (1 + 1e-12)
    assert metrics["torque.command_peak_nm"] > metrics["torque.peak_nm"]


def test_without_rotors_command_and_applied_are_one() -> None:
    m = load_mission_file(scenario_path(3)).with_values({"sim.duration_s": 1.0})
    r = run_loop(m).record
    metrics = compute_metrics(r, params_from_mission(m.to_dict()))
    assert metrics["thrust.max_n"] == metrics["thrust.command_max_n"] == r.thrust_max_n.max()
    assert metrics["torque.peak_nm"] == metrics["torque.command_peak_nm"]


def _labels(fig) -> list[str]:
    return [t.get_text() for ax in fig.axes if ax.get_legend() for t in
            ax.get_legend().get_texts()]


def test_the_figures_draw_both_labelled(snap) -> None:
    import matplotlib.pyplot as plt

    m, r = snap
    fig = _torque_figure(r, "slack-snap")
    labels = _labels(fig)
    assert {"tau x, commanded", "tau x, applied (rotors)"} <= set(labels)
    assert "commanded and applied" in fig.texts[0].get_text() if fig.texts else \
        "commanded and applied" in fig._suptitle.get_text()
    plt.close(fig)
    metrics = compute_metrics(r, params_from_mission(m.to_dict()))
    fig = _thrust_tension_figure(r, metrics, params_from_mission(m.to_dict()), "slack-snap")
    labels = _labels(fig)
    assert "commanded |f^n|" in labels and "applied (rotors' output)" in labels
    assert any(x.startswith("commanded: min, max") for x in labels)
    plt.close(fig)
