"""The controller hold's effect: the load's path with the controller held over each step (the
DOP853 reference) against the controller evaluated continuously (`python -m
slungcli.sim.hold_effect [scenario] [duration_s]`, as in docs/models.md).
"""

from __future__ import annotations

import numpy as np

from slungcli.sim.dop853 import continuous_control_run


def hold_effect(mission, dts_s: tuple[float, ...] = (0.005, 0.002, 0.001, 0.0005)) -> list:
    """(dt_s, max |load position difference| m, at t s) between the controller held over each
    period dt_s (the reference integrator) and evaluated continuously, over the mission."""
    import dataclasses

    from slungcli.sim.closed_loop import run_loop

    continuous_t, continuous = continuous_control_run(mission)
    rows = []
    for dt in dts_s:
        m = dataclasses.replace(mission, sim=dataclasses.replace(mission.sim, dt_s=dt,
                                                                 integrator="dop853"))
        rec = run_loop(m).record
        n = min(rec.n_samples, continuous.shape[0])  # the same log times, up to the end
        gap = np.linalg.norm(rec.load_position_m[:n] - continuous[:n], axis=1)
        rows.append((dt, float(gap.max()), float(continuous_t[gap.argmax()])))
    return rows


if __name__ == "__main__":
    # python -m slungcli.sim.hold_effect [scenario] [duration_s]: the hold's effect (docs/models.md)
    import dataclasses
    import sys

    from slungcli.mission import load_mission_file, scenario_path

    number = int(sys.argv[1]) if len(sys.argv) > 1 else 3
    m = load_mission_file(scenario_path(number))
    if len(sys.argv) > 2:
        m = dataclasses.replace(m, sim=dataclasses.replace(m.sim, duration_s=float(sys.argv[2])))
    print(f"{m.name}, {m.sim.duration_s:g} s: controller held over dt vs evaluated continuously")
    for dt, gap, at in hold_effect(m):
        print(f"  dt {dt * 1e3:g} ms: max load position difference {gap * 1e3:.4f} mm "
              f"at t = {at:.2f} s")
