"""The API's missions, plans and stability checks: load_mission, scenario, plan, check."""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    import numpy as np

    from slungcli.mission import Mission
    from slungcli.planning.summary import PlanSummary
    from slungcli.sim.stability import Mode, StabilityReport

PathLike = str | os.PathLike

# ---------------------------------------------------------------------------------------------
# Missions


def load_mission(path: PathLike) -> Mission:
    """The mission in the YAML file `path`, validated (`slung mission FILE`).

    Goes through the safe reader (a regular UTF-8 file of at most 1 MiB; never a FIFO or a
    device). Raises MissionError, whose message is the line `slung` prints for that file. The
    mission keeps its text (`Mission.yaml_text`), which `simulate` stores in the log as
    `slung sim` does.
    """
    from slungcli.mission import load_mission_file

    return load_mission_file(path)


def scenario(number: int) -> Mission:
    """The paper's scenario `number` (1, 2 or 3) shipped with slung (`slung ... --scenario N`).

    Raises MissionError for a scenario that does not exist.
    """
    from slungcli.mission import MissionError, load_mission_file, scenario_path

    if isinstance(number, bool) or not isinstance(number, int):
        raise MissionError(f"scenario({number!r})", "", "the scenario number must be an int "
                           "(1, 2 or 3)")
    try:
        path = scenario_path(number)
    except MissionError as exc:
        raise MissionError(f"scenario({number})", "", exc.message) from None
    return load_mission_file(path)


# ---------------------------------------------------------------------------------------------
# Plan


@dataclass(frozen=True)
class Trajectory:
    """The planned reference of the load (`slung plan`): the paper's timed spline for a path,
    the hover point, or the waypoints.

    `kind` is "path", "hover" or "waypoints"; `duration_s` the path's duration (a hover
    mission: its sim.duration_s; waypoints: None, since the load moves on when it arrives, which
    only the simulation tells); `length_m` the length of the path (hover: start to the point;
    waypoints: the sum of the legs from the initial load position); `points_m` the path's start,
    safety points and final point, the hover point, or the waypoints, (k, 3) m; `summary` the
    `PlanSummary` that `slung plan` prints (speeds, accelerations, quasi-static thrust and swing).
    """

    mission: Mission = field(repr=False)
    summary: PlanSummary

    @property
    def kind(self) -> str:
        """ "path", "hover" or "waypoints"."""
        return self.summary.kind

    @property
    def duration_s(self) -> float | None:
        """The reference's duration, s (path: the planned time; hover: the sim's duration;
        waypoints: None)."""
        return self.summary.duration_s

    @property
    def length_m(self) -> float:
        """The length of the reference path, m."""
        return self.summary.length_m

    @property
    def points_m(self) -> np.ndarray:
        """(k, 3) m: start, safety points and final point; the hover point; or the waypoints."""
        return self.summary.points_m

    def sample(self, t: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(position m, velocity m/s, acceleration m/s^2) of the reference at times `t` (s, a
        number or an array): each (3,) for a number, (n, 3) for n times (numpy's rule: a
        scalar in, one vector out).

        A path: the planned spline and timing, holding the final point at rest after
        `duration_s` (what the simulation tracks). Hover: the hover point at rest, at any time.
        Waypoints: raises ValueError: the reference steps to the next waypoint when the load
        arrives at the current one, which only `simulate` can time (its
        `Run.reference_position`); the waypoints are `points_m`.
        """
        import numpy as np

        given = np.asarray(t, dtype=float)
        times = np.atleast_1d(given)
        if times.ndim != 1:
            raise ValueError(f"t must be a number or a 1-D array of times, got shape "
                             f"{times.shape}")

        def shaped(p: np.ndarray, v: np.ndarray, a: np.ndarray
                   ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
            return (p[0], v[0], a[0]) if given.ndim == 0 else (p, v, a)

        if self.summary.trajectory is not None:
            return shaped(*self.summary.trajectory.evaluate(times))
        if self.kind == "hover":
            position = np.repeat(self.points_m[:1], times.shape[0], axis=0)
            return shaped(position, np.zeros_like(position), np.zeros_like(position))
        raise ValueError("a waypoints mission has no timed reference to sample: the load moves "
                         "on to the next waypoint when it arrives, which only the simulation "
                         "tells (slung.simulate(m).reference_position); the waypoints are "
                         "Trajectory.points_m")


def plan(mission: Mission) -> Trajectory:
    """Plan the mission's reference, as `slung plan` does (paper Sec. IV): see `Trajectory`."""
    from slungcli.planning.summary import plan_mission
    from slungcli.sim.shaped_mode import resolved

    return Trajectory(mission, plan_mission(resolved(mission)))


# ---------------------------------------------------------------------------------------------
# Check


@dataclass(frozen=True)
class Stability:
    """The closed loop linearised at hover about the final point (`slung check`).

    `stable`: every mode's real part is below -1e-7 1/s; `eigenvalues`: (15,) complex, 1/s
    (more with rotors or a digital controller), largest real part first; `max_real_part_1ps`:
    the largest real part, 1/s; the swing mode's `swing_frequency_radps` (|lambda|) and
    `swing_damping_ratio` (-Re lambda / |lambda|); `hover_point_m`; `modes` (each with
    eigenvalue, frequency, damping ratio and swing share);
    `report`: the underlying `stability.StabilityReport`.
    """

    report: StabilityReport

    @property
    def stable(self) -> bool:
        """Whether every mode decays (real part below -1e-7 1/s)."""
        return bool(self.report.stable)

    @property
    def eigenvalues(self) -> np.ndarray:
        """(15,) complex eigenvalues, 1/s, sorted by real part, largest first (+ 4 with rotors,
        + 4 per command held in flight with a digital controller: s = ln(z)/T_c)."""
        return self.report.eigenvalues

    @property
    def max_real_part_1ps(self) -> float:
        """The largest real part of the eigenvalues, 1/s."""
        return float(self.report.max_real_part)

    @property
    def swing_frequency_radps(self) -> float:
        """The swing mode's natural frequency |lambda|, rad/s."""
        return float(self.report.swing_mode.frequency_radps)

    @property
    def swing_damping_ratio(self) -> float:
        """The swing mode's damping ratio -Re(lambda) / |lambda|."""
        return float(self.report.swing_mode.damping_ratio)

    @property
    def hover_point_m(self) -> np.ndarray:
        """The hover point linearised about, (3,) m."""
        return self.report.hover_point_m

    @property
    def modes(self) -> tuple[Mode, ...]:
        """Every mode (eigenvalue, frequency_radps, damping_ratio, swing_share)."""
        return self.report.modes


def check(mission: Mission) -> Stability:
    """Linearise the closed loop at hover (`slung check`): see `Stability`."""
    from slungcli.sim.stability import check_hover

    return Stability(check_hover(mission))
