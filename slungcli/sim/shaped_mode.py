"""A shaped timing's swing mode where the mission leaves it out (issue 18): the closed loop's
swing mode at the final point, as `slung check`'s hover check finds it (the controller's swing
damping moves it well above sqrt(g/l): 6.15 rad/s against 3.89 for scenario 3).

The loader cannot find it (the mission layer imports nothing of the simulator), so every user
of a shaped plan resolves the mission first (`resolved`): the run's setup, `slung plan`,
`slungcli.plan`, `slung check --along-path`, `slung plan --fastest`. The mode goes into the
timing's `swing_mode`, which the resolved mission's JSON leaves out: the file stays as written
and every load of it resolves to the same numbers.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from typing import Any

from slungcli.mission import Mission, MissionError, PathReference
from slungcli.planning.reference import SwingMode
from slungcli.planning.shaping import design


def resolved(mission: Mission, check: Callable[[Mission], Any] | None = None) -> Mission:
    """`mission` with its shaped timing's swing mode filled in (itself when there is nothing to
    fill). MissionError, naming the key, when the hover check's mode is no damped oscillation
    or the shaper cannot be made for it. `check`: the hover check (default
    `stability.check_hover`; a run's setup passes its own, reused inside a sweep's batch)."""
    ref = mission.reference
    if not isinstance(ref, PathReference) or ref.timing.profile != "shaped":
        return mission
    timing = ref.timing
    if timing.swing_mode is not None:
        return mission
    if check is None:
        from slungcli.sim.stability import check_hover as check

    w, zeta = timing.swing_frequency_radps, timing.swing_damping_ratio
    swing = check(mission).swing_mode
    w_from = zeta_from = "mission"
    if w is None:
        w, w_from = swing.frequency_radps, "hover check"
    if zeta is None:
        zeta, zeta_from = swing.damping_ratio, "hover check"
    key = ("reference.timing.swing_frequency_radps" if w_from != "mission"
           else "reference.timing.swing_damping_ratio")
    if not (w > 0.0 and 0.0 <= zeta < 1.0):
        raise MissionError(mission.source, key, f"absent, and the closed loop's swing mode at the "
                           f"final point (slung check) is no damped oscillation "
                           f"({swing.frequency_radps:.4g} rad/s, damping ratio "
                           f"{swing.damping_ratio:.3g}): give swing_frequency_radps and "
                           f"swing_damping_ratio")
    try:
        design(timing.shaper or "zvd", w, zeta)
    except ValueError as exc:
        raise MissionError(mission.source, "reference.timing.shaper",
                           f"{exc} (the swing mode of slung check at the final point: "
                           f"{w:.4g} rad/s, damping ratio {zeta:.3g})") from None
    mode = SwingMode(float(w), float(zeta), w_from, zeta_from)
    timing = dataclasses.replace(timing, swing_mode=mode)
    return dataclasses.replace(mission, reference=dataclasses.replace(ref, timing=timing))
