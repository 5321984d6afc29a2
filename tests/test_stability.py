"""Linear stability at hover (`check_hover`, `slung check`) and the sign of the swing damping.

The references are independent of slungcli: the x-plane characteristic polynomial with perfect
attitude (ERRATA), l m_q s^4 - k_w m s^3 + 2 g m s^2 - g k_d m s - g k_p m, and its roots;
the printed eq. (12) sign corresponds to +k_w in it, with poles +2.16 +- 5.70j.
Derivation (x plane, perfect attitude so F = f^n, linearised at hanging): the load obeys
x'' = -g theta (theta = r1), the cable m_q l theta'' = -(f_x + m g theta), and
f_x = m(-k_w theta' + k_p x + k_d x' + g theta) (w_y = -theta'); eliminating theta = -s^2 x / g
gives the polynomial.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from slungcli.mission import HoverReference, InitialState, load_mission_file, scenario_path
from slungcli.sim.closed_loop import run_loop
from slungcli.sim.stability import check_hover

M_Q, M_L, L, G = 1.0, 0.146, 0.65, 9.81
M = M_Q + M_L
K_W, K_P, K_D = -2.0, -1.75, -1.5  # the paper's x gains


def x_plane_polynomial(k_w: float = K_W) -> np.ndarray:
    return np.array([L * M_Q, -k_w * M, 2 * G * M, -G * K_D * M, -G * K_P * M])


@pytest.fixture(scope="module")
def scenario3():
    return load_mission_file(scenario_path(3))


def with_controller(mission, **changes):
    return dataclasses.replace(mission, controller=dataclasses.replace(mission.controller,
                                                                       **changes))


def test_x_plane_polynomial_is_stable_with_the_errata_sign() -> None:
    roots = np.roots(x_plane_polynomial())
    assert np.all(roots.real < -0.3)


def test_printed_sign_puts_the_swing_poles_at_plus_2_16() -> None:
    """Replacing -k_w by +k_w (the printed eq. 12 in the yz plane): poles +2.16 +- 5.70j."""
    roots = np.roots(x_plane_polynomial(-K_W))
    unstable = roots[roots.real > 0]
    assert len(unstable) == 2
    np.testing.assert_allclose(sorted(unstable, key=lambda z: z.imag)[1], 2.16 + 5.70j,
                               atol=0.01)


def test_stiff_attitude_loop_approaches_the_perfect_attitude_poles(scenario3) -> None:
    """alpha 1000, k_Omega 6.6: each root of the polynomial appears twice (x and y planes) among
    check_hover's eigenvalues, within a few % (the attitude loop is fast but not infinitely)."""
    report = check_hover(with_controller(scenario3, alpha=1000.0, k_rate=6.6))
    assert report.stable
    for root in np.roots(x_plane_polynomial()):
        close = np.abs(report.eigenvalues - root) / abs(root) < 0.03
        assert close.sum() == 2, (root, report.eigenvalues)
    swing = report.swing_mode.eigenvalue
    assert abs(abs(swing) - 5.62) / 5.62 < 0.03  # |-1.39 +- 5.44j| = 5.62 rad/s


def test_flipping_k_swing_gives_the_printed_form_poles(scenario3) -> None:
    """k_swing = +2 (the anti-damping sign, in both planes through the API) with a stiff
    attitude loop: unstable, with a pair near +2.16 +- 5.70j in each plane."""
    report = check_hover(with_controller(scenario3, k_swing=+2.0, alpha=1000.0, k_rate=6.6))
    assert not report.stable
    close = np.abs(report.eigenvalues - (2.16 + 5.70j)) < 0.03 * abs(2.16 + 5.70j)
    assert close.sum() == 2


@pytest.mark.parametrize("k_rate", np.logspace(-2, 1.5, 15))
def test_paper_alpha_3_is_unstable_for_every_k_rate(scenario3, k_rate: float) -> None:
    report = check_hover(with_controller(scenario3, alpha=3.0, k_rate=float(k_rate)))
    assert not report.stable
    assert report.max_real_part > 0


def test_alpha_20_with_damping_ratio_half_is_stable(scenario3) -> None:
    # k_Omega = 2 zeta sqrt(alpha J_x), zeta = 0.5 (ERRATA)
    k_rate = 2 * 0.5 * np.sqrt(20.0 * 0.04352)
    assert k_rate == pytest.approx(0.933, abs=1e-3)
    report = check_hover(with_controller(scenario3, alpha=20.0, k_rate=k_rate))
    assert report.stable
    assert report.max_real_part < -0.1
    np.testing.assert_allclose(report.hover_point_m, [15.0, -10.0, 3.0])


@pytest.mark.parametrize("k_rate,stable", [(0.1, False), (0.2, True), (0.5, True), (1.5, True),
                                           (3.0, True), (3.3, False), (5.0, False)])
def test_alpha_20_stability_window(scenario3, k_rate: float, stable: bool) -> None:
    """Stable for k_Omega in about 0.18..3.1 (ERRATA), unstable outside."""
    report = check_hover(with_controller(scenario3, alpha=20.0, k_rate=k_rate))
    assert report.stable is stable


# ---------------------------------------------------------------------------------------------
# A yz-plane swing in closed loop


def swing_run(scenario3, w):
    m = dataclasses.replace(scenario3, reference=HoverReference((0.0, 0.0, 1.0)),
                            initial_state=InitialState((0.0, 0.0, 1.0),
                                                       cable_angular_velocity_radps=w),
                            sim=dataclasses.replace(scenario3.sim, duration_s=10.0))
    result = run_loop(m)
    assert result.status == "ok"
    return result.record


def test_yz_plane_swing_is_damped_like_the_xz_plane_swing(scenario3) -> None:
    """A swing started in the yz plane (w = [w_x, 0, 0] at hanging) dies out, and exactly as the
    xz-plane swing does: the closed loop is symmetric under a 90 deg turn about z. (A quarter
    turn maps w = [0, w, 0] to [-w, 0, 0], r1 to r2, x to y.) With the printed eq. (12) sign the
    yz swing would grow (poles +2.16 +- 5.70j): neither check would pass."""
    xz = swing_run(scenario3, (0.0, 0.5, 0.0))
    yz = swing_run(scenario3, (-0.5, 0.0, 0.0))
    r2, t = yz.cable_direction[:, 1], yz.time_s
    envelope = [np.abs(r2[(t >= a) & (t < a + 2.0)]).max() for a in (0.0, 2.0, 4.0, 6.0, 8.0)]
    assert envelope[0] > 0.05
    assert np.all(np.diff(envelope) < 0)
    assert envelope[-1] < 0.05 * envelope[0]
    assert np.abs(yz.cable_direction[:, 0]).max() < 1e-12  # it stays in the yz plane
    np.testing.assert_allclose(yz.cable_direction[:, 1], xz.cable_direction[:, 0], atol=1e-12)
    np.testing.assert_allclose(yz.load_position_m[:, 1], xz.load_position_m[:, 0], atol=1e-12)


# ---------------------------------------------------------------------------------------------
# slung check


def test_slung_check_scenario_3_is_stable(call_slung) -> None:
    code, out, err = call_slung("check", "--scenario", "3")
    assert code == 0, err
    assert "STABLE" in out and "UNSTABLE" not in out


def test_slung_check_alpha_3_is_unstable(call_slung, write_mission) -> None:
    text = scenario_path(3).read_text().replace("alpha: 20.0", "alpha: 3.0")
    assert "alpha: 3.0" in text
    code, out, err = call_slung("check", write_mission(text))
    assert code == 1, err
    assert "UNSTABLE" in out
