"""Delivery and winch metrics (issue 19): the touchdown, the placement, the release, the swing
while lowering, the winch's rate and saturation. Each is None when the run has no winch data (its
RunRecord winch fields are empty) or no delivery, with the reason a criterion on it then fails
with. `delivery.touched_down` and `delivery.released` (1 or 0) carry the default criteria: a
delivery that never touches down, or never releases a load it should, fails.
"""

from __future__ import annotations

import json
from typing import Any

import numpy as np

from slungcli.log.record import RunRecord

NO_WINCH = ("the run has no winch data (no vehicle.winch, environment.ground or "
            "reference.delivery, or a log written without /winch)")
NO_DELIVERY = "the mission has no reference.delivery"
NEVER_TOUCHED = "the load never touched the ground"
NEVER_RELEASED = "the load was never released"
# the thrust step at the release: the mean thrust over this long before the lowering's end
# (the load still carried) against the same after the release settles
THRUST_WINDOW_S = 0.5
RELEASE_SETTLE_S = 1.0
# the metrics whose prefix marks them as a feature's (analysis.flight.FEATURE_METRIC_PREFIXES)
DELIVERY_METRIC_PREFIXES = ("delivery.", "winch.")


def delivery_of(mission_json: str) -> dict[str, Any] | None:
    """reference.delivery of the resolved mission, or None."""
    try:
        ref = json.loads(mission_json or "{}").get("reference", {})
    except (ValueError, AttributeError):
        return None
    delivery = ref.get("delivery") if isinstance(ref, dict) else None
    return delivery if isinstance(delivery, dict) else None


def final_point_m(mission_json: str) -> np.ndarray | None:
    """The final point of the reference (hover: its point; path: final_m)."""
    try:
        ref = json.loads(mission_json or "{}").get("reference", {})
        point = ref.get("position_m") if ref.get("kind") == "hover" else ref.get("final_m")
        return np.asarray(point, dtype=float) if point is not None else None
    except (ValueError, AttributeError, TypeError):
        return None


def _phase_samples(record: RunRecord, name: str) -> np.ndarray:
    if name not in record.phase_names:
        return np.zeros(0, dtype=int)
    return np.flatnonzero(record.phase_index == record.phase_names.index(name))


def delivery_metrics(record: RunRecord) -> tuple[dict[str, Any], dict[str, str]]:
    """The delivery and winch metrics of a run and, for each one that is None, why."""
    names = ("delivery.touched_down", "delivery.released", "delivery.touchdown_speed_mps",
             "delivery.placement_error_m", "delivery.time_s", "delivery.lowering_swing_max_deg",
             "delivery.release_thrust_step_n", "winch.max_rate_mps", "winch.saturation_time_s")
    out: dict[str, Any] = dict.fromkeys(names)
    reasons: dict[str, str] = {}
    n = record.n_samples
    if not n or record.winch_length_m.shape[0] != n:
        reasons.update(dict.fromkeys(names, NO_WINCH))
        return out, reasons
    t = record.time_s
    dt = float(t[1] - t[0]) if n > 1 else 0.0
    out["winch.max_rate_mps"] = float(np.max(np.abs(record.winch_rate_mps)))
    # saturated samples times the sample period (the flag is the winch's at each sample)
    out["winch.saturation_time_s"] = float(np.sum(record.winch_saturated != 0.0)) * dt
    delivery = delivery_of(record.mission_json)
    if delivery is None:
        reasons.update({k: NO_DELIVERY for k in names if k.startswith("delivery.")})
        return out, reasons
    down = np.flatnonzero(record.load_contact > 0.0)
    out["delivery.touched_down"] = 1 if down.size else 0
    lowering = _phase_samples(record, "lowering")
    if lowering.size:
        out["delivery.lowering_swing_max_deg"] = float(
            np.max(record.extreme("swing_angle_max_deg")[lowering]))
    else:
        reasons["delivery.lowering_swing_max_deg"] = "the load was never lowered"
    if not down.size:
        for k in ("delivery.touchdown_speed_mps", "delivery.placement_error_m"):
            reasons[k] = NEVER_TOUCHED
    else:
        k = int(down[0])
        # the load's speed over the steps up to the contact (the sample's step interval)
        out["delivery.touchdown_speed_mps"] = float(record.extreme("load_speed_max_mps")[k])
        final = final_point_m(record.mission_json)
        rest = record.load_position_m[int(down[-1])]
        if final is not None:
            out["delivery.placement_error_m"] = float(np.hypot(*(rest[:2] - final[:2])))
        else:
            reasons["delivery.placement_error_m"] = "the mission gives no final point"
    released = np.flatnonzero(record.load_contact == 2.0)
    if not delivery.get("release", True):
        reasons.update({k: "the mission does not release the load (delivery.release false)"
                        for k in ("delivery.released", "delivery.time_s",
                                  "delivery.release_thrust_step_n")})
        out["delivery.released"] = None
        return out, reasons
    out["delivery.released"] = 1 if released.size else 0
    if not released.size:
        reasons["delivery.time_s"] = NEVER_RELEASED
        reasons["delivery.release_thrust_step_n"] = NEVER_RELEASED
        return out, reasons
    r0 = int(released[0])
    out["delivery.time_s"] = float(t[r0])
    # before: the last THRUST_WINDOW_S of the lowering before the touchdown (the load carried);
    # after: THRUST_WINDOW_S from RELEASE_SETTLE_S after the release
    carried = lowering[lowering < down[0]] if lowering.size else lowering
    w = max(1, round(THRUST_WINDOW_S / dt)) if dt > 0 else 1
    a0 = r0 + (round(RELEASE_SETTLE_S / dt) if dt > 0 else 0)
    if carried.size and a0 < n:
        before = float(np.mean(record.thrust_n[carried[-w:]]))
        after = float(np.mean(record.thrust_n[a0:a0 + w]))
        out["delivery.release_thrust_step_n"] = after - before
    else:
        reasons["delivery.release_thrust_step_n"] = (
            "no carried lowering before the touchdown, or the run ends within "
            f"{RELEASE_SETTLE_S:g} s of the release")
    return out, reasons
