"""Obstacle geometry: signed distance and penetration depth of every kind of obstacle.

The one place where the shapes of a scene's obstacles are written (docs/design.md, "Scene files"):
the planner's cost, the flyability checks, the flight loop's crash test and scene validation all
measure points against them here. Local ENU metres, absolute heights, points of shape (..., 3).

Kinds
    box       a building: the axis-aligned footprint ``center ± size/2`` up to its roof, with no
              bottom (it stands on the terrain; below the ground is the terrain's business);
    cylinder  a vertical no-fly zone of radius r up to its top (inf: unbounded upward);
    cone      a vertical no-fly zone whose radius shrinks linearly from r at its base to 0 at
              its top (the paper's "spikes");
    sphere    a threat source's no-go radius around a point;
    prism     a polygon footprint, holes allowed, from a floor (none: from below the ground)
              up to a top (inf: unbounded): the shape of building footprints and restriction
              areas from GIS data (:class:`Prism`, whose code is :mod:`psoba.polygons`).

Conventions
    signed distance  metres to the surface, negative inside. Euclidean for box, cylinder, sphere
                     and prism; a cone's side is measured horizontally, from the point to the
                     cone's radius at the point's height.
    depth            how far inside a point is, 0 outside: max(0, −signed distance), the distance
                     to leave the obstacle by its side or its top. The planner's penalties are
                     proportional to it.
    collections      the signed distance to several obstacles is the minimum over them (inf when
                     there are none), the depth the maximum (0 when there are none).

The depth functions of collections are the cost function's hot path: they test one obstacle at a
time (scenes have few) and compute a depth only where a cheap bounding test says a point can be
inside; prisms, of which a GIS file may bring hundreds, are tested all at once instead (a
:class:`PrismSet`: every point against every prism's box in one comparison, then the polygon test
on the pairs inside a box). :func:`box_table` and :func:`first_box_hit`, :func:`prism_table` and
:func:`first_prism_hit` are the scalar, pure-Python form of the box and prism tests, for a loop
that asks about one point at a time.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np

from .polygons import (  # noqa: F401  (the prism names are psoba.geometry's too)
    Prism,
    PrismRow,
    PrismSet,
    polygon_area,
    polygon_signed_distance,
    prepared,
    prism_signed_distance,
)

if TYPE_CHECKING:
    from .scene import Building, NoFlyZone, Threat

BoxRow = tuple[float, float, float, float, float]


def _points(xyz) -> np.ndarray:
    return np.asarray(xyz, dtype=np.float64)


def horizontal_distance(xyz: np.ndarray, center_xy: Sequence[float]) -> np.ndarray:
    """(...) horizontal distance in metres from points (..., 2 or 3) to a vertical line."""
    p = _points(xyz)
    return np.hypot(p[..., 0] - center_xy[0], p[..., 1] - center_xy[1])


def _extruded(side: np.ndarray, above: np.ndarray) -> np.ndarray:
    """Signed distance to a vertical extrusion from its horizontal signed distance ``side`` and
    the height ``above`` its top (−inf for no top)."""
    return np.where(
        (side > 0) | (above > 0),
        np.hypot(np.maximum(side, 0), np.maximum(above, 0)),
        np.maximum(side, above),
    )


# ------------------------------------------------------------------ box
def box_signed_distance(
    xyz: np.ndarray, center_xy: Sequence[float], size_xy: Sequence[float], roof_z: float
) -> np.ndarray:
    """(...) signed distance to a box of footprint ``center_xy ± size_xy/2`` up to ``roof_z``."""
    p = _points(xyz)
    qx = np.abs(p[..., 0] - center_xy[0]) - size_xy[0] / 2
    qy = np.abs(p[..., 1] - center_xy[1]) - size_xy[1] / 2
    qz = p[..., 2] - roof_z
    outside = np.sqrt(np.maximum(qx, 0) ** 2 + np.maximum(qy, 0) ** 2 + np.maximum(qz, 0) ** 2)
    inside = np.minimum(np.maximum(np.maximum(qx, qy), qz), 0.0)
    return outside + inside


def buildings_signed_distance(buildings: Sequence[Building], xyz: np.ndarray) -> np.ndarray:
    """(...) signed distance to the nearest building (inf when there is none)."""
    p = _points(xyz)
    out = np.full(p.shape[:-1], np.inf)
    for b in buildings:
        np.minimum(out, box_signed_distance(p, b.center_m, b.size_m[:2], b.roof_m), out=out)
    return out


def _zeros(shape, out: np.ndarray | None) -> np.ndarray:
    if out is None:
        return np.zeros(shape)
    if not out.flags.c_contiguous:  # the depths are written through a flat view of it
        raise ValueError("out must be a C-contiguous array")
    out[...] = 0.0
    return out


def _work(ws, shape) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A float and two bool work arrays of ``shape``: of the workspace ``ws``, or new."""
    if ws is None:
        return np.empty(shape), np.empty(shape, bool), np.empty(shape, bool)
    return ws.get("geo_t", shape), ws.get("geo_m", shape, bool), ws.get("geo_n", shape, bool)


def buildings_depth(
    buildings: Sequence[Building], xyz: np.ndarray, out=None, ws=None
) -> np.ndarray:
    """(...) metres inside the deepest building (distance to leave it by a wall or the roof);
    written into ``out`` when given, work arrays from the workspace ``ws`` when given."""
    p = _points(xyz)
    x, y, z = p[..., 0], p[..., 1], p[..., 2]
    out = _zeros(p.shape[:-1], out)
    t, inside, below = _work(ws, p.shape[:-1]) if buildings else (None,) * 3
    flat = out.reshape(-1)  # a view: ``out`` is contiguous
    for b in buildings:
        (cx, cy), (w, d, _) = b.center_m, b.size_m
        ax = np.abs(np.subtract(x, cx, out=t), out=t)
        np.less(ax, 0.5 * w, out=inside)  # 0.5·w − |x − cx| > 0
        inside &= np.less(z, b.roof_m, out=below)
        idx = np.flatnonzero(inside)  # one pass over the mask, then the few points inside
        if not idx.size:
            continue
        zi = _at(z, idx)
        ay = 0.5 * d - np.abs(_at(y, idx) - cy)
        depth = np.minimum(np.minimum(0.5 * w - _at(ax, idx), ay), b.roof_m - zi)
        flat[idx] = np.maximum(flat[idx], depth)
    return out


def _at(a: np.ndarray, idx: np.ndarray) -> np.ndarray:
    """The elements of ``a`` at flat (C-order) indices ``idx``."""
    return a.reshape(-1)[idx]


def box_table(buildings: Sequence[Building]) -> tuple[BoxRow, ...]:
    """(xmin, xmax, ymin, ymax, roof_z) of each building, for scalar point tests."""
    rows = []
    for b in buildings:
        (cx, cy), (w, d, _) = b.center_m, b.size_m
        rows.append(
            (
                float(cx - 0.5 * w),
                float(cx + 0.5 * w),
                float(cy - 0.5 * d),
                float(cy + 0.5 * d),
                float(b.roof_m),
            )
        )
    return tuple(rows)


def first_box_hit(
    table: Sequence[BoxRow], x: float, y: float, z: float, margin: float = 0.0
) -> int:
    """Index of the first box within ``margin`` metres of the point (x, y, z), else -1: its
    signed distance (:func:`box_signed_distance`, Euclidean, so that the box grown by the margin
    has rounded edges and corners) is under the margin; at margin 0, the point strictly inside.
    Pure Python floats, no numpy (it runs every physics step near a building)."""
    m2 = margin * margin
    for i, (x0, x1, y0, y1, top) in enumerate(table):
        if z < top + margin and x0 - margin < x < x1 + margin and y0 - margin < y < y1 + margin:
            if margin <= 0.0:  # strictly inside: the test above is exact
                return i
            dx = x0 - x if x < x0 else (x - x1 if x > x1 else 0.0)
            dy = y0 - y if y < y0 else (y - y1 if y > y1 else 0.0)
            dz = z - top if z > top else 0.0
            if (dz < margin) if dx == 0.0 and dy == 0.0 else (dx * dx + dy * dy + dz * dz < m2):
                return i
    return -1


# ------------------------------------------------------------------ cylinder and cone
def _vertical_signed_distance(
    p: np.ndarray, center_xy, radius: float, base_z: float, top_z: float, cone: bool
) -> np.ndarray:
    dh = horizontal_distance(p, center_xy)
    if cone:
        frac = np.clip((p[..., 2] - base_z) / (top_z - base_z), 0.0, 1.0)
        side = dh - radius * (1 - frac)
    else:
        side = dh - radius
    above = p[..., 2] - top_z if math.isfinite(top_z) else np.full(dh.shape, -np.inf)
    return _extruded(side, above)


def cylinder_signed_distance(
    xyz: np.ndarray, center_xy: Sequence[float], radius: float, top_z: float = math.inf
) -> np.ndarray:
    """(...) signed distance to a vertical cylinder up to ``top_z`` (inf: unbounded)."""
    return _vertical_signed_distance(_points(xyz), center_xy, radius, -math.inf, top_z, False)


def cone_signed_distance(
    xyz: np.ndarray, center_xy: Sequence[float], radius: float, base_z: float, top_z: float
) -> np.ndarray:
    """(...) signed distance to a vertical cone (radius ``radius`` at ``base_z``, 0 at ``top_z``);
    its side measured horizontally."""
    return _vertical_signed_distance(_points(xyz), center_xy, radius, base_z, top_z, True)


def no_fly_signed_distance(zones: Sequence[NoFlyZone], xyz: np.ndarray) -> np.ndarray:
    """(...) signed distance to the nearest no-fly zone (inf when there is none)."""
    p = _points(xyz)
    out = np.full(p.shape[:-1], np.inf)
    for z in zones:
        d = _vertical_signed_distance(
            p, z.center_m, z.radius_m, z.base_m, z.top_m, z.shape == "cone"
        )
        np.minimum(out, d, out=out)
    return out


def no_fly_depth(zones: Sequence[NoFlyZone], xyz: np.ndarray, out=None, ws=None) -> np.ndarray:
    """(...) metres inside the deepest no-fly zone (horizontally, or below its top); ``out``
    and ``ws`` as for :func:`buildings_depth`."""
    p = _points(xyz)
    x, y, z = p[..., 0], p[..., 1], p[..., 2]
    out = _zeros(p.shape[:-1], out)
    t, near, m = _work(ws, p.shape[:-1]) if zones else (None,) * 3
    flat = out.reshape(-1)  # a view: ``out`` is contiguous
    for zone in zones:
        cx, cy = zone.center_m
        r = zone.radius_m
        np.less(np.abs(np.subtract(x, cx, out=t), out=t), r, out=near)
        near &= np.less(np.abs(np.subtract(y, cy, out=t), out=t), r, out=m)
        near &= np.less(z, zone.top_m, out=m)
        idx = np.flatnonzero(near)
        if not idx.size:
            continue
        xn, yn, zn = _at(x, idx), _at(y, idx), _at(z, idx)
        dh = np.hypot(xn - cx, yn - cy)
        if zone.shape == "cone":
            frac = np.clip((zn - zone.base_m) / (zone.top_m - zone.base_m), 0.0, 1.0)
            depth = r * (1.0 - frac) - dh
        else:
            depth = r - dh
        if math.isfinite(zone.top_m):
            np.minimum(depth, zone.top_m - zn, out=depth)
        flat[idx] = np.maximum(flat[idx], depth)
    return out


# ------------------------------------------------------------------ sphere
def point_distance(xyz: np.ndarray, center: Sequence[float]) -> np.ndarray:
    """(...) distance in metres from points (..., 3) to one point."""
    p = _points(xyz)
    cx, cy, cz = center
    return np.sqrt((p[..., 0] - cx) ** 2 + (p[..., 1] - cy) ** 2 + (p[..., 2] - cz) ** 2)


def sphere_signed_distance(xyz: np.ndarray, center: Sequence[float], radius: float) -> np.ndarray:
    """(...) signed distance to a sphere."""
    return point_distance(xyz, center) - radius


def threat_distances(threats: Sequence[Threat], xyz: np.ndarray, ws=None) -> list[np.ndarray]:
    """Distance from points (..., 3) to each threat's centre: K arrays (...); with a
    :class:`psoba.workspace.Workspace` ``ws``, work arrays of it (the same values)."""
    p = _points(xyz)
    if ws is None:
        return [point_distance(p, t.center_m) for t in threats]
    shape, out = p.shape[:-1], []
    t2 = ws.get("thr_t", shape)
    for k, th in enumerate(threats):  # √((x − cx)² + (y − cy)² + (z − cz)²), as point_distance
        d = ws.get(f"thr_{k}", shape)
        for axis, c in enumerate(th.center_m):
            q = d if axis == 0 else t2
            np.subtract(p[..., axis], c, out=q)
            np.multiply(q, q, out=q)
            if axis:
                np.add(d, q, out=d)
        out.append(np.sqrt(d, out=d))
    return out


def threats_depth(
    radii: Sequence[float],
    distances: Sequence[np.ndarray],
    shape,
    out: np.ndarray | None = None,
    tmp: np.ndarray | None = None,
) -> np.ndarray:
    """(``shape``) metres inside the deepest threat radius, from :func:`threat_distances`
    (written into ``out`` when given; ``tmp``: a work array of the same shape)."""
    # an elementwise maximum over the few threats: a reduction along a short trailing axis is
    # the slowest way NumPy has to do it (same result)
    if out is None:
        out = np.zeros(shape)
    else:
        out[...] = 0.0
    for d, r in zip(distances, radii, strict=True):
        np.maximum(out, np.subtract(r, d, out=tmp), out=out)
    return out


def threats_signed_distance(threats: Sequence[Threat], xyz: np.ndarray) -> np.ndarray:
    """(...) signed distance to the nearest threat radius (inf when there is none)."""
    p = _points(xyz)
    out = np.full(p.shape[:-1], np.inf)
    for t in threats:
        np.minimum(out, sphere_signed_distance(p, t.center_m, t.radius_m), out=out)
    return out


# ------------------------------------------------------------------ polygon prism
# (the prisms themselves, and their vectorised queries, are psoba.polygons)
def prisms_signed_distance(prisms: Sequence[Prism] | PrismSet, xyz: np.ndarray) -> np.ndarray:
    """(...) signed distance to the nearest prism (inf when there is none)."""
    return prepared(prisms).signed_distance(xyz)


def prisms_depth(prisms: Sequence[Prism] | PrismSet, xyz: np.ndarray) -> np.ndarray:
    """(...) metres inside the deepest prism (distance to leave it by a side, the top or the
    floor)."""
    return prepared(prisms).depth(xyz)


def prism_table(prisms: Sequence[Prism] | PrismSet) -> tuple[PrismRow, ...]:
    """(xmin, xmax, ymin, ymax, floor, top, edges) of each prism, for scalar point tests."""
    return prepared(prisms).table()


def first_prism_hit(
    table: Sequence[PrismRow], x: float, y: float, z: float, margin: float = 0.0
) -> int:
    """Index of the first prism within ``margin`` metres of the point (x, y, z), else -1: its
    signed distance (:func:`prisms_signed_distance`: the horizontal distance to the footprint
    and the height above the top or below the floor, combined as a Euclidean distance) is under
    the margin; at margin 0, the point strictly inside. Pure Python floats, no numpy (it runs
    every physics step near a building)."""
    m2 = margin * margin
    for i, (x0, x1, y0, y1, lo, hi, edges) in enumerate(table):
        if not (
            lo - margin < z < hi + margin
            and x0 - margin < x < x1 + margin
            and y0 - margin < y < y1 + margin
        ):
            continue
        dz = z - hi if z > hi else (lo - z if z < lo else 0.0)
        inside = False
        near2 = math.inf  # the squared horizontal distance to the nearest edge
        for ax, ay, bx, by in edges:
            ex, ey = bx - ax, by - ay
            wx, wy = x - ax, y - ay
            if (ay > y) != (by > y) and (wx * ey - ex * wy) * ey < 0:
                inside = not inside
            if margin > 0.0:
                t = (wx * ex + wy * ey) / (ex * ex + ey * ey)
                t = 0.0 if t < 0.0 else (1.0 if t > 1.0 else t)
                e2 = (wx - ex * t) ** 2 + (wy - ey * t) ** 2
                if e2 < near2:
                    near2 = e2
        if inside:  # over or under the footprint, or in it (dz 0: the z test above)
            if margin <= 0.0 or dz < margin:
                return i
        elif margin > 0.0 and near2 + dz * dz < m2:
            return i
    return -1
