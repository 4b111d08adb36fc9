"""What blocks a path, in words: the reasons no path on the planes can keep the limits, known
before trying (:func:`impossible`, used by ``psoba.repair`` and by replanning), and, for a plan
that is not feasible, the constraint that blocks it most and whether the search's corridor
confines it (:func:`blocking`; docs/model.md, "Encoding" and "Repair").
"""

from __future__ import annotations

import math

import numpy as np

from .constraints import Limits, Measure, obstacle_distances
from .encoding import Encoding

KINDS = {
    "terrain": "the terrain clearance",
    "ceiling": "the ceiling",
    "building": "the buildings",
    "no_fly": "the no-fly zones",
    "threat": "the threat radii",
    "pitch": "the pitch limit",
    "turn": "the turn limit",
    "segment": "the minimum segment length",
}
SPATIAL = ("terrain", "ceiling", "building", "no_fly", "threat")


def impossible(scene, enc: Encoding, lim: Limits) -> str:
    """Why no path on these planes can keep the limits, when that can be said before trying;
    "" otherwise.

    - the ceiling at or below the minimum clearance: no height above the terrain is in both;
    - a take-off or landing point (fixed) that breaks a spatial limit itself;
    - a climb from take-off to landing steeper than the pitch limit over the longest horizontal
      path the planes allow: a curve's horizontal length is at most its control polygon's, and
      |Δz| ≤ tan θ_max · (horizontal length) for any curve that keeps the pitch limit.
    """
    air = scene.airspace
    if air.ceiling_agl_m <= lim.d_min:
        return (
            f"the ceiling ({air.ceiling_agl_m:g} m above the ground) is not above the minimum "
            f"clearance ({lim.d_min:g} m): no height keeps both"
        )
    ends = np.array([enc.start, enc.goal])
    h = scene.terrain.clearance(ends)
    for k, name in enumerate(("take-off", "landing")):
        if h[k] < lim.d_min - 1e-6 or h[k] > air.ceiling_agl_m + 1e-6:
            return (
                f"the {name} point is {h[k]:.2f} m above the ground, outside "
                f"[{lim.d_min:g}, {air.ceiling_agl_m:g}] m, and it is fixed"
            )
        for kind, d in obstacle_distances(scene, ends[k : k + 1]).items():
            if d[0] < lim.margin_m - 1e-6:
                return (
                    f"the {name} point is {d[0]:.2f} m from a {kind.replace('_', '-')} "
                    f"obstacle, within the {lim.margin_m:g} m margin, and it is fixed"
                )
    lo = np.concatenate([[0.0], enc.lat_lo, [0.0]])
    hi = np.concatenate([[0.0], enc.lat_hi, [0.0]])
    side = np.maximum(np.abs(hi[1:] - lo[:-1]), np.abs(hi[:-1] - lo[1:]))
    longest = float(np.hypot(enc.plane_spacing_m, side).sum())
    climb = abs(float(enc.goal[2] - enc.start[2]))
    if climb > math.tan(math.radians(lim.max_pitch_deg)) * longest:
        return (
            f"the landing point is {climb:.1f} m {'above' if enc.goal[2] > enc.start[2] else 'below'} "
            f"the take-off point and no path on the planes runs more than {longest:.1f} m "
            f"horizontally: it would climb at {math.degrees(math.atan2(climb, longest)):.1f}° on "
            f"average, more than the {lim.max_pitch_deg:g}° pitch limit"
        )
    return ""


def corridor_bound(enc: Encoding) -> str:
    """Where the encoding's corridor (±``corridor``·|SE_h|, docs/model.md "Encoding") and not the
    terrain's edge ends the planes' lateral range, in words; "" when the terrain ends it on every
    plane (the search covers the terrain across the track)."""
    wide = Encoding(enc.scene, enc.n_nodes, corridor=max(10.0, enc.corridor))  # the terrain's
    half = enc.corridor * float(np.hypot(*(enc.goal[:2] - enc.start[:2])))
    left = bool(np.any(enc.lat_hi < wide.lat_hi - 1e-6))
    right = bool(np.any(enc.lat_lo > wide.lat_lo + 1e-6))
    if not (left or right):
        return ""
    side = "either side" if left and right else ("the left" if left else "the right")
    return (
        f"the search is confined to the encoding's corridor, {enc.corridor:g}·|SE_h| = "
        f"{half:.0f} m either side of the line from take-off to landing, and the terrain goes on "
        f"beyond it on {side}: a way round further out cannot be reached (PlanParams.corridor, "
        "up to 10, widens it)"
    )


def blocking(enc: Encoding, after: Measure) -> str:
    """What blocks a plan that breaks a limit: the constraint with the largest violation left
    (``after.breaches`` come worst first) and, when it is a spatial one, whether the corridor
    confines the search (:func:`corridor_bound`); "" when nothing is broken."""
    if not after.breaches:
        return ""
    worst = after.breaches[0]
    kind = KINDS.get(worst.constraint, worst.constraint)
    share = after.terms.get(worst.constraint, 0.0)
    out = f"blocked by {kind} (the largest violation left: {share:.3g} of {after.total:.3g})"
    if worst.constraint in SPATIAL:
        bound = corridor_bound(enc)
        out += f"; {bound}" if bound else ""
    return out
