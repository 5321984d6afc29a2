"""The reference integrator (slungcli/dop853.py): the RK4 run's system (control held over each
period), integrated exactly between the updates.

Expected values come from an analytic solution (a vehicle spinning up under a constant torque
while its load rises at constant acceleration), from convergence (halving the reference's
substep), from the order of RK4's truncation error (x16 per doubling of dt), from scipy's own
adaptive solve_ivp, and from the definition of the per-step extremes (issue 8 A.2) applied to a
full-rate log; never from this code's earlier output.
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

from slungcli.mission import load_mission_file, scenario_path
from slungcli.sim import kernel
from slungcli.sim.closed_loop import run_loop
from slungcli.sim.dop853 import HeldStepper, continuous_control_run, run_mission
from slungcli.sim.model import N_STATE, parameters, quad_velocity, swing_angle_deg, tilt_deg

REPO = Path(__file__).resolve().parents[1]


def mission(n: int, integrator: str = "rk4", **sim_changes):
    m = load_mission_file(scenario_path(n))
    return dataclasses.replace(m, sim=dataclasses.replace(m.sim, integrator=integrator,
                                                          **sim_changes))


def load_gap_m(a, b) -> np.ndarray:
    return np.linalg.norm(np.asarray(a) - np.asarray(b), axis=1)


# ---------------------------------------------------------------------------------------------
# The stepper against an analytic solution


def test_stepper_matches_an_analytic_spin_up() -> None:
    """Load hanging straight below (r = -e3, w = 0), body z up, yaw rate W0 and a constant yaw
    torque tau: the body spins up about z, W(t) = W0 + (tau / Jz) t, q = (cos th/2, 0, 0,
    sin th/2) with th = W0 t + tau t^2 / (2 Jz), while thrust T lifts both bodies at
    a = T / m - g. Over one 0.25 s period (6.6 rad of yaw) one 8th-order step cannot meet the
    tolerances: the stepper must split it, and end on the analytic state to 1e-12."""
    m = load_mission_file(scenario_path(3))
    p = np.ascontiguousarray(parameters(m.vehicle, m.controller).vector)
    m_total = m.vehicle.quad_mass_kg + m.vehicle.load_mass_kg
    jz = m.vehicle.inertia_kgm2[2]
    g = m.vehicle.gravity_mps2
    thrust_n, tau_nm, w0_radps, vz0_mps, t_s = 13.0, 0.2, 20.0, 0.5, 0.25
    x = np.zeros(N_STATE)
    x[5] = vz0_mps
    x[8] = -1.0
    x[12] = 1.0
    x[18] = w0_radps
    u = np.zeros(10)
    u[6], u[9] = thrust_n, tau_nm
    stepper = HeldStepper(p)
    stepper.advance(x, u, t_s)
    a = thrust_n / m_total - g
    theta = w0_radps * t_s + 0.5 * tau_nm / jz * t_s**2
    expected = np.zeros(N_STATE)
    expected[2], expected[5] = vz0_mps * t_s + 0.5 * a * t_s**2, vz0_mps + a * t_s
    expected[8] = -1.0
    expected[12], expected[15] = math.cos(theta / 2), math.sin(theta / 2)
    expected[18] = w0_radps + tau_nm / jz * t_s
    np.testing.assert_allclose(x, expected, rtol=0, atol=1e-12)
    assert stepper.max_substeps_used > 1


# ---------------------------------------------------------------------------------------------
# RK4 against the reference: the same system, so only RK4's truncation error is left


@pytest.fixture(scope="module")
def first_20s():
    """Scenario 3's first 20 s (the start-up transient, where continuous and held control
    differed most: 1.053 mm at t = 0.95 s), RK4 and the reference."""
    return run_loop(mission(3, duration_s=20.0)), run_loop(mission(3, "dop853", duration_s=20.0))


def test_rk4_agrees_with_the_reference_on_scenario_3(first_20s) -> None:
    """Issue 8 D: RK4 and the reference agree to 1e-6 m in load position (the full 240 s run:
    test_rk4_agrees_with_the_reference_on_all_of_scenario_3)."""
    rk, ref = first_20s
    assert ref.status == rk.status == "ok"
    assert ref.record.metadata["integrator"] == "dop853"
    np.testing.assert_array_equal(rk.record.time_s, ref.record.time_s)
    gap = load_gap_m(rk.record.load_position_m, ref.record.load_position_m)
    assert gap.max() < 1e-6, f"max {gap.max():.3g} m at t = {rk.record.time_s[gap.argmax()]} s"
    np.testing.assert_allclose(rk.record.quad_position_m, ref.record.quad_position_m, rtol=0,
                               atol=1e-6)


@pytest.mark.skipif(os.environ.get("SLUNG_FULL_REFERENCE") != "1",
                    reason="the full 240 s reference run takes ~15 s: SLUNG_FULL_REFERENCE=1")
def test_rk4_agrees_with_the_reference_on_all_of_scenario_3() -> None:
    """The acceptance run: the whole of scenario 3 (240.28 s, 240,280 control periods)."""
    rk, ref = run_loop(mission(3)), run_loop(mission(3, "dop853"))
    assert ref.status == rk.status == "ok"
    assert ref.simulated_s == rk.simulated_s
    gap = load_gap_m(rk.record.load_position_m, ref.record.load_position_m)
    assert gap.max() < 1e-6, f"max {gap.max():.3g} m at t = {rk.record.time_s[gap.argmax()]} s"


def test_the_difference_is_rk4s_fourth_order_error() -> None:
    """RK4 against the reference at the same dt, both flying the same (held) system: the gap
    is RK4's truncation error, O(dt^4), so doubling dt multiplies it by 16. A reference of a
    different system (continuous control) would show O(dt) instead; a wrong reference, no order."""
    gaps = []
    for dt in (0.008, 0.004, 0.002):
        rk = run_loop(mission(3, duration_s=3.0, dt_s=dt, log_rate_hz=25.0)).record
        ref = run_mission(mission(3, duration_s=3.0, dt_s=dt, log_rate_hz=25.0))
        gaps.append(load_gap_m(rk.load_position_m, ref[0][:, :3]).max())
    ratios = np.array(gaps[:-1]) / np.array(gaps[1:])
    np.testing.assert_allclose(ratios, 16.0, rtol=0.1)


def test_the_reference_is_converged() -> None:
    """Halving its substep (two per control period instead of one) or tightening its tolerances
    100-fold changes the reference by less than 1e-9 m (it changes by ~1e-14 m: round-off)."""
    m = mission(3, duration_s=5.0)
    base = run_mission(m)[0]
    for options in ({"min_substeps": 2}, {"rtol": 1e-14, "atol": 1e-14}):
        other = run_mission(m, **options)[0]
        assert load_gap_m(base[:, :3], other[:, :3]).max() < 1e-9, options
        np.testing.assert_allclose(base, other, rtol=0, atol=1e-9, err_msg=str(options))


def test_the_reference_runs_the_same_loop_as_rk4() -> None:
    """Scenario 2's waypoints (arrival switching at every period) and its violent transient: the
    same waypoint arrival times and events as RK4, and the state within 1e-6 m."""
    rk, ref = run_loop(mission(2, duration_s=30.0)), run_loop(mission(2, "dop853", duration_s=30.0))
    assert rk.waypoint_arrivals_s and ref.waypoint_arrivals_s == rk.waypoint_arrivals_s
    assert [(e.time_s, e.name) for e in ref.record.events] == [
        (e.time_s, e.name) for e in rk.record.events]
    assert load_gap_m(rk.record.load_position_m, ref.record.load_position_m).max() < 1e-6


def test_simulated_time_is_the_last_step_for_both_integrators() -> None:
    """The last step taken times dt (1.234 s for 1.2345 s at 1 ms), not the last log sample
    (1.23 s): the same for RK4 and the reference (issue 8 E: 240.27 s against 240.28 s)."""
    rk, ref = run_loop(mission(3, duration_s=1.2345)), run_loop(mission(3, "dop853",
                                                                        duration_s=1.2345))
    assert rk.simulated_s == ref.simulated_s == 1234 * 0.001
    assert ref.record.metadata["simulated_s"] == rk.record.metadata["simulated_s"]


def test_a_diverging_run_stops_at_the_same_step_as_rk4() -> None:
    m = mission(3, duration_s=1.0)
    m = dataclasses.replace(m, controller=dataclasses.replace(m.controller, kp=(-1e4,) * 3))
    rk = run_loop(m)
    ref = run_loop(dataclasses.replace(m, sim=dataclasses.replace(m.sim, integrator="dop853")))
    assert rk.status == ref.status == "diverged"
    assert ref.simulated_s == rk.simulated_s and ref.divergence == rk.divergence
    assert ref.record.n_samples == rk.record.n_samples


# ---------------------------------------------------------------------------------------------
# Per-step extremes (issue 8 A.2)


def test_extremes_are_those_of_the_full_rate_samples() -> None:
    """Scenario 2's first 3 s logged at every period (stride 1) and at 100 Hz (stride 10): the
    log rate does not change the run; at stride 1 each extreme is the sample's own value; at
    stride 10, sample k's extremes are the min / max of full-rate samples 10(k-1)+1 .. 10k
    (sample 0: its own)."""
    full = run_mission(mission(2, duration_s=3.0, log_rate_hz=1000.0))
    coarse = run_mission(mission(2, duration_s=3.0))
    fx, fu, ft, fe = full[0], full[1], full[4], full[5]
    l = load_mission_file(scenario_path(2)).vehicle.cable_length_m
    values = np.column_stack([
        ft, ft, fu[:, 6], fu[:, 6], np.linalg.norm(fu[:, 7:10], axis=1),
        tilt_deg(fx[:, 12:16]), swing_angle_deg(fx[:, 6:9]),
        np.linalg.norm(fx[:, 3:6], axis=1), np.linalg.norm(quad_velocity(fx, l), axis=1)])
    np.testing.assert_allclose(fe, values, rtol=1e-13, atol=1e-12)
    cx, ce = coarse[0], coarse[5]
    np.testing.assert_array_equal(cx, fx[::10])
    assert ce.shape == (cx.shape[0], 9)
    is_min = np.array([True, False, True, False, False, False, False, False, False])
    np.testing.assert_array_equal(ce[0], fe[0])
    for k in range(1, ce.shape[0]):
        window = fe[10 * (k - 1) + 1:10 * k + 1]
        expected = np.where(is_min, window.min(axis=0), window.max(axis=0))
        np.testing.assert_array_equal(ce[k], expected, err_msg=f"sample {k}")
    # the peaks between samples are there: scenario 2's start-up thrust and tension peaks
    assert ce[:, 1].max() == ft.max() > coarse[4].max()
    assert ce[:, 3].max() == fu[:, 6].max() > coarse[1][:, 6].max()


# ---------------------------------------------------------------------------------------------
# The hold's effect: continuous control is a different system, O(dt) away


def test_continuous_control_run_agrees_with_scipy_solve_ivp() -> None:
    """The fixed-step DOP853 with the controller at every stage against scipy's adaptive
    solve_ivp (DOP853, rtol 1e-11) on the same continuous system, scenario 3's first 1.5 s."""
    from scipy.integrate import solve_ivp

    from slungcli.planning.path import plan_path
    from slungcli.sim.model import initial_state_vector

    m = mission(3, duration_s=1.5)
    t, load = continuous_control_run(m)
    p = np.ascontiguousarray(parameters(m.vehicle, m.controller).vector)
    traj = plan_path(m.reference, m.vehicle)
    ini = m.initial_state
    x0, _ = initial_state_vector(ini.load_position_m, ini.load_velocity_mps, ini.cable_direction,
                                 ini.cable_angular_velocity_radps, ini.attitude,
                                 ini.body_rate_radps)
    u, dx = np.zeros(10), np.zeros(N_STATE)

    def rhs(time_s: float, x: np.ndarray) -> np.ndarray:
        pr, vr, ar = traj.evaluate(np.array([time_s]))
        kernel.control(np.ascontiguousarray(x), np.concatenate([pr[0], vr[0], ar[0]]), p, u)
        kernel.plant_derivative(np.ascontiguousarray(x), u[6], u[7], u[8], u[9], p, dx)
        return dx.copy()

    sol = solve_ivp(rhs, (0.0, t[-1]), x0, method="DOP853", rtol=1e-11, atol=1e-12, t_eval=t)
    assert sol.success
    assert load_gap_m(load, sol.y[:3].T).max() < 1e-9


def test_holding_the_control_is_a_first_order_effect() -> None:
    """Continuous control against control held over dt (RK4, equal to the held reference to
    ~1e-12 m): the gap halves with dt (~1.05 mm at 1 ms, docs/models.md). The continuous run is
    converged: halving its step changes it by < 1e-9 m."""
    m = mission(3, duration_s=3.0)
    _, continuous = continuous_control_run(m)
    _, finer = continuous_control_run(m, step_s=0.0005)
    assert load_gap_m(continuous, finer).max() < 1e-9
    gaps = []
    for dt in (0.002, 0.001, 0.0005, 0.00025):
        held = run_loop(mission(3, duration_s=3.0, dt_s=dt)).record
        gaps.append(load_gap_m(held.load_position_m, continuous).max())
    ratios = np.array(gaps[:-1]) / np.array(gaps[1:])
    np.testing.assert_allclose(ratios, 2.0, rtol=0.05)
    assert 0.5e-3 < gaps[1] < 2e-3  # the 1.053 mm, from the earlier solve_ivp reference


# ---------------------------------------------------------------------------------------------
# The pure-Python fallback


def test_pure_python_reference_gives_the_same_numbers(tmp_path: Path) -> None:
    """The reference with the pure-Python plant and controller (SLUNG_PURE_PYTHON=1, in a
    subprocess) and with the compiled ones: bit-identical (the C port is)."""
    if not kernel.COMPILED:
        pytest.skip("the compiled kernel is not built here: nothing to compare against")
    out = tmp_path / "pure.npz"
    code = textwrap.dedent(f"""
        import dataclasses, numpy as np
        from slungcli.sim import kernel
        from slungcli.sim.dop853 import run_mission
        from slungcli.mission import load_mission_file, scenario_path
        assert not kernel.COMPILED
        m = load_mission_file(scenario_path(3))
        m = dataclasses.replace(m, sim=dataclasses.replace(m.sim, duration_s=0.3))
        run = run_mission(m)
        np.savez({str(out)!r}, x=run[0], u=run[1], extremes=run[5])
    """)
    env = {**os.environ, "SLUNG_PURE_PYTHON": "1",
           "PYTHONPATH": os.pathsep.join(p for p in (str(REPO), os.environ.get("PYTHONPATH"))
                                         if p)}
    proc = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True,
                          timeout=120, check=False)
    assert proc.returncode == 0, proc.stderr
    compiled = run_mission(mission(3, duration_s=0.3))
    pure = np.load(out)
    np.testing.assert_array_equal(pure["x"], compiled[0])
    np.testing.assert_array_equal(pure["u"], compiled[1])
    np.testing.assert_array_equal(pure["extremes"], compiled[5])
