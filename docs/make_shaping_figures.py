"""The figures and numbers of docs/shaping.md (issue 18): the shapers' sensitivity curves, the
residual swing of shaped against smooth timing on scenario 3's path, and fast-delivery beside
the paper's constant-speed plan and the fastest smooth timing.

    .venv/bin/python docs/make_shaping_figures.py     # writes docs/*.png, prints the tables
"""

from __future__ import annotations

from pathlib import Path

import matplotlib
import numpy as np

matplotlib.use("Agg")
import matplotlib.pyplot as plt

import slungcli as slung
from slungcli.planning import shaping

DOCS = Path(__file__).resolve().parent
MISSIONS = DOCS.parent / "missions"


def sensitivity_figure() -> None:
    ratios = np.linspace(0.5, 1.5, 401)
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.2), dpi=100)
    for ax, zeta in zip(axes, (0.0, 0.205), strict=True):
        for name, colour in (("zv", "C0"), ("zvd", "C1"), ("ei", "C2")):
            sh = shaping.design(name, 6.148, zeta)
            ax.plot(ratios, 100 * shaping.sensitivity(sh, ratios), color=colour,
                    label=f"{name.upper()} (+{sh.span_s / sh.damped_period_s:.2f} T_d)")
        ax.axhline(5.0, color="0.5", ls=":", lw=1)
        ax.axvspan(0.9, 1.1, color="0.9", zorder=0)
        ax.set_xlabel("actual / design frequency")
        ax.set_ylabel("residual vibration [% of unshaped]")
        ax.set_title(f"damping ratio {zeta:g}" + (" (scenario 3's swing mode)" if zeta else ""))
        ax.set_ylim(0, 100)
        ax.grid(alpha=0.3)
        ax.legend()
    fig.suptitle("Input shaper sensitivity: V(w) = exp(-zeta w t_N) |sum A_i exp((zeta w + j w_d)"
                 " t_i)|")
    fig.tight_layout()
    fig.savefig(DOCS / "shaping-sensitivity.png")
    plt.close(fig)


def _residual(m) -> tuple[float, float]:
    run = slung.simulate(m)
    duration = slung.plan(m).duration_s
    return float(run.swing_angle_deg[run.t >= duration].max()), duration


def residual_table() -> None:
    base = slung.scenario(3).with_values({"initial_state.load_position_m": [0.0, 0.0, 0.0],
                                          "sim.duration_s": 40.0})
    modes = slung.check(base).report
    slow = modes.modes[0]
    print("| speed, accel | timing | duration (s) | residual swing (deg) | ratio to smooth |")
    print("|---|---|---|---|---|")
    for speed, accel in ((2.0, 1.0), (4.0, 4.0), (8.0, 8.0)):
        keys = {"reference.timing.speed_mps": speed, "reference.timing.max_accel_mps2": accel}
        smooth, t0 = _residual(base.with_values({**keys, "reference.timing.profile": "smooth"}))
        print(f"| {speed:g} m/s, {accel:g} m/s^2 | smooth | {t0:.2f} | {smooth:.4f} | 1 |")
        rows = [(f"{n.upper()} on the swing mode (6.15 rad/s)", {"reference.timing.shaper": n})
                for n in shaping.SHAPERS]
        rows.append(("ZVD on the position mode (0.99 rad/s)", {
            "reference.timing.shaper": "zvd",
            "reference.timing.swing_frequency_radps": slow.frequency_radps,
            "reference.timing.swing_damping_ratio": slow.damping_ratio}))
        for label, extra in rows:
            value, t = _residual(base.with_values({**keys, **extra,
                                                   "reference.timing.profile": "shaped"}))
            print(f"| | {label} | {t:.2f} | {value:.4f} | {value / smooth:.3f} |")
    print()
    print("cable 10 % longer than the shaper's model (0.715 m), 8 m/s and 8 m/s^2:")
    print("| shaper | on the swing mode | on the position mode |")
    print("|---|---|---|")
    longer = base.with_values({"vehicle.cable_length_m": 0.715,
                               "reference.timing.speed_mps": 8.0,
                               "reference.timing.max_accel_mps2": 8.0,
                               "reference.timing.profile": "shaped"})
    swing = modes.swing_mode
    for name in shaping.SHAPERS:
        out = []
        for mode in (swing, slow):
            value, _ = _residual(longer.with_values({
                "reference.timing.shaper": name,
                "reference.timing.swing_frequency_radps": mode.frequency_radps,
                "reference.timing.swing_damping_ratio": mode.damping_ratio}))
            out.append(f"{value:.4f}")
        print(f"| {name.upper()} | {out[0]} | {out[1]} |")


def fast_delivery_figure() -> None:
    fast = slung.load_mission(MISSIONS / "fast-delivery.yaml")
    paper = fast.with_values({"reference.timing.profile": "constant-speed",
                              "reference.timing.speed_mps": 0.1,
                              "reference.timing.max_accel_mps2": None,
                              "reference.timing.shaper": None,
                              "reference.timing.swing_frequency_radps": None,
                              "reference.timing.swing_damping_ratio": None,
                              "sim.duration_s": 200.0})
    smooth, _ = slung.fastest(fast.with_values({"reference.timing.profile": "smooth",
                                                "reference.timing.shaper": None,
                                                "reference.timing.swing_frequency_radps": None,
                                                "reference.timing.swing_damping_ratio": None}),
                              ["swing.peak_deg=5"], profile="smooth")
    cases = (("paper: constant speed 0.1 m/s", paper, "C7"),
             ("fastest smooth within 5 deg", smooth, "C0"),
             ("fast-delivery: fastest ZVD-shaped within 5 deg", fast, "C1"))
    fig, axes = plt.subplots(1, 3, figsize=(15, 4.4), dpi=100)
    print("\n| plan | duration (s) | swing peak (deg) | residual after the reference (deg) |")
    print("|---|---|---|---|")
    for label, m, colour in cases:
        run = slung.simulate(m)
        duration = slung.plan(m).duration_s
        t, swing = run.t, run.swing_angle_deg
        ref = run.reference_position
        progress = np.linalg.norm(ref - ref[0], axis=1) / np.linalg.norm(ref[-1] - ref[0])
        axes[0].plot(np.maximum(t, 1e-2), progress, color=colour,
                     label=f"{label} ({duration:.1f} s)")
        axes[1].plot(np.maximum(t, 1e-2), swing, color=colour, label=label)
        after = t >= duration
        axes[2].plot(t[after] - duration, swing[after], color=colour, label=label)
        print(f"| {label} | {duration:.2f} | {swing.max():.3f} | {swing[after].max():.4f} |")
    axes[0].set_ylabel("straight-line progress to the final point")
    axes[1].set_ylabel("swing angle [deg]")
    axes[1].axhline(5.0, color="C3", ls="--", lw=1, label="5 deg")
    for ax in axes[:2]:
        ax.set_xscale("log")
        ax.set_xlabel("time [s]")
    axes[2].set_xlim(0, 10)
    axes[2].set_xlabel("time after the reference ends [s]")
    axes[2].set_ylabel("swing angle [deg]")
    for ax in axes:
        ax.grid(alpha=0.3, which="both")
        ax.legend(fontsize=8)
    fig.suptitle("scenario 3's path: the paper's constant-speed plan, the fastest smooth timing "
                 "and fast-delivery (closed loop)")
    fig.tight_layout()
    fig.savefig(DOCS / "fast-delivery.png")
    plt.close(fig)


if __name__ == "__main__":
    sensitivity_figure()
    residual_table()
    fast_delivery_figure()
