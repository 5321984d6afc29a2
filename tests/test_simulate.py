"""The closed loop on the paper's three scenarios (the shipped mission files), the integrators,
the pure-Python fallback, divergence and the warnings the user must see.

Expected values come from the paper's claims and ERRATA (projected w, settling within 4 s, the
waypoints, the path's duration 18.0278 m / 0.1 m/s), from physics (hover thrust and tension) and
from an independent integrator (DOP853), never from this code's own earlier output.
"""

from __future__ import annotations

import dataclasses
import math
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

from slungcli.log.record import EXTREME_FIELDS
from slungcli.mission import load_mission_file, scenario_path
from slungcli.sim import kernel
from slungcli.sim.closed_loop import SimResult, run_loop

REPO = Path(__file__).resolve().parents[1]
M_Q, M_L, G = 1.0, 0.146, 9.81
M = M_Q + M_L
PATH_END_S = math.hypot(15.0, 10.0) / 0.1  # 180.278 s: horizontal length over k = 0.1 m/s


def mission(n: int, **sim_changes):
    m = load_mission_file(scenario_path(n))
    if sim_changes:
        m = dataclasses.replace(m, sim=dataclasses.replace(m.sim, **sim_changes))
    return m


def with_controller(m, **changes):
    return dataclasses.replace(m, controller=dataclasses.replace(m.controller, **changes))


@pytest.fixture(scope="module")
def run1() -> SimResult:
    return run_loop(mission(1))


@pytest.fixture(scope="module")
def run2() -> SimResult:
    return run_loop(mission(2))


@pytest.fixture(scope="module")
def run3() -> SimResult:
    return run_loop(mission(3))


def check_constraints(rec) -> None:
    assert np.abs(np.linalg.norm(rec.cable_direction, axis=1) - 1.0).max() < 1e-13
    assert np.abs(np.linalg.norm(rec.quad_orientation, axis=1) - 1.0).max() < 1e-13
    wr = np.einsum("ij,ij->i", rec.cable_angular_velocity_radps, rec.cable_direction)
    assert np.abs(wr).max() < 1e-13
    length = np.linalg.norm(rec.load_position_m - rec.quad_position_m, axis=1)
    assert np.abs(length - rec.cable_length_m).max() < 1e-13


def check_settled_hover(rec) -> None:
    """At rest at the end: thrust (m_q + m_l) g, tension m_l g, level, hanging."""
    assert rec.thrust_n[-1] == pytest.approx(M * G, rel=1e-4)
    assert rec.tension_n[-1] == pytest.approx(M_L * G, rel=1e-4)
    assert rec.tilt_deg[-1] < 0.05
    assert rec.swing_angle_deg[-1] < 0.05


# ---------------------------------------------------------------------------------------------
# Scenario 1


def test_scenario_1_initial_w_is_projected_and_the_user_told(run1: SimResult) -> None:
    """ERRATA: w = [0, 0.2, 0] has 0.141 rad/s along r; its physical part is [-0.1, 0.1, 0.0015]."""
    m = mission(1)
    r = np.asarray(m.initial_state.cable_direction)
    w = np.asarray(m.initial_state.cable_angular_velocity_radps)
    assert w @ r == pytest.approx(0.2 * math.sin(1.56) * math.sin(math.pi / 4), rel=1e-12)
    rec = run1.record
    w0 = rec.cable_angular_velocity_radps[0]
    np.testing.assert_allclose(w0, [-0.1, 0.1, 0.0015], atol=1e-3)
    np.testing.assert_allclose(w0, w - (w @ r) * r, atol=1e-12)
    assert abs(w0 @ rec.cable_direction[0]) < 1e-15
    projected = [s for s in run1.warnings if "projected" in s]
    assert len(projected) == 1 and "0.141" in projected[0]
    assert any(e.level == "warning" and e.time_s == 0.0 and "projected" in e.message
               for e in rec.events)


def test_scenario_1_swing_settles_within_4_s(run1: SimResult) -> None:
    """The paper's claim: |r1|, |r2| below 0.05 within 4 s, and they stay there."""
    rec = run1.record
    assert run1.status == "ok"
    r = rec.cable_direction
    outside = np.nonzero((np.abs(r[:, 0]) >= 0.05) | (np.abs(r[:, 1]) >= 0.05))[0]
    assert abs(r[0, 0]) > 0.7  # it does start near horizontal
    settle_s = rec.time_s[outside[-1] + 1]
    assert settle_s <= 4.0
    assert rec.time_s[-1] == pytest.approx(20.0)
    check_constraints(rec)
    check_settled_hover(rec)
    np.testing.assert_allclose(rec.load_position_m[-1], [0.0, 0.0, 2.0], atol=1e-3)


def test_scenario_1_reports_its_initial_slack(run1: SimResult) -> None:
    rec = run1.record
    assert np.all(rec.tension_n[1:5] < 0.0)  # the first samples after t = 0
    slack = [s for s in run1.warnings if "slack" in s]
    assert len(slack) == 1
    assert "first at t = 0.0" in slack[0]
    events = [e for e in rec.events if e.name == "slack"]
    assert events and events[0].level == "warning" and events[0].time_s < 0.01
    # ERRATA: scenario 1 briefly inverts the vehicle, and the tool says so
    assert rec.tilt_deg.max() > 90.0
    assert any("tilted past 90" in s for s in run1.warnings)


# ---------------------------------------------------------------------------------------------
# Scenario 2


def test_scenario_2_reaches_the_three_waypoints_in_order(run2: SimResult) -> None:
    rec = run2.record
    assert run2.status == "ok"
    waypoints = np.array([[0.0, 0.0, 3.0], [20.0, 10.0, 5.0], [-1.0, 1.0, 10.0]])
    arrivals = run2.waypoint_arrivals_s
    assert len(arrivals) == 3
    assert 0.0 < arrivals[0] < arrivals[1] < arrivals[2] < 60.0
    for k, t in enumerate(arrivals):
        # at the logged sample nearest the arrival the load is at the waypoint (0.1 m, plus what
        # it can move in 5 ms at under 0.1 m/s) and slow
        i = int(np.argmin(np.abs(rec.time_s - t)))
        assert np.linalg.norm(rec.load_position_m[i] - waypoints[k]) < 0.1 + 1e-3
        assert np.linalg.norm(rec.load_velocity_mps[i]) < 0.1 + 0.02
        # the reference moves on to the next waypoint there
        after = min(k + 1, 2)
        np.testing.assert_allclose(rec.reference_position_m[i + 1], waypoints[after])
    assert np.linalg.norm(rec.load_position_error_m[-1]) < 0.1
    np.testing.assert_allclose(rec.reference_position_m[-1], waypoints[2])
    assert rec.phase(rec.n_samples - 1) == "hover"
    check_constraints(rec)
    check_settled_hover(rec)


def test_scenario_2_reports_the_inversion_and_the_load_above(run2: SimResult) -> None:
    rec = run2.record
    assert rec.tilt_deg.max() > 90.0 and rec.cable_direction[:, 2].max() > 0.0
    inverted = [s for s in run2.warnings if "tilted past 90" in s]
    above = [s for s in run2.warnings if "load above" in s]
    assert len(inverted) == 1 and len(above) == 1
    assert "2 time(s)" in above[0]
    # every sample with r3 > 0 lies inside a reported load-above interval
    intervals = [e for e in rec.events if e.name == "load_above"]
    assert len(intervals) == 2
    for t in rec.time_s[rec.cable_direction[:, 2] > 0.0]:
        assert any(e.time_s <= t + 1e-9 for e in intervals)


def test_scenario_2_without_allow_load_above_stops_there() -> None:
    result = run_loop(mission(2, allow_load_above=False))
    assert result.status == "diverged"
    assert "above the quadrotor" in result.divergence
    rec = result.record
    assert 1.0 < result.simulated_s < 10.0
    assert rec.time_s[-1] <= result.simulated_s
    assert rec.metadata["status"] == "diverged"


# ---------------------------------------------------------------------------------------------
# Scenario 3


def test_scenario_3_tracks_the_path_and_settles(run3: SimResult) -> None:
    rec = run3.record
    assert run3.status == "ok" and run3.warnings == ()
    t = rec.time_s
    assert t[-1] == pytest.approx(PATH_END_S + 60.0, abs=0.01)
    # the reference: from the start (0, 0, 0) at 0.1 m/s horizontally to the final point
    np.testing.assert_allclose(rec.reference_position_m[0], [0.0, 0.0, 0.0], atol=1e-12)
    tracking = t < PATH_END_S - 0.01
    speed_h = np.linalg.norm(rec.reference_velocity_mps[tracking, 0:2], axis=1)
    np.testing.assert_allclose(speed_h, 0.1, rtol=1e-9)
    hover = t > PATH_END_S + 0.01
    assert np.abs(rec.reference_position_m[hover] - [15.0, -10.0, 3.0]).max() < 1e-9
    assert np.all(rec.reference_velocity_mps[hover] == 0.0)
    switch = t[np.nonzero(rec.phase_index)[0][0]]
    assert PATH_END_S <= switch < PATH_END_S + 0.011
    # the load: below 1 cm of error from 20 s to the end of the path, then settled at the end
    error = np.linalg.norm(rec.load_position_error_m, axis=1)
    assert error[(t >= 20.0) & tracking].max() < 0.01
    assert error[-1] < 0.01
    np.testing.assert_allclose(rec.load_position_m[-1], [15.0, -10.0, 3.0], atol=0.01)
    check_constraints(rec)
    check_settled_hover(rec)


def test_pure_python_fallback_gives_the_same_numbers(tmp_path: Path) -> None:
    """Scenario 3 for 0.5 s with the pure-Python kernel (subprocess, SLUNG_PURE_PYTHON=1; also
    NUMBA_DISABLE_JIT=1) and with the compiled one here: bit-identical."""
    if not kernel.COMPILED:
        pytest.skip("the compiled kernel is not built here: nothing to compare against")
    fields = ("load_position_m", "load_velocity_mps", "cable_direction",
              "cable_angular_velocity_radps", "quad_orientation", "body_rate_radps", "force_n",
              "saturated_force_n", "thrust_n", "torque_nm", "tension_n", *EXTREME_FIELDS)
    out = tmp_path / "pure.npz"
    code = textwrap.dedent(f"""
        import dataclasses, numpy as np
        from slungcli.sim import kernel
        from slungcli.mission import load_mission_file, scenario_path
        from slungcli.sim.closed_loop import run_loop
        assert not kernel.COMPILED
        m = load_mission_file(scenario_path(3))
        m = dataclasses.replace(m, sim=dataclasses.replace(m.sim, duration_s=0.5))
        rec = run_loop(m).record
        np.savez({str(out)!r}, **{{f: getattr(rec, f) for f in {fields!r}}})
    """)
    env = {**os.environ, "SLUNG_PURE_PYTHON": "1", "NUMBA_DISABLE_JIT": "1",
           "PYTHONPATH": os.pathsep.join(p for p in (str(REPO), os.environ.get("PYTHONPATH"))
                                         if p)}
    proc = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True,
                          timeout=120, check=False)
    assert proc.returncode == 0, proc.stderr
    compiled = run_loop(mission(3, duration_s=0.5)).record
    pure = np.load(out)
    assert compiled.n_samples == 51
    for name in fields:
        np.testing.assert_array_equal(pure[name], getattr(compiled, name), err_msg=name)


# ---------------------------------------------------------------------------------------------
# Divergence, determinism


def test_alpha_3_diverges_and_keeps_the_samples_up_to_there() -> None:
    """The paper's alpha = 3 on scenario 1 (ERRATA: every scenario diverges with it)."""
    result = run_loop(with_controller(mission(1), alpha=3.0, k_rate=0.5))
    assert result.status == "diverged"
    assert result.divergence.startswith("diverged at t = ")
    assert "\n" not in result.divergence
    rec = result.record
    assert 0.0 < result.simulated_s < 20.0
    # one sample per 10 ms up to the last one before the stop, every one finite
    assert rec.n_samples == math.floor(result.simulated_s / 0.01 + 1e-9) + 1
    np.testing.assert_allclose(np.diff(rec.time_s), 0.01)
    for name in ("load_position_m", "cable_direction", "quad_orientation", "thrust_n",
                 "tension_n", "torque_nm"):
        assert np.all(np.isfinite(getattr(rec, name))), name
    assert rec.metadata["status"] == "diverged"
    assert float(rec.metadata["simulated_s"]) == pytest.approx(result.simulated_s)
    assert any(e.level == "error" and e.name == "divergence" for e in rec.events)
    assert result.divergence in result.warnings


def test_huge_gain_diverges_on_speed() -> None:
    result = run_loop(with_controller(mission(3), kp=(-1e4, -1e4, -1e4)))
    assert result.status == "diverged"
    assert "100 m/s" in result.divergence
    assert result.record.n_samples >= 1
    assert result.record.metadata["status"] == "diverged"


def test_dop853_stops_a_diverging_run_too() -> None:
    """The reference integrator must notice divergence as RK4 does (RK4 stops this run at
    t = 5 ms, in well under a second), not integrate a blown-up state for minutes. In a
    subprocess with a time limit, so that a hang fails the test instead of stalling the suite."""
    code = textwrap.dedent("""
        import dataclasses
        from slungcli.mission import load_mission_file, scenario_path
        from slungcli.sim.closed_loop import run_loop
        m = load_mission_file(scenario_path(3))
        m = dataclasses.replace(
            m, controller=dataclasses.replace(m.controller, kp=(-1e4, -1e4, -1e4)),
            sim=dataclasses.replace(m.sim, integrator="dop853"))
        result = run_loop(m)
        print(result.status, result.simulated_s)
    """)
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(
        p for p in (str(REPO), os.environ.get("PYTHONPATH")) if p)}
    try:
        proc = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True,
                              text=True, timeout=20, check=False)
    except subprocess.TimeoutExpired:
        pytest.fail("DOP853 on a diverging mission was still running after 20 s")
    assert proc.returncode == 0, proc.stderr
    status, simulated = proc.stdout.split()
    assert status == "diverged" and float(simulated) < 0.1


def test_simulation_is_deterministic() -> None:
    m = mission(1, duration_s=2.0)
    a, b = run_loop(m).record, run_loop(m).record
    for name in ("load_position_m", "cable_direction", "quad_orientation", "thrust_n",
                 "torque_nm", "tension_n"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name))
    assert a.events == b.events and a.metadata == b.metadata
