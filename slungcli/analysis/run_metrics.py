"""Every metric of one run (`analyze_record`, `compute_metrics`), the hover stability result
from the log's metadata, and the number format of the table.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from slungcli.analysis.delivery import delivery_metrics
from slungcli.analysis.flight import flight_metrics
from slungcli.analysis.loads import (
    applied_thrust_range_n,
    command_thrust_max_n,
    command_torque_peak_nm,
    hover_thrust_n,
    inverted_time_s,
    static_tension_n,
    tension_slack,
    thrust_impulse_ns,
    torque_peak_nm,
)
from slungcli.analysis.metrics import _NO_SAMPLES, _NO_STABILITY, METRICS, metric_info
from slungcli.analysis.params import AnalysisParams
from slungcli.analysis.signals import settling_time_s, time_mean, time_rms
from slungcli.analysis.swing import (
    pendulum_frequency_radps,
    residual_swing_deg,
    swing_decay,
    swing_growth,
    swing_peak_deg,
    swing_settling_time_s,
)
from slungcli.analysis.tracking import (
    final_error_m,
    path_tracking_m,
    position_error_norm_m,
    reference_completed,
    waypoint_results,
)
from slungcli.log.record import RunRecord

# ---------------------------------------------------------------------------------------------
# Everything


def _clean(value: Any) -> float | int | bool | None:
    if value is None or isinstance(value, bool):
        return value
    if isinstance(value, int | np.integer) and not isinstance(value, bool):
        return int(value)
    value = float(value)
    return value if math.isfinite(value) else None


# The hover stability result `slung sim` stores in the `slung.run` metadata (issue 8 A.1).
STABILITY_METADATA = {
    "stability.max_real_part_1ps": "stability_max_real_part_1ps",
    "stability.swing_frequency_radps": "stability_swing_frequency_radps",
    "stability.swing_damping_ratio": "stability_swing_damping_ratio",
}


def stability_metrics(metadata: Mapping[str, str]) -> tuple[dict[str, float | None],
                                                            dict[str, str]]:
    """The stability metrics from the run metadata, and for each one that is None, why."""
    values: dict[str, float | None] = {}
    reasons: dict[str, str] = {}
    for name, key in STABILITY_METADATA.items():
        raw = metadata.get(key)
        values[name] = None
        if raw is None or str(raw).strip() == "":
            reasons[name] = _NO_STABILITY
            continue
        try:
            value = float(raw)
        except ValueError:
            reasons[name] = f"the log's {key} metadata {str(raw)[:40]!r} is not a number"
            continue
        if math.isfinite(value):
            values[name] = value
        else:
            reasons[name] = f"the log's {key} metadata is {raw}, not a finite number"
    return values, reasons


@dataclass(frozen=True)
class RunMetrics:
    """Every metric of a run (`values`, as `compute_metrics` returns them) and, for each metric
    that is None, why it could not be computed for this run (`reasons`)."""

    values: dict[str, float | int | None]
    reasons: dict[str, str]


def compute_metrics(record: RunRecord, params: AnalysisParams | None = None
                    ) -> dict[str, float | int | None]:
    """Every metric of a run under its stable dotted name (see `METRICS`), in table order; the
    waypoint metrics follow the other tracking metrics. Values are finite floats (counts are
    ints) or None."""
    return analyze_record(record, params).values


def analyze_record(record: RunRecord, params: AnalysisParams | None = None) -> RunMetrics:
    """The metrics of `compute_metrics` with the reason each None has, computed for this run
    (a criterion on such a metric fails with that reason)."""
    p = params or AnalysisParams()
    t = record.time_s
    n = record.n_samples
    out: dict[str, Any] = dict.fromkeys(m.name for m in METRICS)
    reasons: dict[str, str] = {}
    stab, stab_reasons = stability_metrics(record.metadata)
    out.update(stab)
    reasons.update(stab_reasons)
    if n:
        out["swing.peak_deg"], out["swing.peak_time_s"] = swing_peak_deg(record)
        out["swing.residual_deg"] = residual_swing_deg(record, p.residual_window_s)
    out["swing.settling_time_s"] = swing_settling_time_s(record, p.swing_threshold_deg)
    if n and out["swing.settling_time_s"] is None:
        reasons["swing.settling_time_s"] = (
            f"never settled: the swing angle is {format_number(record.swing_angle_deg[-1])} deg "
            f">= the threshold {p.swing_threshold_deg:g} deg at the end of the run "
            f"(t = {format_number(t[-1])} s)")
    growth = swing_growth(record, p.swing_noise_floor, p.gravity_mps2)
    out["swing.growth_rate_1ps"] = growth.growth_rate_1ps
    if n and growth.growth_rate_1ps is None:
        reasons["swing.growth_rate_1ps"] = (
            f"{growth.peak_count} swing peaks above the noise floor {p.swing_noise_floor:g} "
            f"from t = {format_number(growth.window_start_s)} s to the end (3 needed)")
    decay = swing_decay(record, p.swing_noise_floor, p.gravity_mps2)
    out["swing.decay_peak_count"] = decay.peak_count
    free = not decay.not_free  # a driven or noise-level swing has no damping ratio to report
    out["swing.log_decrement"] = decay.log_decrement if free else None
    out["swing.damping_ratio"] = decay.damping_ratio if free else None
    out["swing.decay_rate_1ps"] = decay.decay_rate_1ps if free else None
    if n and (decay.log_decrement is None or not free):
        why = decay.not_free or (f"{decay.peak_count} decaying swing peaks above the noise "
                                 f"floor {p.swing_noise_floor:g} (3 needed)")
        for name in ("swing.log_decrement", "swing.damping_ratio", "swing.decay_rate_1ps"):
            reasons[name] = why
    wp = pendulum_frequency_radps(p.gravity_mps2, record.cable_length_m)
    out["swing.pendulum_frequency_radps"] = wp
    if decay.frequency_radps is not None:
        out["swing.frequency_radps"] = decay.frequency_radps
        out["swing.frequency_hz"] = decay.frequency_radps / (2.0 * math.pi)
        out["swing.frequency_ratio"] = decay.frequency_radps / wp
    elif n:
        for name in ("swing.frequency_radps", "swing.frequency_hz", "swing.frequency_ratio"):
            reasons[name] = (f"{decay.peak_count} swing peaks above the noise floor "
                             f"{p.swing_noise_floor:g} (2 needed)")

    if n:
        # the extremes over every integration step, not only the logged samples (issue 8 A.2)
        tension = record.tension_n
        out["tension.min_n"] = float(np.min(record.extreme("tension_min_n")))
        out["tension.max_n"] = float(np.max(record.extreme("tension_max_n")))
        out["tension.mean_n"] = time_mean(t, tension)
        out["tension.slack_time_s"], out["tension.slack_count"] = tension_slack(record)
        # the thrust and torque the vehicle gets (the rotors' output when it has them), and
        # the command (the /control fields and their per-step extremes): one quantity each
        out["thrust.min_n"], out["thrust.max_n"] = applied_thrust_range_n(record)
        out["thrust.command_max_n"] = command_thrust_max_n(record)
        out["torque.peak_nm"] = torque_peak_nm(record)
        out["torque.command_peak_nm"] = command_torque_peak_nm(record)
        out["attitude.max_tilt_deg"] = float(np.max(record.extreme("tilt_max_deg")))
        out["attitude.inverted_time_s"] = inverted_time_s(record)
        out["speed.load_max_mps"] = float(np.max(record.extreme("load_speed_max_mps")))
        out["speed.quad_max_mps"] = float(np.max(record.extreme("quad_speed_max_mps")))
        out["effort.thrust_impulse_ns"] = thrust_impulse_ns(record)
    if p.load_mass_kg is not None:
        static = static_tension_n(p.load_mass_kg, p.gravity_mps2)
        out["tension.static_n"] = static
        if n and static > 0:
            out["tension.peak_to_static"] = out["tension.max_n"] / static
    if p.load_mass_kg is not None and p.quad_mass_kg is not None:
        hover = hover_thrust_n(p.quad_mass_kg, p.load_mass_kg, p.gravity_mps2)
        out["thrust.hover_n"] = hover
        if n and hover > 0:
            out["thrust.max_to_hover"] = out["thrust.max_n"] / hover

    e = position_error_norm_m(record)
    if n:
        out["tracking.rms_m"] = time_rms(t, e)
        out["tracking.max_m"] = float(np.max(e))
        out["tracking.final_m"] = final_error_m(record, p.final_point_m, e)
        completed, why = reference_completed(record, p)
        out["reference.completed"] = None if completed is None else bool(completed)
        if why:
            reasons["reference.completed"] = why
    out["tracking.settling_time_s"] = settling_time_s(t, e, p.tracking_tolerance_m)
    if n and out["tracking.settling_time_s"] is None:
        reasons["tracking.settling_time_s"] = (
            f"never settled: the error is {format_number(e[-1])} m >= the tolerance "
            f"{p.tracking_tolerance_m:g} m at the end of the run (t = {format_number(t[-1])} s)")
    out["tracking.path_rms_m"], out["tracking.after_path_max_m"] = path_tracking_m(record, e)
    flight, flight_reasons = flight_metrics(record)
    out.update(flight)
    reasons.update(flight_reasons)
    delivery, delivery_reasons = delivery_metrics(record)  # issue 19
    out.update(delivery)
    reasons.update(delivery_reasons)

    # waypoint metrics go right after the tracking block, before speed and effort
    ordered: dict[str, float | int | None] = {}
    for name, value in out.items():
        if name == "speed.load_max_mps":
            for w in waypoint_results(record, p):
                ordered[f"tracking.waypoint_{w.k}_arrival_s"] = _clean(w.arrival_s)
                ordered[f"tracking.waypoint_{w.k}_overshoot_m"] = _clean(w.overshoot_m)
        ordered[name] = _clean(value)
    for name, value in ordered.items():
        if value is not None or name in reasons:
            continue
        if out.get(name) is not None:  # computed, but NaN or infinite
            reasons[name] = "not finite: the run's samples hold NaN or infinite values"
        elif n == 0 and name not in STABILITY_METADATA:
            reasons[name] = _NO_SAMPLES
        else:
            info = metric_info(name)
            reasons[name] = info.undefined_when if info and info.undefined_when else \
                "not computed for this run"
    return RunMetrics(ordered, reasons)


def format_number(value: Any) -> str:
    """A float with 4 significant digits (as the table shows it)."""
    value = float(value)
    return f"{value:.4g}" if math.isfinite(value) else str(value)
