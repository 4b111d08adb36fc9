"""Geometry for the exports (``validation.exports``): the geofence mission.plan can state
truthfully, and shapes cut at the antimeridian.

Geofence. QGroundControl's plan (its "Plan File Format": ``geoFence`` with ``polygons``, each a
list of [latitude, longitude] vertices, and ``circles``, a centre and a radius, each
``inclusion`` or not) has no heights: an exclusion polygon or circle forbids its area at every
altitude, and it has no holes. So only a no-fly zone that stands from the ground up without a
ceiling is written: a cylinder as an exclusion circle, a prism as exclusion polygons, one for a
zone without holes, and for a zone with holes (a courtyard) hole-free pieces whose union is the
zone without its holes (cut along north–south lines through each hole). A zone with a ceiling,
a floor above the ground, or a cone's shape is left out of the fence (PX4 would reject a
mission that flies over or under it, or start its geofence action in flight), and named in
:func:`fence_note`.

Antimeridian. Longitudes are written within ±180°. A polygon across 180° is cut there into
parts (a fence polygon, and RFC 7946's advice for GeoJSON, section 3.1.9); a line across it is
cut into parts that meet at ±180° (GeoJSON MultiLineString).
"""

from __future__ import annotations

import dataclasses
import itertools
import math
from dataclasses import dataclass

import numpy as np

CIRCLE_VERTICES = 64  # a cylinder or cone drawn as a polygon around its base circle


@dataclass(frozen=True)
class FenceZone:
    """A no-fly zone as the exports see it: rings in local metres (the outer one first), its
    floor and top (absolute metres; −inf and inf when unbounded), and the cylinder or cone it
    is (None for a prism)."""

    name: str
    rings: list
    floor_m: float
    top_m: float
    zone: object = None
    airspace_top_m: float = math.inf  # the highest the mission may fly over the zone

    def left_out(self) -> str:
        """Why the geofence cannot hold the zone ("" when it can)."""
        if self.zone is not None and getattr(self.zone, "shape", "cylinder") == "cone":
            return "a cone"
        if self.top_m < self.airspace_top_m:
            return (
                f"a ceiling at {self.top_m:.1f} m, under the airspace's {self.airspace_top_m:.1f} m"
            )
        if self.zone is None and math.isfinite(self.floor_m):
            return "a floor above the ground"
        return ""  # a cylinder stands on the ground at its centre


def _circle(cx, cy, r, n=CIRCLE_VERTICES) -> np.ndarray:
    """A polygon around a circle (its edges touch it), anticlockwise."""
    a = 2 * np.pi * np.arange(n) / n
    R = r / math.cos(math.pi / n)
    return np.column_stack([cx + R * np.cos(a), cy + R * np.sin(a)])


def fence_zones(sc) -> list[FenceZone]:
    """Each no-fly zone: its rings (local, anticlockwise outer), floor, top, cylinder or cone,
    and the top of the airspace over it (its highest ground plus the ceiling above ground)."""
    out = [
        FenceZone(z.name, [_circle(*z.center_m, z.radius_m)], z.base_m, z.top_m, z)
        for z in sc.no_fly
    ]
    out += [
        FenceZone(pr.name, list(pr.rings), pr.floor_m, pr.top_m) for pr in sc.no_fly_prisms.prisms
    ]
    return [
        dataclasses.replace(
            f, airspace_top_m=_highest_ground(sc.terrain, f.rings[0]) + sc.airspace.ceiling_agl_m
        )
        for f in out
    ]


def _highest_ground(t, ring) -> float:
    """The highest terrain node within a cell of a ring's bounding box (the terrain's highest
    when the ring lies off it)."""
    h = t.heights_m
    (x0, y0), (x1, y1) = np.min(ring, axis=0), np.max(ring, axis=0)
    i0, i1 = (np.array([y0, y1]) - t.y0_m) / t.dy_m
    j0, j1 = (np.array([x0, x1]) - t.x0_m) / t.dx_m
    rows = slice(max(0, int(np.floor(i0)) - 1), max(0, int(np.ceil(i1)) + 2))
    cols = slice(max(0, int(np.floor(j0)) - 1), max(0, int(np.ceil(j1)) + 2))
    part = h[rows, cols]
    return float(part.max() if part.size else h.max())


def hole_free(rings) -> list[np.ndarray]:
    """Rings (local, any winding) without holes whose union is the polygon ``rings`` (outer
    ring, then holes) without its holes: the polygon cut along a north–south line through
    the inside of every hole, so that no piece can surround one. Without holes: the outer ring."""
    import shapely

    outer, *holes = (np.asarray(r, dtype=float) for r in rings)
    if not holes:
        return [outer]
    poly = shapely.Polygon(outer, holes)
    cuts = np.unique([shapely.Polygon(h).representative_point().x for h in holes])
    x0, y0, x1, y1 = poly.bounds
    edges = [x0 - 1.0, *cuts.tolist(), x1 + 1.0]
    pieces = []
    for a, b in itertools.pairwise(edges):
        part = poly.intersection(shapely.box(a, y0 - 1.0, b, y1 + 1.0))
        for q in shapely.get_parts(part):
            if q.geom_type == "Polygon" and q.area > 0.0:
                assert not q.interiors, "a piece still surrounds a hole"
                pieces.append(np.asarray(q.exterior.coords)[:-1])
    return pieces


def geofence(zones: list[FenceZone], terrain, lonlat, wound) -> dict:
    """QGroundControl's ``geoFence`` of the zones it can hold (see the module docstring);
    ``lonlat(terrain, xyz)`` and ``wound(ring, clockwise)`` are the exports' own."""
    polygons, circles = [], []
    for fz in zones:
        if fz.left_out():
            continue
        if fz.zone is not None:  # a cylinder: its base circle
            ((lon, lat, _),) = lonlat(terrain, (*fz.zone.center_m, 0.0))
            circles.append(
                {
                    "circle": {"center": [lat, lon], "radius": fz.zone.radius_m},
                    "inclusion": False,
                    "version": 1,
                }
            )
            continue
        for ring in hole_free(fz.rings):
            outer = lonlat(terrain, np.column_stack([ring, np.zeros(len(ring))]))
            for part in split_rings([np.array(outer)[:, :2]]):
                cw = wound(part[0], clockwise=True)  # QGC: clockwise
                polygons.append(
                    {
                        "inclusion": False,
                        "polygon": [[la, lo] for lo, la in cw.tolist()],
                        "version": 1,
                    }
                )
    return {"circles": circles, "polygons": polygons, "version": 2}


def fence_note(zones: list[FenceZone]) -> str:
    """One line naming the no-fly zones mission.plan's geofence leaves out and why ("" when
    none is)."""
    out = [(fz.name or "unnamed", why) for fz in zones if (why := fz.left_out())]
    if not out:
        return ""
    names = "; ".join(f"{n} ({why})" for n, why in out)
    return (
        f"mission.plan's geofence leaves out {len(out)} no-fly zone(s) a fence without heights "
        f"cannot state: {names}"
    )


# ------------------------------------------------------------------ the antimeridian
def _unwrapped(lon: np.ndarray) -> np.ndarray:
    """Longitudes made continuous along a sequence (no step over 180°)."""
    return np.unwrap(np.asarray(lon, dtype=float), period=360.0)


def crosses_antimeridian(rings) -> bool:
    """Some ring of (lon, lat, …) points steps over ±180° of longitude."""
    return any(
        len(r) > 1 and bool((np.abs(np.diff(np.asarray(r, dtype=float)[:, 0])) > 180.0).any())
        for r in rings
    )


def split_rings(rings) -> list[list[np.ndarray]]:
    """A polygon given as (lon, lat) rings (outer, then holes) as the list of its parts within
    ±180° of longitude, each [outer, *holes]: itself when it does not cross the antimeridian."""
    rings = [np.asarray(r, dtype=float)[:, :2] for r in rings]
    lon0 = rings[0][0, 0]
    un = []
    for r in rings:
        u = _unwrapped(r[:, 0])
        u += 360.0 * round((lon0 - u[0]) / 360.0)  # every ring on the outer ring's side
        un.append(np.column_stack([u, r[:, 1]]))
    allx = np.concatenate([u[:, 0] for u in un])
    if allx.min() >= -180.0 and allx.max() <= 180.0:
        return [rings]
    import shapely

    poly = shapely.Polygon(un[0], un[1:])
    out = []
    for shift in (-360.0, 0.0, 360.0):
        box = shapely.box(-180.0 + shift, -90.0, 180.0 + shift, 90.0)
        for q in shapely.get_parts(poly.intersection(box)):
            if q.geom_type != "Polygon" or q.area <= 0.0:
                continue
            q = shapely.affinity.translate(q, xoff=-shift)
            out.append(
                [np.asarray(q.exterior.coords)[:-1]]
                + [np.asarray(h.coords)[:-1] for h in q.interiors]
            )
    return out


def split_line(coords) -> list[list[list[float]]]:
    """A line of (lon, lat, z) points cut where it crosses the antimeridian: its parts, each
    ending (and the next starting) at ±180° with latitude and z interpolated."""
    c = np.asarray(coords, dtype=float).reshape(-1, 3)
    if len(c) < 2:
        return [c.tolist()]
    u = _unwrapped(c[:, 0])
    band = np.floor((u + 180.0) / 360.0)  # which copy of ±180° each point lies in
    on_edge = np.mod(u + 180.0, 360.0) == 0.0  # a point on ±180° itself: its neighbour's side
    for k in np.flatnonzero(on_edge):
        j = k - 1 if k > 0 else (1 if not on_edge[1] else -1)
        if j >= 0:
            band[k] = band[j]
            c[k, 0] = math.copysign(180.0, c[j, 0])  # written as the meridian on that side
    parts, part = [], [c[0].tolist()]
    for k in range(1, len(c)):
        if band[k] != band[k - 1]:
            edge = 360.0 * max(band[k], band[k - 1]) - 180.0  # the meridian crossed, unwrapped
            f = (edge - u[k - 1]) / (u[k] - u[k - 1])
            a, b = c[k - 1], c[k]
            lat, z = float(a[1] + f * (b[1] - a[1])), float(a[2] + f * (b[2] - a[2]))
            side = 180.0 if band[k] > band[k - 1] else -180.0  # where this part ends
            if part[-1][:2] != [side, lat]:  # unless it ends on the meridian already
                part.append([side, lat, z])
            parts.append(part)
            part = [[-side, lat, z]]
        part.append(c[k].tolist())
    return [*parts, part]
