"""The RK4 loop's per-step extremes (issue 8, A.2), the flush of vanishing state components
(C.1), and the Python reference against its C twin, bit for bit.

Expected extremes come from an independent computation: a run logged at every step (stride 1),
whose sampled values are reduced by numpy over each sample's steps; the full-rate peaks of
scenario 2 are the issue's figures.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from slungcli.log.record import EXTREME_FIELDS, RunRecord
from slungcli.mission import load_mission_file, scenario_path
from slungcli.sim import kernel, stability
from slungcli.sim.closed_loop import run_loop
from slungcli.sim.control import N_CONTROL
from slungcli.sim.model import N_STATE, TINY_STATE, initial_state_vector, parameters
from slungcli.sim.rk4 import MODE_WAYPOINTS, rk4_run
from slungcli.sim.setup import log_stride, n_steps_of, reference_table


def mission(n: int, **sim_changes):
    m = load_mission_file(scenario_path(n))
    return dataclasses.replace(m, sim=dataclasses.replace(m.sim, **sim_changes))


def sampled(rec: RunRecord) -> dict[str, np.ndarray]:
    """The sampled value each extreme bounds, computed here from the record's own fields."""
    return {
        "tension_min_n": rec.tension_n, "tension_max_n": rec.tension_n,
        "thrust_min_n": rec.thrust_n, "thrust_max_n": rec.thrust_n,
        "torque_max_nm": np.sqrt(np.sum(rec.torque_nm ** 2, axis=1)),
        "tilt_max_deg": rec.tilt_deg, "swing_angle_max_deg": rec.swing_angle_deg,
        "load_speed_max_mps": np.sqrt(np.sum(rec.load_velocity_mps ** 2, axis=1)),
        "quad_speed_max_mps": np.sqrt(np.sum(rec.quad_velocity_mps ** 2, axis=1)),
    }


def reduce_blocks(values: np.ndarray, stride: int, name: str) -> np.ndarray:
    """Sample 0: its own step; sample k: steps (k-1)*stride+1 .. k*stride."""
    blocks = values[1:].reshape(-1, stride)
    reduced = blocks.min(axis=1) if name.endswith("_min_n") else blocks.max(axis=1)
    return np.concatenate([values[:1], reduced])


@pytest.mark.parametrize("duration_s", [
    60.0, pytest.param(1.5, marks=pytest.mark.fallback)])
def test_extremes_at_100_hz_are_the_extremes_of_every_step(duration_s: float) -> None:
    full = run_loop(mission(2, duration_s=duration_s, log_rate_hz=1000.0)).record
    rec = run_loop(mission(2, duration_s=duration_s)).record
    assert full.n_samples == 10 * (rec.n_samples - 1) + 1
    values = sampled(full)
    for name in EXTREME_FIELDS:
        # at stride 1 each sample's extreme is its own value
        np.testing.assert_array_equal(getattr(full, name), values[name], err_msg=name)
        np.testing.assert_array_equal(getattr(rec, name), reduce_blocks(values[name], 10, name),
                                      err_msg=name)
        assert np.array_equal(rec.extreme(name), getattr(rec, name))
    # the samples never lie outside their extremes
    for name, value in sampled(rec).items():
        bound = getattr(rec, name)
        assert np.all(value >= bound if name.endswith("_min_n") else value <= bound), name


def test_scenario_2_peaks_between_samples_are_kept() -> None:
    """The issue's figures: 7.264 N and 57.02 N at full rate, 6.748 N and 56.18 N sampled."""
    rec = run_loop(mission(2)).record
    assert rec.tension_n.max() == pytest.approx(6.748, abs=5e-4)
    assert rec.thrust_n.max() == pytest.approx(56.18, abs=5e-3)
    assert rec.tension_max_n.max() == pytest.approx(7.264, abs=5e-4)
    assert rec.thrust_max_n.max() == pytest.approx(57.02, abs=5e-3)
    assert rec.tension_min_n.min() <= rec.tension_n.min()


@pytest.mark.fallback
def test_steps_after_the_last_sample_belong_to_none() -> None:
    """105 steps at stride 10: 11 samples; steps 101..105 go into no row (and overrun none)."""
    m = mission(3, duration_s=0.105)
    full = run_loop(mission(3, duration_s=0.105, log_rate_hz=1000.0)).record
    rec = run_loop(m).record
    assert rec.n_samples == 11 and full.n_samples == 106
    values = sampled(full)
    for name in EXTREME_FIELDS:
        np.testing.assert_array_equal(getattr(rec, name),
                                      reduce_blocks(values[name][:101], 10, name), err_msg=name)


def loop_arrays(n_log: int):
    return dict(carry=np.zeros(8, np.int64), log_x=np.zeros((n_log, N_STATE)),
                log_u=np.zeros((n_log, N_CONTROL)), log_ref=np.zeros((n_log, 9)),
                log_phase=np.zeros(n_log, np.int64), log_tension=np.zeros(n_log),
                log_extremes=np.full((n_log, 9), np.nan), events=np.zeros((64, 3)))


def run_chunked(fn, m, x0: np.ndarray, chunk: int):
    """The loop as simulate runs it, in chunks of `chunk` steps (not a multiple of the stride)."""
    n_steps, stride = n_steps_of(m), log_stride(m)
    mode, table, _ = reference_table(m, n_steps)
    tolerances = np.zeros(3)
    if mode == MODE_WAYPOINTS:
        tolerances[:2] = m.reference.arrival_tolerance_m, m.reference.speed_tolerance_mps
    tolerances[2] = 0.0 if m.sim.allow_load_above else 1.0
    p = parameters(m.vehicle, m.controller).vector
    a = loop_arrays(n_steps // stride + 1)
    x = x0.copy()
    for start in range(0, n_steps + 1, chunk):
        fn(x, p, m.sim.dt_s, start, min(start + chunk, n_steps + 1), n_steps, stride, mode,
           table, tolerances, a["carry"], a["log_x"], a["log_u"], a["log_ref"], a["log_phase"],
           a["log_tension"], a["log_extremes"], a["events"])
    return x, a


def initial(m) -> np.ndarray:
    ini = m.initial_state
    return initial_state_vector(ini.load_position_m, ini.load_velocity_mps, ini.cable_direction,
                                ini.cable_angular_velocity_radps, ini.attitude,
                                ini.body_rate_radps)[0]


def compare(m, x0: np.ndarray, chunk: int = 37) -> None:
    if not kernel.COMPILED:
        pytest.skip("the compiled kernel is not built here: nothing to compare against")
    x_py, a_py = run_chunked(rk4_run, m, x0, chunk)
    x_c, a_c = run_chunked(kernel.rk4_run, m, x0, chunk)
    np.testing.assert_array_equal(x_py, x_c)
    for name in a_py:
        np.testing.assert_array_equal(a_py[name], a_c[name], err_msg=name)
    assert not np.isnan(a_c["log_extremes"]).any()  # every row written


@pytest.mark.parametrize("n", [1, 2, 3])
def test_python_reference_and_c_agree_bit_for_bit(n: int) -> None:
    """Scenario 1 (slack, inversion), 2 (waypoints), 3 (path table), 0.4 s each, log arrays and
    extremes included, run in chunks of 37 steps."""
    m = mission(n, duration_s=0.4)
    compare(m, initial(m))


@pytest.mark.fallback
def test_rk4_run_integrates_each_period_with_the_step_it_is_given() -> None:
    """rk4_run's step argument (the reference integrator's hook): a step that moves the load
    1 m in x and touches nothing else is called once per period (50 periods of 1 ms), with dt
    and the control of that period's start; the log then holds x0 + k * stride m exactly, and the
    loop's default step (RK4) does not run at all."""
    m = mission(3, duration_s=0.05)
    x0 = initial(m)
    calls = []

    def shift(x: np.ndarray, u: np.ndarray, p: np.ndarray, dt: float) -> None:
        calls.append((u.copy(), dt))
        x[0] += 1.0

    x, a = run_chunked(lambda *args: rk4_run(*args, step=shift), m, x0, chunk=7)
    stride = log_stride(m)
    assert len(calls) == 50 and all(dt == m.sim.dt_s for _, dt in calls)
    expected = x0[0] + stride * np.arange(a["log_x"].shape[0])
    np.testing.assert_array_equal(a["log_x"][:, 0], expected)
    np.testing.assert_array_equal(a["log_x"][:, 1:], np.broadcast_to(x0[1:], (6, N_STATE - 1)))
    assert x[0] == x0[0] + 50.0
    for k in range(5):  # the step after sample k starts from its state and holds its control
        np.testing.assert_array_equal(calls[k * stride][0], a["log_u"][k])


def test_flush_of_vanishing_components_is_the_same_in_python_and_c() -> None:
    """A hover state whose errors straddle TINY_STATE: both kernels flush the same ones, and what
    is left is zero or a normal number."""
    m = mission(1, duration_s=0.05)
    x0 = np.zeros(N_STATE)
    x0[2], x0[8], x0[12] = 2.0, -1.0, 1.0
    tiny = TINY_STATE * np.array([0.3, 3.0, 0.99, 1.01, 50.0, 0.5, 2.0, 0.7, 8.0, 0.1])
    x0[[0, 1, 3, 4, 6, 7, 13, 14, 16, 17]] = tiny
    compare(m, x0, chunk=7)
    x_py, a = run_chunked(rk4_run, m, x0, 7)
    # x 0.3 TINY_STATE (moving at most 1e-3 TINY_STATE in a step) is flushed, y 3 TINY_STATE kept
    assert a["log_x"][1][0] == 0.0 and a["log_x"][1][1] != 0.0
    values = np.concatenate([x_py, a["log_x"].ravel(), a["log_u"].ravel()])
    assert not np.any((values != 0) & (np.abs(values) < 2.2e-308))


def test_a_long_hover_has_no_subnormal_numbers() -> None:
    """Issue 8, C.1: 3600 s of scenario 1's hover. Unflushed, the errors, w and the body rates
    decay below 1e-308 (~1e-321 by then) and every step slows down 30x."""
    if not kernel.COMPILED:
        pytest.skip("3.6 million steps need the compiled kernel")
    result = run_loop(mission(1, duration_s=3600.0))
    rec = result.record
    assert result.status == "ok" and rec.time_s[-1] == pytest.approx(3600.0)
    arrays = [getattr(rec, f.name) for f in dataclasses.fields(rec)
              if isinstance(getattr(rec, f.name), np.ndarray)]
    for values in arrays:
        values = np.asarray(values, dtype=float)
        assert not np.any((values != 0) & (np.abs(values) < 2.2e-308))
    # and it did settle: the hover point, hanging, level, to far below a nanometre
    np.testing.assert_allclose(rec.load_position_m[-1], [0.0, 0.0, 2.0], atol=1e-30)
    assert rec.swing_angle_deg[-1] < 1e-20


# ---------------------------------------------------------------------------------------------
# Hover stability in the run (issue 8, A.1)


def unstable_mission(duration_s: float):
    """Scenario 3's path with a 1.5 m cable, a 0.3 kg load, alpha 20 and k_swing -1.0. (The
    issue's k_swing -1.5 with scenario 3's other gains is stable here, at -0.087 1/s; with
    too little swing damping, -1.0, the swing mode grows, at about +0.154 1/s.)"""
    m = mission(3, duration_s=duration_s)
    vehicle = dataclasses.replace(m.vehicle, cable_length_m=1.5, load_mass_kg=0.3)
    controller = dataclasses.replace(m.controller, k_swing=-1.0, alpha=20.0)
    return dataclasses.replace(m, vehicle=vehicle, controller=controller)


@pytest.mark.fallback
def test_an_unstable_hover_is_a_warning_and_metadata_of_the_run() -> None:
    result = run_loop(unstable_mission(0.2))
    meta = result.record.metadata
    m = unstable_mission(0.2)
    report = stability.check_hover(m)
    assert meta["stability_stable"] == "false"
    assert meta["stability_max_real_part_1ps"] == repr(report.max_real_part)
    assert report.max_real_part == pytest.approx(0.154, abs=5e-4)
    frequency = float(meta["stability_swing_frequency_radps"])
    damping = float(meta["stability_swing_damping_ratio"])
    # the swing mode, pendulum (sqrt(g / l) = 2.6 rad/s) and vehicle coupled; growing: damping < 0
    assert 2.0 < frequency < 6.0 and damping < 0.0
    assert meta["stability_swing_damping_ratio"] == repr(report.swing_mode.damping_ratio)
    first = result.warnings[0]
    assert first.startswith("the closed loop is unstable at hover") and "+0.154 1/s" in first
    stability_events = [e for e in result.record.events if e.name == "stability"]
    assert len(stability_events) == 1
    event = stability_events[0]
    assert (event.time_s, event.level, event.message) == (0.0, "warning", first)
    assert result.record.events[0] == event


def test_a_stable_hover_is_metadata_and_no_warning() -> None:
    result = run_loop(mission(3, duration_s=0.1))
    meta = result.record.metadata
    assert meta["stability_stable"] == "true"
    assert float(meta["stability_max_real_part_1ps"]) < 0.0
    assert 0.0 < float(meta["stability_swing_damping_ratio"]) < 1.0
    assert not any("unstable" in w for w in result.warnings)
    assert not any(e.name == "stability" for e in result.record.events)


def test_slung_sim_warns_once_for_an_unstable_hover(call_slung, tmp_path) -> None:
    import yaml

    m = yaml.safe_load(scenario_path(3).read_text())
    m["vehicle"].update(cable_length_m=1.5, load_mass_kg=0.3)
    m["controller"].update(k_swing=-1.0, alpha=20.0)
    m["sim"]["duration_s"] = 0.2
    path = tmp_path / "unstable.yaml"
    path.write_text(yaml.safe_dump(m))
    code, _, err = call_slung("sim", path, "-o", tmp_path / "unstable.mcap")
    assert code == 0, err
    lines = [line for line in err.splitlines() if "unstable at hover" in line]
    assert len(lines) == 1 and lines[0].startswith("warning: ") and "+0.154" in lines[0]
