"""What `slung plan --fastest` writes: the mission with the found timing (YAML) and the figure
of flight time against each limited metric (issue 18)."""

from __future__ import annotations

from collections.abc import Sequence

from slungcli.mission import Mission
from slungcli.sweep.fastest import PROFILES, Candidate, FastestReport, Limit, _candidate, fly


def written_mission_yaml(mission: Mission, report: FastestReport) -> str:
    """The mission with the found timing as explicit keys (and sim.duration_s), as YAML: `slung
    sim` of it flies exactly the chosen candidate."""
    import yaml

    data = mission.to_dict()
    c = report.chosen
    head = (f"# slung plan --fastest: {c.profile} timing, {c.duration_s:.3f} s, within "
            + ", ".join(x.text() for x in report.limits)
            + (f" (seeds {', '.join(map(str, report.seeds))})" if len(report.seeds) > 1 else "")
            + f"; binding: {report.binding}\n")
    if not report.met:
        head = "# NOT MET: the closest candidate found\n" + head
    return head + yaml.safe_dump(data, sort_keys=False)



def fastest_figure_png(name: str, report: FastestReport,
                       extra: Sequence[Candidate] = ()) -> bytes:
    """Flight time (the reference's duration) against each limited metric, one curve per
    profile searched (and `extra` points, e.g. the mission's own constant-speed timing), the
    limit drawn, the chosen candidate marked."""
    import io

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    limits = report.limits
    fig, axes = plt.subplots(1, len(limits), figsize=(5.0 * len(limits), 4.2), dpi=100,
                             squeeze=False)
    fig.suptitle(f"{name}: flight time against the limited metrics (slung plan --fastest)")
    colours = {"constant-speed": "C7", "smooth": "C0", "shaped": "C1"}
    for ax, lim in zip(axes[0], limits, strict=True):
        for prof in ("constant-speed", *PROFILES):
            pts = sorted((k.duration_s, k.values.get(lim.metric)) for k in
                          (*report.candidates, *extra) if k.profile == prof
                          and k.values.get(lim.metric) is not None)
            if pts:
                d, v = zip(*pts, strict=True)
                ax.plot(d, v, "o-" if len(pts) > 1 else "s", ms=4, color=colours[prof],
                        label=prof)
        ax.axhline(lim.value, color="C3", ls="--", lw=1, label=f"limit ({lim.text()})")
        c = report.chosen
        if c.values.get(lim.metric) is not None:
            ax.plot([c.duration_s], [c.values[lim.metric]], "*", ms=14, color="C2",
                    label=f"chosen: {c.profile}, {c.duration_s:.2f} s")
        ax.set_xscale("log")
        ax.set_xlabel("flight time (reference duration) [s]")
        ax.set_ylabel(lim.metric)
        ax.grid(alpha=0.3, which="both")
        ax.legend(fontsize=8)
    fig.tight_layout()
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png")
    plt.close(fig)
    return buffer.getvalue()


def own_timing_candidate(mission: Mission, limits: Sequence[Limit]) -> Candidate:
    """The mission's own timing flown (its seed), as a candidate: the figure's reference point
    (the paper's constant-speed 180 s for scenario 3)."""
    per_seed = [fly(mission, mission.sim.seed, [x.metric for x in limits])]
    return _candidate(mission.reference.timing.profile, 1.0, mission, per_seed, limits)
