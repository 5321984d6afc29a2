"""Issue 17 B.1: the snap of a slack cable is located in time, within the step.

The bodies are thrown apart on a slack cable at t = 0 (the quadrotor 0.8 l from the load,
climbing away from it), so nothing but the contact depends on where the steps fall: the
controller runs at 250 Hz (every 8, 4 or 2 steps of 0.5, 1 or 2 ms), and between the contact
and the step's end the flow is the same whatever dt. The expected values come from the jump map's
formulas (realism.md, RotorTM) and from free flight, never from the simulator's output.
"""

from __future__ import annotations

import numpy as np
import pytest

import slungcli as slung
from slungcli.sim import kernel
from slungcli.sim.flight import W_SLACK
from slungcli.sim.rk4 import C_EVENTS, C_STATUS, EV_SNAP, EV_SNAP_ENERGY, ST_RUNNING, loop_buffers
from slungcli.sim.rk4 import rk4_run as python_rk4_run
from slungcli.sim.setup import _Setup

M_Q, M_L, L_CABLE = 1.0, 0.146, 0.65  # the scenarios' vehicle (Table I)
MU = M_Q * M_L / (M_Q + M_L)


def _thrown_apart(dt_s: float, duration_s: float = 0.2) -> _Setup:
    m = slung.scenario(1).with_values({
        "cable.model": "hybrid", "controller.rate_hz": 250.0, "sim.dt_s": dt_s,
        "sim.duration_s": duration_s, "sim.log_rate_hz": 1.0 / dt_s,
        "reference": {"kind": "hover", "position_m": [0.0, 0.0, 0.0]},
        "initial_state": {"load_position_m": [0.0, 0.0, 0.0]}})
    setup = _Setup(m)
    x, work = setup.flight.x, setup.flight.work
    # slack: the quadrotor straight above the load at 0.8 l, moving up and sideways away from it
    x[19:22] = x[0:3] + np.array([0.0, 0.0, 0.8 * L_CABLE])
    x[22:25] = x[3:6] + np.array([0.4, -0.2, 1.5])
    work[W_SLACK] = 1.0
    return setup


def _fly(setup: _Setup, run=kernel.rk4_run):
    """The whole run in one kernel call, one sample per step: the logged states, flight log
    rows (the quadrotor's slots), the control held over each step, and the snap events
    (step after the snap, impulse, energy)."""
    inputs = setup.flight
    n = setup.n_steps
    (log_x, log_u, log_ref, log_phase, log_tension, log_extremes, events,
     carry) = loop_buffers(n + 1)
    x = inputs.x.copy()
    flight = inputs.chunk(0, n + 1, n + 1)
    run(x, setup.p, setup.dt, 0, n + 1, n, 1, setup.mode, setup.table_rows(0, n + 1),
        setup.tolerances, carry, log_x, log_u, log_ref, log_phase, log_tension, log_extremes,
        events, flight=flight)
    assert carry[C_STATUS] == ST_RUNNING
    rows = events[: int(carry[C_EVENTS])]
    snaps = [(int(a[0]), float(a[2]), float(b[2])) for a, b in
             zip(rows[rows[:, 1] == EV_SNAP], rows[rows[:, 1] == EV_SNAP_ENERGY], strict=True)]
    return log_x, flight.log_flight, log_u, snaps


def test_the_snap_loses_the_same_energy_and_impulse_at_any_step():
    """dt 0.5, 1 and 2 ms: one snap, its impulse and energy lost the same to 1e-6 relative
    (applied after the step, as before issue 17, they differed by the overshoot |n . dv| dt:
    percents), and the energy is the jump map's 1/2 mu (n . dv)^2 of the impulse mu |n . dv|."""
    found = []
    for dt in (0.5e-3, 1e-3, 2e-3):
        *_, snaps = _fly(_thrown_apart(dt))
        assert len(snaps) == 1
        # the C twin and the Python reference: the same bits
        *_, python_snaps = _fly(_thrown_apart(dt), python_rk4_run)
        assert python_snaps == snaps
        found.append(snaps[0])
    impulses = np.array([s[1] for s in found])
    energies = np.array([s[2] for s in found])
    assert impulses[0] > 0.1 and energies[0] > 0.01  # a real jerk
    np.testing.assert_allclose(impulses, impulses[1], rtol=1e-6, atol=0)
    np.testing.assert_allclose(energies, energies[1], rtol=1e-6, atol=0)
    # impulse = m_l |dv_l| = mu |n . dv| and energy = 1/2 mu (n . dv)^2, so energy = J^2 / 2 mu
    np.testing.assert_allclose(energies, impulses**2 / (2.0 * MU), rtol=1e-12)


def _free_flight_step(setup: _Setup, log_x, quad, log_u, i: int) -> np.ndarray:
    """Step i flown again from its logged start with the cable slack throughout (the Python
    reference's RK4 step with the control the step held)."""
    from slungcli.sim.flight import L_QUAD_POSITION, L_QUAD_VELOCITY, N_FLIGHT_STATE
    from slungcli.sim.rk4 import flight_rk4_stepper

    x = np.zeros(N_FLIGHT_STATE)
    x[:19] = log_x[i]
    x[19:22], x[22:25] = quad[i, L_QUAD_POSITION], quad[i, L_QUAD_VELOCITY]
    flight_rk4_stepper()(x, log_u[i], np.zeros(4), np.zeros(6), 1, setup.p,
                         setup.flight.fp, setup.dt)
    return x


@pytest.mark.parametrize("dt_s", [0.5e-3, 2e-3])
def test_across_the_snap_step_momentum_and_the_centre_of_mass_follow_free_flight(dt_s):
    """Without drag the cable's impulse is internal: the snap step ends with the total momentum
    and the centre of mass of the same step flown slack (the thrust and gravity are the same:
    the attitude does not feel the cable), to 1e-12. Applied after the step, the snap pulled
    the quadrotor back by the overshoot: the centre of mass jumped by m_q / m of it."""
    from slungcli.sim.flight import L_QUAD_POSITION, L_QUAD_VELOCITY

    setup = _thrown_apart(dt_s)
    log_x, quad, log_u, snaps = _fly(setup)
    ((step, _, _),) = snaps
    i = step - 1  # the snap came within step i -> i + 1
    free = _free_flight_step(setup, log_x, quad, log_u, i)
    m = M_Q + M_L
    com_free = (M_L * free[0:3] + M_Q * free[19:22]) / m
    mom_free = M_L * free[3:6] + M_Q * free[22:25]
    com = (M_L * log_x[i + 1, 0:3] + M_Q * quad[i + 1, L_QUAD_POSITION]) / m
    mom = M_L * log_x[i + 1, 3:6] + M_Q * quad[i + 1, L_QUAD_VELOCITY]
    np.testing.assert_allclose(mom, mom_free, rtol=0, atol=1e-12)
    np.testing.assert_allclose(com, com_free, rtol=0, atol=1e-12)
    # and the free step did pass the cable's length: the snap was inside the step
    assert np.linalg.norm(free[0:3] - free[19:22]) > L_CABLE
    assert np.linalg.norm(log_x[i, 0:3] - quad[i, L_QUAD_POSITION]) < L_CABLE
    # taut after it: the quadrotor l from the load
    assert np.linalg.norm(log_x[i + 1, 0:3] - quad[i + 1, L_QUAD_POSITION]) == pytest.approx(
        L_CABLE, rel=1e-12)
