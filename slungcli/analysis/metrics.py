"""The registry of metric names: each metric's unit, heading, description and when it is
undefined (`METRICS`, `metric_info`, `metric_names`).

Metrics of one run: swing, cable tension, thrust and attitude, tracking, effort.

Every metric is a small function of a `RunRecord` (plus the parameters it needs) with its unit
in its name; `compute_metrics` collects them under stable dotted names (`swing.peak_deg`, ...)
that the table, the JSON document, the JUnit report and the pass/fail criteria all use. `METRICS`
is the registry of those names with their unit, heading and a one-line description.

Conventions the functions share:
- Signals are treated as piecewise linear between samples, and every integral or average is
  time-weighted (trapezoid), so results depend on the log rate only through that interpolation.
- Crossing times (settling, slack, inversion) are interpolated linearly between the two samples
  that straddle the threshold.
- A metric that is not defined for a run (no swing peaks, a waypoint never reached, a mass the
  mission does not give) is None in the output; NaN is used only internally.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from typing import Any

# ---------------------------------------------------------------------------------------------
# The registry of metric names

HEADINGS = ("Stability", "Swing", "Cable tension", "Thrust and attitude", "Motors", "Tracking",
            "Speed", "Wind and sensors", "Delivery", "Effort")


@dataclass(frozen=True)
class MetricInfo:
    """What a metric name means: its unit (as shown in tables), heading and definition."""

    name: str
    unit: str  # "deg", "s", "N", "N m", "m", "rad/s", "Hz", "1/s", "N s", "" (ratio or count)
    heading: str  # one of HEADINGS
    description: str
    undefined_when: str = ""  # why the value can be None, for pass/fail messages


def _m(name: str, unit: str, heading: str, description: str, undefined_when: str = ""
       ) -> MetricInfo:
    return MetricInfo(name, unit, heading, description, undefined_when)


_NO_DECAY = ("fewer than 3 decaying swing peaks above the noise floor, or the peaks are not a free "
             "decay (a varying wind drives the swing, or it is below the noise)")
_NO_LOAD_MASS = "the mission gives no load mass"
_NO_MASSES = "the mission gives no quadrotor and load masses"
_NO_SAMPLES = "the run has no samples"
_NO_GROWTH = ("fewer than 3 swing peaks above the noise floor in the last half of the run (or "
              "its last phase)")
_NO_STABILITY = ("the log carries no hover stability result (written by a slung older than "
                 "log format 2)")
_NO_WINCH = "no winch data (vehicle.winch, environment.ground or reference.delivery)"
_NO_DELIVERY = "the mission has no reference.delivery"
_NEVER_SETTLED = "never settled: the swing angle is above the threshold at the end of the run"

# Which part of the run the swing-decay fit uses, and how it differs from `slung check`
# (issue 8: scenario 2's 0.1385 against check's 0.243 looked like a contradiction).
_DECAY_WINDOW = ("fitted on the decaying part of the largest swing transient in the analysed "
                 "window (nonlinear when the swing is large; restrict it with --from/--to); "
                 "`slung check`'s linearised hover value is stability.swing_damping_ratio")

METRICS: tuple[MetricInfo, ...] = (
    _m("stability.max_real_part_1ps", "1/s", "Stability",
       "largest real part of the closed loop's eigenvalues linearised at hover (> 0: unstable; "
       "from `slung sim`, as `slung check` computes it)", _NO_STABILITY),
    _m("stability.swing_frequency_radps", "rad/s", "Stability",
       "frequency |lambda| of the linearised swing mode at hover", _NO_STABILITY),
    _m("stability.swing_damping_ratio", "", "Stability",
       "damping ratio -Re(lambda) / |lambda| of the linearised swing mode at hover (small "
       "swing, whole run: what `slung check` prints)", _NO_STABILITY),
    _m("swing.peak_deg", "deg", "Swing",
       "largest swing angle (between r and -e3), at every integration step", _NO_SAMPLES),
    _m("swing.peak_time_s", "s", "Swing",
       "time of the log sample that ends the step interval holding the largest swing angle",
       _NO_SAMPLES),
    _m("swing.residual_deg", "deg", "Swing", "largest swing angle over the last N s of the run",
       _NO_SAMPLES),
    _m("swing.settling_time_s", "s", "Swing",
       "first time after which the swing angle stays below the threshold (the window's start "
       "if it never exceeds it)", _NEVER_SETTLED),
    _m("swing.growth_rate_1ps", "1/s", "Swing",
       "growth rate of the swing envelope over the last half of the run (from its last phase "
       "change if later): least-squares slope of ln(peak amplitude) against time (> 0: the "
       "swing grows, < 0: it decays)", _NO_GROWTH),
    _m("swing.decay_peak_count", "", "Swing",
       "number of swing peaks (r1 or r2 about their local mean) in the decaying part"),
    _m("swing.log_decrement", "", "Swing",
       "logarithmic decrement per swing cycle, least squares over the decaying peaks; "
       + _DECAY_WINDOW, _NO_DECAY),
    _m("swing.damping_ratio", "", "Swing",
       "damping ratio implied by the decrement, delta / sqrt(4 pi^2 + delta^2); " + _DECAY_WINDOW,
       _NO_DECAY),
    _m("swing.decay_rate_1ps", "1/s", "Swing",
       "exponential decay rate of the swing envelope (zeta omega_n), same fit as the damping",
       _NO_DECAY),
    _m("swing.frequency_radps", "rad/s", "Swing",
       "dominant (damped) swing frequency, from the spacing of the decaying peaks",
       "fewer than 2 swing peaks above the noise floor"),
    _m("swing.frequency_hz", "Hz", "Swing", "dominant swing frequency in cycles per second",
       "fewer than 2 swing peaks above the noise floor"),
    _m("swing.pendulum_frequency_radps", "rad/s", "Swing",
       "pendulum frequency sqrt(g / l) of the cable, for comparison"),
    _m("swing.frequency_ratio", "", "Swing",
       "dominant swing frequency over the pendulum frequency",
       "fewer than 2 swing peaks above the noise floor"),
    _m("tension.min_n", "N", "Cable tension",
       "smallest cable tension (negative: slack), at every integration step", _NO_SAMPLES),
    _m("tension.max_n", "N", "Cable tension", "largest cable tension, at every integration step",
       _NO_SAMPLES),
    _m("tension.mean_n", "N", "Cable tension", "time-averaged cable tension", _NO_SAMPLES),
    _m("tension.static_n", "N", "Cable tension", "static tension m_l g of a hanging load",
       _NO_LOAD_MASS),
    _m("tension.peak_to_static", "", "Cable tension", "largest tension over m_l g",
       _NO_LOAD_MASS),
    _m("tension.slack_time_s", "s", "Cable tension", "total time with tension <= 0",
       _NO_SAMPLES),
    _m("tension.slack_count", "", "Cable tension", "number of intervals with tension <= 0",
       _NO_SAMPLES),
    # the hybrid cable (issue 10): None for a taut-model run
    _m("cable.slack_count", "", "Cable tension",
       "number of taut -> slack transitions of the hybrid cable, at every integration step",
       "the cable is not the hybrid model"),
    _m("cable.slack_time_s", "s", "Cable tension",
       "total time the hybrid cable was slack, at every integration step",
       "the cable is not the hybrid model"),
    _m("cable.max_snap_impulse_ns", "N s", "Cable tension",
       "largest impulse of the cable snapping taut (0: it never did)",
       "the cable is not the hybrid model"),
    _m("cable.energy_lost_j", "J", "Cable tension",
       "kinetic energy lost in all the snaps taut", "the cable is not the hybrid model"),
    _m("thrust.min_n", "N", "Thrust and attitude",
       "smallest thrust the vehicle gets (with rotors their output, at the logged samples; "
       "else the command, at every integration step)", _NO_SAMPLES),
    _m("thrust.max_n", "N", "Thrust and attitude",
       "largest thrust the vehicle gets (with rotors their output, at the logged samples; "
       "else the command, at every integration step)", _NO_SAMPLES),
    _m("thrust.command_max_n", "N", "Thrust and attitude",
       "largest commanded thrust |f^n| (/control.thrust_n), at every integration step",
       _NO_SAMPLES),
    _m("thrust.hover_n", "N", "Thrust and attitude", "hover thrust (m_q + m_l) g", _NO_MASSES),
    _m("thrust.max_to_hover", "", "Thrust and attitude", "largest thrust over hover thrust",
       _NO_MASSES),
    _m("torque.peak_nm", "N m", "Thrust and attitude",
       "largest norm of the torque the vehicle gets (with rotors their output, at the logged "
       "samples; else the command, at every integration step)", _NO_SAMPLES),
    _m("torque.command_peak_nm", "N m", "Thrust and attitude",
       "largest norm of the commanded torque (/control.torque), at every integration step",
       _NO_SAMPLES),
    _m("attitude.max_tilt_deg", "deg", "Thrust and attitude",
       "largest angle between body z and inertial z, at every integration step", _NO_SAMPLES),
    _m("attitude.inverted_time_s", "s", "Thrust and attitude", "total time with tilt > 90 deg",
       _NO_SAMPLES),
    _m("motors.saturation_time_s", "s", "Motors",
       "total time with a rotor speed command clipped to its range, at every integration step",
       "no rotors in the mission (vehicle.rotors)"),
    _m("motors.max_speed_fraction", "", "Motors",
       "largest rotor speed over vehicle.rotors.max_speed_radps, at every integration step",
       "no rotors in the mission (vehicle.rotors)"),
    _m("tracking.rms_m", "m", "Tracking", "time-weighted RMS of the load position error norm",
       _NO_SAMPLES),
    _m("tracking.max_m", "m", "Tracking", "largest load position error norm", _NO_SAMPLES),
    _m("reference.completed", "", "Tracking",
       "true when the reference reached its end (the hover after the path or the last "
       "waypoint) and the load came near the final point (within the mission's "
       "tracking.final_m limit, else the arrival tolerance)",
       _NO_SAMPLES),
    _m("tracking.final_m", "m", "Tracking",
       "distance from the load to the mission's final point (hover position, last waypoint, "
       "path final_m) at the end of the run", _NO_SAMPLES),
    _m("tracking.settling_time_s", "s", "Tracking",
       "first time after which the load position error stays below the tolerance",
       "the error is still above the tolerance at the end of the run"),
    _m("tracking.path_rms_m", "m", "Tracking",
       "RMS load position error during the path (phase 'tracking')",
       "the run has no 'tracking' phase (not a path mission)"),
    _m("tracking.after_path_max_m", "m", "Tracking",
       "largest load position error after the path ends",
       "the run has no samples after a 'tracking' phase"),
    _m("speed.load_max_mps", "m/s", "Speed", "largest load speed, at every integration step",
       _NO_SAMPLES),
    _m("speed.quad_max_mps", "m/s", "Speed",
       "largest quadrotor speed, at every integration step", _NO_SAMPLES),
    _m("wind.max_speed_mps", "m/s", "Wind and sensors",
       "largest air speed |w| at the quadrotor or the load (mean + gusts + turbulence)",
       "no wind in the mission (environment.wind)"),
    _m("sensors.max_estimate_error_m", "m", "Wind and sensors",
       "largest distance between the load position the controller saw and the true one",
       "no sensors in the mission (sensors:)"),
    # the winch and the delivery (issue 19, analysis/delivery.py): None without them
    _m("delivery.touched_down", "", "Delivery",
       "1 if the load touched the ground, else 0 (default: a delivery that never touches down "
       "fails)", _NO_DELIVERY),
    _m("delivery.released", "", "Delivery",
       "1 if the hook opened, else 0 (default: a delivery that never releases fails)",
       _NO_DELIVERY + ", or it does not release (delivery.release false)"),
    _m("delivery.touchdown_speed_mps", "m/s", "Delivery",
       "the load's speed at its first contact with the ground (the largest over the integration "
       "steps up to it)", "the load never touched the ground"),
    _m("delivery.placement_error_m", "m", "Delivery",
       "horizontal distance of the resting load from the reference's final point",
       "the load never touched the ground"),
    _m("delivery.time_s", "s", "Delivery", "time from the start to the release",
       "the load was never released"),
    _m("delivery.lowering_swing_max_deg", "deg", "Delivery",
       "largest swing angle while the winch lowers the load, at every integration step",
       "the load was never lowered"),
    _m("delivery.release_thrust_step_n", "N", "Delivery",
       "mean thrust over 0.5 s from 1 s after the release minus that over the last 0.5 s of "
       "the lowering with the load carried (about -m_l g)", "the load was never released"),
    _m("winch.max_rate_mps", "m/s", "Delivery", "largest winch speed |l'|", _NO_WINCH),
    _m("winch.saturation_time_s", "s", "Delivery",
       "time with the winch's acceleration at its limit (sampled at the log rate)", _NO_WINCH),
    _m("effort.thrust_impulse_ns", "N s", "Effort", "integral of thrust over the run",
       _NO_SAMPLES),
)

# Waypoint metrics exist once per waypoint; they sort after the other tracking metrics.
WAYPOINT_METRIC = re.compile(r"^tracking\.waypoint_([1-9][0-9]*)_(arrival_s|overshoot_m)$")
WAYPOINT_METRIC_PATTERNS = ("tracking.waypoint_<k>_arrival_s", "tracking.waypoint_<k>_overshoot_m")
_PHASE_WAYPOINT = re.compile(r"^waypoint\s+([1-9][0-9]*)$", re.IGNORECASE)

_BY_NAME = {m.name: m for m in METRICS}
# metrics whose value is true / false (a limit min 1 reads "true")
BOOLEAN_METRICS = frozenset({"reference.completed"})


def metric_info(name: str) -> MetricInfo | None:
    """The registry entry of a metric name (waypoint names included), or None if unknown."""
    if name in _BY_NAME:
        return _BY_NAME[name]
    if name in WAYPOINT_METRIC_PATTERNS:  # the pattern itself, as --list-metrics shows it
        k, kind = "k (one per waypoint: 1, 2, ...)", name.split("<k>_", 1)[1]
    else:
        match = WAYPOINT_METRIC.match(name)
        if match is None:
            return None
        k, kind = match.group(1), match.group(2)
    if kind == "arrival_s":
        return MetricInfo(name, "s", "Tracking", f"time the load reached waypoint {k}",
                          f"waypoint {k} was never reached (or the mission has fewer waypoints)")
    return MetricInfo(name, "m", "Tracking",
                      f"largest distance past waypoint {k} along the approach direction",
                      f"waypoint {k} was never reached, or the load started on it (or the "
                      f"mission has fewer waypoints)")


def metric_names() -> tuple[str, ...]:
    """Every fixed metric name, in table order, then the waypoint name patterns."""
    return tuple(m.name for m in METRICS) + WAYPOINT_METRIC_PATTERNS


def format_value(value: Any) -> str:
    """Numbers with 4 significant digits, ints as they are, None as 'n/a'."""
    if value is None:
        return "n/a"
    if isinstance(value, bool):
        return str(value).lower()
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        if not math.isfinite(value):
            return "n/a"
        if value == 0.0:
            return "0"
        return f"{value:.4g}"
    return str(value)
