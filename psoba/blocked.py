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
    "service_ceiling": "the vehicle's service ceiling",
    "building": "the buildings",
    "no_fly": "the no-fly zones",
    "threat": "the threat radii",
    "pitch": "the pitch limit",
    "turn": "the turn limit",
    "segment": "the minimum segment length",
}
SPATIAL = ("terrain", "ceiling", "building", "no_fly", "threat")
WALL_GRID = (48, 16)  # lateral × vertical points a plane is tried at (:func:`walled`)


def impossible(scene, enc: Encoding, lim: Limits) -> str:
    """Why no path on these planes can keep the limits, when that can be said before trying;
    "" otherwise.

    - the ceiling at or below the minimum clearance: no height above the terrain is in both;
    - a take-off or landing point (fixed) that breaks a spatial limit itself;
    - a climb from take-off to landing steeper than the pitch limit over the longest horizontal
      path the planes allow: a curve's horizontal length is at most its control polygon's, and
      |Δz| ≤ tan θ_max · (horizontal length) for any curve that keeps the pitch limit;
    - a plane every point of which, within reach, breaks an obstacle's margin (:func:`walled`).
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
    return walled(scene, enc, lim)


def walled(scene, enc: Encoding, lim: Limits) -> str:
    """A plane no path gets through, in words, or "". Every curve crosses every plane at a lateral
    offset within the planes' widest range (a convex combination of its control points') and a
    height between the clearance and the ceiling (or the encoding's top): when a grid of
    ``WALL_GRID`` points over that rectangle of a plane all lie deeper inside the obstacles than
    the margin and the grid's covering radius (times the distances' Lipschitz bound: 1, or a
    cone's side measured horizontally), every point of it breaks the margin."""
    if not obstacle_distances(scene, enc.start[None]):
        return ""
    air, t = scene.airspace, scene.terrain
    lo, hi = min(float(enc.lat_lo.min()), 0.0), max(float(enc.lat_hi.max()), 0.0)
    n_lat, n_h = WALL_GRID
    dl = (hi - lo) / n_lat
    lat = lo + (np.arange(n_lat) + 0.5) * dl
    xy = enc.base[:, None, :] + lat[None, :, None] * enc.lateral  # (n, n_lat, 2)
    ground = t.height(xy)
    top = np.minimum(air.ceiling_agl_m, enc.z_hi - ground.min(axis=1))  # (n,) above the ground
    dh = (top - lim.d_min) / n_h
    h = lim.d_min + (np.arange(n_h) + 0.5)[None, :] * dh[:, None]  # (n, n_h)
    pts = np.concatenate(
        [np.broadcast_to(xy[:, :, None, :], (*xy.shape[:2], n_h, 2)),
         (ground[:, :, None] + h[:, None, :])[..., None]], axis=-1,
    )  # fmt: skip
    lip = max([1.0] + [math.hypot(1.0, z.radius_m / (z.top_m - z.base_m))
                       for z in scene.no_fly if z.shape == "cone"])  # fmt: skip
    r = lip * np.hypot(dl / 2, dh / 2 + t.slope_bound * dl / 2)  # (n,)
    near = obstacle_distances(scene, pts.reshape(-1, 3))
    d = np.min(np.stack(list(near.values())), axis=0).reshape(pts.shape[:3])
    shut = np.all(d < (lim.margin_m - r)[:, None, None], axis=(1, 2)) & (top > lim.d_min)
    if not shut.any():
        return ""
    k = int(np.argmax(shut))
    along = float(np.hypot(*(enc.base[k] - enc.start[:2])))
    kinds = [KINDS[kd] for kd, v in near.items() if np.any(v.reshape(d.shape)[k] == d[k])]
    ceiling = f"{air.ceiling_agl_m:g} m" if math.isfinite(air.ceiling_agl_m) else "the search's top"
    bound = corridor_bound(enc)
    return (
        f"every point of the plane {along:.0f} m along the track from the take-off point, from "
        f"{-lo:.0f} m right to {hi:.0f} m left of the line and from {lim.d_min:g} to {ceiling} "
        f"above the ground, lies within {lim.margin_m:g} m of {' or '.join(kinds)}: no path on "
        "the planes gets through" + (f"; {bound}" if bound else "")
    )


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


def blocking(enc: Encoding, after: Measure, said: str = "") -> str:
    """What blocks a plan that breaks a limit: the constraint with the largest violation left
    (``after.breaches`` come worst first) and, when it is a spatial one, whether the corridor
    confines the search (:func:`corridor_bound`, unless ``said`` says it already); "" when
    nothing is broken."""
    if not after.breaches:
        return ""
    worst = after.breaches[0]
    kind = KINDS.get(worst.constraint, worst.constraint)
    share = after.terms.get(worst.constraint, 0.0)
    out = f"blocked by {kind} (the largest violation left: {share:.3g} of {after.total:.3g})"
    top = enc.scene.airspace.ceiling_amsl_m
    held = [b for b in after.breaches if b.constraint == "terrain" and b.where_m[2] >= top - 0.5]
    if held:  # the terrain breached where the path is held at the top
        out += (
            f"; the path is held at the vehicle's service ceiling of {top:g} m above sea level "
            "(max_altitude_amsl_m), under which the terrain there leaves less than the clearance"
        )
    if worst.constraint in SPATIAL:
        bound = corridor_bound(enc)
        out += f"; {bound}" if bound and bound not in said else ""
    return out
