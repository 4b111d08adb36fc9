"""The earlier plans of a replanned run in its recording (validation.replan).

    world/attempts/K/plan    static: attempt K's smoothed curve, faded, labelled with what
                             failed and what changed (every attempt but the outcome's)
    world/attempts/K/worst   static: the worst points of its failed checks

The outcome's own plan is ``plan/<algorithm>/curve`` as in a run without replanning.
"""

from __future__ import annotations

import numpy as np

FADED = (140, 0, 40, 70)  # the plan's colour (recording.py), mostly transparent
WORST = (255, 140, 0, 160)


def write_attempts(rec, o) -> None:
    """Log every attempt of ``o`` but the chosen one; nothing for a run of one attempt."""
    import rerun as rr

    width = max(0.1, o.scene.terrain.width_m / 3000)
    for a in o.attempts:
        e = a.entry
        if e["chosen"]:
            continue
        k = e["index"]
        label = f"attempt {k}: {e['verdict']}; {e['outcome']}"
        rec.log(
            f"world/attempts/{k}/plan",
            rr.LineStrips3D([a.plan.curve], colors=[FADED], radii=[width], labels=[label]),
            static=True,
        )
        pts = [f["where_m"] for f in e["actionable"] if f["where_m"] is not None]
        if pts:
            rec.log(
                f"world/attempts/{k}/worst",
                rr.Points3D(
                    np.asarray(pts, float),
                    colors=[WORST],
                    radii=[2 * width],
                    labels=[f["check"] for f in e["actionable"] if f["where_m"] is not None],
                ),
                static=True,
            )
