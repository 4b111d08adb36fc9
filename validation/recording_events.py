"""Every failed check made easy to find in the run's recording (``docs/design.md``, "The Rerun
recording"):

    world/violations/<id>       Points3D, static: the failed checks' worst place, labelled with
                                each check's name, value and limit (checks failed at one place,
                                such as a crash's, share one marker named by the first; at most
                                LABEL_LINES lines), and a pin (LineStrips3D) from the ground to
                                well above it
    violations                  TextLog on ``sim_time``: one error entry per failed check at its
                                time (plan checks at 0), and the verdict at 0
    events/<id>                 StateChange on ``sim_time``: the check's name from its time for
                                MOMENT_S, then reset: a named moment in the viewer's state
                                timeline (its nearest to a bookmark); events/verdict at 0

``violation_views()`` is the blueprint's place for them: the text log beside the state timeline.
"""

from __future__ import annotations

import math

import numpy as np

MOMENT_S = 1.0  # how long a named moment lasts on the state timeline, s
COLOUR = (255, 0, 255)


def violation_views():
    """The blueprint's text log of violations beside the timeline of named moments."""
    import rerun.blueprint as rrb

    return rrb.Horizontal(
        rrb.TextLogView(origin="/violations", name="violations"),
        rrb.StateTimelineView(origin="/events", name="moments"),
        column_shares=[3, 2],
    )


def describe(c) -> str:
    """One line of a failed check: name, value, limit, time and detail."""
    when = f" at t = {c.when:.2f} s" if c.when is not None else ""
    return f"{short(c)}{when} {c.detail}".strip()


def short(c) -> str:
    """A failed check's name, value and limit: its label in the 3-D view."""
    value = f"{c.value:.3g} {c.unit}".strip() if math.isfinite(c.value) else "no value"
    op = "≥" if c.kind == "min" else "≤"
    return f"{c.name}: {value} (limit {op} {c.limit:g})"


LABEL_LINES = 4  # the failed checks a marker names; the rest counted


def places(checks, radius: float) -> list[tuple[tuple[float, float, float], list]]:
    """The failed checks grouped by where they are worst: checks within ``radius`` of a group's
    first share its marker (a crash fails several checks at one place), in the checks' order."""
    groups: list[tuple[tuple[float, float, float], list]] = []
    for c in checks:
        for where, members in groups:
            if math.dist(where, c.where) <= radius:
                members.append(c)
                break
        else:
            groups.append((tuple(float(v) for v in c.where), [c]))
    return groups


def label(members) -> str:
    """A marker's label: one line per check (name, value, limit), at most ``LABEL_LINES``; the
    full lines, with time and detail, are in the text log."""
    lines = [short(c) for c in members[:LABEL_LINES]]
    if len(members) > LABEL_LINES:
        lines.append(f"and {len(members) - LABEL_LINES} more (the violations log)")
    return "\n".join(lines)


def log_violations(rec, o) -> None:
    """Log the markers, text entries and named moments of ``o``'s failed checks into ``rec``."""
    import rerun as rr

    sc = o.scene
    bad = [c for c in o.checks if not c.passed]
    for c in bad:
        t = c.when or 0.0
        rec.set_time("sim_time", duration=t)
        rec.log("violations", rr.TextLog(describe(c), level=rr.TextLogLevel.ERROR))
        rec.log(f"events/{c.id}", rr.StateChange(state=c.name))
        rec.set_time("sim_time", duration=t + MOMENT_S)
        rec.log(f"events/{c.id}", rr.StateChange(state=""))
    rec.reset_time()
    located = [c for c in bad if c.where is not None and all(map(math.isfinite, c.where))]
    radius = max(1.0, sc.terrain.width_m / 300)
    for where, members in places(located, 3 * radius):
        x, y, z = where
        ground = float(sc.terrain.height(np.array([[x, y]]))[0])
        top = max(z, ground) + max(2 * abs(z - ground), 10 * radius)
        path = f"world/violations/{members[0].id}"  # the group's first check names it
        rec.log(
            path,
            rr.Points3D([where], labels=[label(members)], colors=[COLOUR], radii=[radius * 1.5]),
            static=True,
        )
        rec.log(
            f"{path}/pin",
            rr.LineStrips3D([[(x, y, ground), (x, y, top)]], colors=[COLOUR], radii=[radius / 4]),
            static=True,
        )
    rec.set_time("sim_time", duration=0.0)
    ok = o.verdict == "flyable"
    rec.log(
        "violations",
        rr.TextLog(
            f"verdict: {o.verdict}",
            level=rr.TextLogLevel.INFO if ok else rr.TextLogLevel.ERROR,
        ),
    )
    rec.log("events/verdict", rr.StateChange(state=f"verdict: {o.verdict}"))
