"""The run's events: the kernel's (step, code, value) rows turned into `Event`s, intervals
(slack, tilt, load above) logged when they start and end, one summary warning per kind.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from slungcli.log.record import Event
from slungcli.sim.delivery import EV_TOUCHDOWN, DeliveryEvents
from slungcli.sim.rk4 import (
    CRASH_BODIES,
    DIVERGENCE_REASONS,
    EV_ABOVE_END,
    EV_ABOVE_START,
    EV_INVERT_END,
    EV_INVERT_START,
    EV_SLACK_END,
    EV_SLACK_START,
    EV_SNAP,
    EV_SNAP_ENERGY,
    EV_WAYPOINT,
    ST_RUNNING,
)

if TYPE_CHECKING:  # annotation only: setup.py makes the _EventMessages
    from slungcli.sim.setup import _Setup

class _Outcome:
    """How the run ended (filled in by _run_chunks)."""

    status_code = ST_RUNNING
    last_step = 0


def _divergence(outcome: _Outcome, dt: float) -> str:
    t = outcome.last_step * dt
    if outcome.status_code in CRASH_BODIES:
        return (f"crashed at t = {t:.3f} s: {CRASH_BODIES[outcome.status_code]} hit the ground; "
                "the log stops there")
    return (f"diverged at t = {t:.3f} s: "
            f"{DIVERGENCE_REASONS[outcome.status_code]}; the log stops there")


INTERVALS = {
    # start code: (end code, name, what, consequence)
    EV_SLACK_START: (EV_SLACK_END, "slack", "cable slack (tension <= 0)",
                     ": the taut-cable model does not hold there"),
    EV_INVERT_START: (EV_INVERT_END, "tilt", "vehicle tilted past 90 deg", ""),
    EV_ABOVE_START: (EV_ABOVE_END, "load_above", "load above the quadrotor (r3 > 0)",
                     ": outside the range the paper's analysis assumes"),
}


class _EventMessages:
    """Turns the kernel's (step, code, value) rows into events as the run goes: an interval
    (slack, tilt, load above) is logged when it starts (a warning, name e.g. "slack") and when
    it ends (info, name e.g. "slack_end"), an open one once more at the end of the run; one
    summary warning per kind at the end."""

    def __init__(self, setup: _Setup) -> None:
        self.setup = setup
        self.open_at: dict[int, float] = {}
        self.spans: dict[int, list[float]] = {code: [] for code in INTERVALS}
        self.first: dict[int, float] = {}
        self.ends = {spec[0]: start for start, spec in INTERVALS.items()}
        self.arrivals: list[float] = []
        self.path_done = setup.traj is None
        cable = getattr(setup.mission, "cable", None)
        self.hybrid = getattr(cable, "model", "taut") == "hybrid"
        self.snap_impulse = 0.0
        self.delivery = DeliveryEvents()
        self.unfinished = ""  # set by end(): the run stopped before its last waypoint

    def kernel(self, rows: np.ndarray) -> list[Event]:
        out = []
        names = self.setup.phase_names
        dt = self.setup.dt
        for step, code, value in rows:
            t = step * dt
            code = int(code)
            if code == EV_WAYPOINT:
                k = int(value)
                self.arrivals.append(t)
                out.append(Event(t, "info", f"reached {names[k]} at t = {t:.2f} s; now "
                                 f"{names[k + 1]}", "waypoint"))
            elif code == EV_SNAP:
                self.snap_impulse = value
            elif code == EV_SNAP_ENERGY:
                out.append(Event(t, "info", f"cable snapped taut at t = {t:.3f} s: impulse "
                                 f"{self.snap_impulse:.4g} N s, {value:.4g} J lost", "snap"))
            elif code >= EV_TOUCHDOWN:  # issue 19: sim/delivery.py's events
                out += self.delivery.kernel(t, code, value)
            elif code in INTERVALS:
                self.open_at[code] = t
                self.first.setdefault(code, t)
                _, name, what, why = self._interval(code)
                # a hybrid cable is meant to go slack: worth a line, not a warning
                level = "info" if code == EV_SLACK_START and self.hybrid else "warning"
                out.append(Event(t, level, f"{what} from t = {t:.3f} s{why}", name))
            elif code in self.ends and self.ends[code] in self.open_at:
                start_code = self.ends[code]
                start = self.open_at.pop(start_code)
                _, name, what, _ = self._interval(start_code)
                self.spans[start_code].append(t - start)
                out.append(Event(t, "info", f"{what} from t = {start:.3f} s ended at t = "
                                 f"{t:.3f} s, after {t - start:.3f} s", f"{name}_end"))
        return out

    def _interval(self, code: int) -> tuple[int, str, str, str]:
        """INTERVALS[code]; a hybrid cable's slack is its model, not outside it."""
        spec = INTERVALS[code]
        if code == EV_SLACK_START and self.hybrid:
            return (spec[0], spec[1], "cable slack (hybrid cable: both bodies fly freely)", "")
        return spec

    def scheduled(self, reached_step: int) -> list[Event]:
        """Events of a known time once the run has reached it: the end of the path."""
        traj = self.setup.traj
        if self.path_done or traj.duration_s > reached_step * self.setup.dt:
            return []
        self.path_done = True
        return [Event(traj.duration_s, "info", f"path finished at t = {traj.duration_s:.2f} s; "
                      "hover at the final point", "phase")]

    def end(self, outcome: _Outcome) -> list[Event]:
        simulated = outcome.last_step * self.setup.dt
        out = self.scheduled(outcome.last_step)
        for start_code, start in self.open_at.items():
            _, name, what, why = self._interval(start_code)
            self.spans[start_code].append(simulated - start)
            out.append(Event(simulated, "warning", f"{what} from t = {start:.3f} s to the end "
                             f"of the run ({simulated - start:.3f} s){why}", f"{name}_end"))
        self.open_at = {}
        self.unfinished = self._unfinished(outcome, simulated)
        if self.unfinished:
            out.append(Event(simulated, "warning", self.unfinished, "reference"))
        if outcome.status_code != ST_RUNNING:
            name = "crash" if outcome.status_code in CRASH_BODIES else "divergence"
            out.append(Event(simulated, "error", _divergence(outcome, self.setup.dt), name))
        return out

    def _unfinished(self, outcome: _Outcome, simulated: float) -> str:
        """A waypoint run that ends (status ok) before the load reached its last waypoint: the
        reference never got to its end. (A path cut short is said before the run.)"""
        names = self.setup.phase_names
        waypoints = len(names) - 1 if names and names[-1] == "hover" else 0
        if (outcome.status_code != ST_RUNNING or self.setup.traj is not None or not waypoints
                or len(self.arrivals) >= waypoints):
            return ""
        k = len(self.arrivals) + 1
        # worded so that no reader takes it for an arrival ("reached waypoint k")
        return (f"the run ends at t = {simulated:.2f} s (sim.duration_s) with waypoint {k} of "
                f"{waypoints} not yet arrived at: reference.completed is false")

    def warnings(self) -> list[str]:
        out = [self.unfinished] if self.unfinished else []
        for start_code, spans in self.spans.items():
            if spans and not (start_code == EV_SLACK_START and self.hybrid):
                _, _, what, why = self._interval(start_code)
                out.append(f"{what} {len(spans)} time(s), {sum(spans):.3f} s in all, first at "
                           f"t = {self.first[start_code]:.3f} s{why}")
        return out
