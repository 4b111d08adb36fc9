"""The terrain's nodes on the DEM's own cell centres (see :mod:`psoba.dem`).

A DEM's value belongs to its cell's centre. The terrain built here has one node on every cell
centre of the window (and the cells just outside it, so that the nodes cover the window), holding
that cell's value unchanged: at every cell centre the terrain's height is the DEM's value, and
between them it is the bilinear interpolation of the four cells around.

The local frame maps the DEM's grid affinely, so that its cell centres fall on a regular grid:
    - a DEM in ground metres (a projected CRS in metres, or no CRS): its own CRS, shifted so that
      the window's south-west corner is the origin;
    - a geographic DEM (degrees): an equirectangular projection (``+proj=eqc``) on the DEM's
      own datum (so that PROJ applies its datum shift to WGS84: Tokyo's is 463 m), whose
      origin is the window's south-west corner and whose scales are the ground's (on the
      DEM's ellipsoid) at the window's centre: east–west N·cos φ, north–south the meridian radius M, metres per radian.
      Across a window of half-depth h the east–west scale departs by tan φ · h / M from the
      ground's (0.04 % at the edges of a 6 km window at 36.6° N). Within 6.6° of the equator,
      where N·cos φ > M, the east–west scale is M (0.67 % short on the equator). Where a scale
      would be more than the tolerance off somewhere in the window, :func:`geographic_frame`
      gives None and :mod:`psoba.dem` resamples the DEM on its transverse Mercator instead.
"""

from __future__ import annotations

import math
import re

import numpy as np

from .dem_formats import lazy_rasterio, read_heights, transform_points

_A, _F = 6378137.0, 1 / 298.257223563
_E2 = _F * (2 - _F)
_DEG = math.pi / 180.0
_TOL = 1e-6  # of a cell: a window edge this close to a cell centre is on it


def wgs84_radii(lat_deg: float) -> tuple[float, float]:
    """WGS84 (meridian radius M, prime-vertical radius N) at a geodetic latitude, metres."""
    return radii(lat_deg)


_WGS84_DATUM = re.compile(r'^GEOGCS\["[^"]*",DATUM\["WGS_1984",.*PRIMEM\["Greenwich",0[,\]]', re.S)
_SPHEROID = re.compile(r'SPHEROID\["[^"]*",\s*([0-9.eE+-]+),\s*([0-9.eE+-]+)')


def radii(lat_deg: float, a: float = _A, inv_f: float = 1 / _F) -> tuple[float, float]:
    """(meridian radius M, prime-vertical radius N) at a geodetic latitude on the ellipsoid of
    semi-major axis ``a`` and inverse flattening ``inv_f`` (WGS84's by default), metres."""
    e2 = _E2 if (a, inv_f) == (_A, 1 / _F) else (2 - 1 / inv_f) / inv_f if inv_f else 0.0
    w = 1.0 - e2 * math.sin(math.radians(lat_deg)) ** 2
    n = a / math.sqrt(w)
    return n * (1.0 - e2) / w, n


def geodetic_datum(crs, label):
    """(wgs84, a, inv_f, base WKT) of a geographic DEM's CRS: whether its datum is WGS84 (its
    degrees are WGS84's), its ellipsoid, and its WKT (GEOGCS) to build its local frame on.
    Longitudes and latitudes in another unit than degrees are a one-line DemError."""
    from .errors import DemError

    wkt = crs.to_wkt()
    unit = re.search(r'UNIT\["([^"]*)",\s*([0-9.eE+-]+)', wkt)
    if not (wkt.startswith("GEOGCS[") and unit and abs(float(unit.group(2)) / _DEG - 1) < 1e-9):
        what = unit.group(1) if unit else "an unknown unit"
        raise DemError(
            f"{label}: its longitudes and latitudes are in {what}, not degrees; warp it to "
            "degrees (gdalwarp -t_srs EPSG:4326)"
        )
    if _WGS84_DATUM.match(wkt):
        return True, _A, 1 / _F, wkt
    found = _SPHEROID.search(wkt)
    a, inv_f = (float(found.group(1)), float(found.group(2))) if found else (_A, 1 / _F)
    return False, a, inv_f, wkt


def geographic_frame(frame, ds, window, tolerance):
    """The equirectangular frame of a geographic DEM's window, or None where its scales would
    depart from the ground's by more than ``tolerance`` somewhere in the window (a window
    more than 87 km deep at 36° N, or within 3.5° of the equator).

    ``window`` is (x0, y0, x1, y1) in ``frame.crs`` (whose south-west corner becomes the origin
    and whose size in metres is kept; the whole DEM is the window of its whole rectangle, so that
    a window from [0, 0] keeps its frame). Returns (crs, rect, origin, scale): the frame's CRS, the
    window in longitude and latitude, its origin (lon0, lat0) and the scales, metres per degree
    of longitude and latitude."""
    rasterio = lazy_rasterio()
    wgs84, a, inv_f, base = geodetic_datum(ds.crs, frame.label)
    x0, y0, x1, y1 = window
    # the window's corner in the DEM's own degrees (through its datum shift, if any)
    lon, lat = transform_points(
        frame.label,
        frame.crs,
        "EPSG:4326" if wgs84 else ds.crs,
        [x0, 0.5 * (x0 + x1)],
        [y0, 0.5 * (y0 + y1)],
    )
    lon0, lat0, lat_c = float(lon[0]), float(lat[0]), float(lat[1])
    m, n = radii(lat_c, a, inv_f)
    east = n * math.cos(math.radians(lat_c))
    rc = min(1.0, east / m)
    # PROJ's eqc is spherical with the ellipsoid's semi-major axis a: x = a·rc·Δλ, y = a·Δφ;
    # a unit of a/M metres makes them M·rc·Δλ and M·Δφ.
    if wgs84:
        crs = rasterio.crs.CRS.from_proj4(
            f"+proj=eqc +lat_ts={math.degrees(math.acos(rc)):.15g} +lat_0={lat0:.15g} "
            f"+lon_0={lon0:.15g} +x_0=0 +y_0=0 +datum=WGS84 +to_meter={_A / m:.17g} +no_defs"
        )
    else:  # on the DEM's own datum, so that PROJ shifts it to WGS84 and back
        crs = rasterio.crs.CRS.from_wkt(
            f'PROJCS["local equirectangular",{base},PROJECTION["Equirectangular"],'
            f'PARAMETER["latitude_of_origin",{lat0:.15g}],'
            f'PARAMETER["central_meridian",{lon0:.15g}],'
            f'PARAMETER["standard_parallel_1",{math.degrees(math.acos(rc)):.15g}],'
            'PARAMETER["false_easting",0],PARAMETER["false_northing",0],'
            f'UNIT["local metre",{a / m:.17g}],AXIS["Easting",EAST],AXIS["Northing",NORTH]]'
        )
    k = math.pi / 180.0
    scale = (m * rc * k, m * k)
    rect = (lon0, lat0, lon0 + (x1 - x0) / scale[0], lat0 + (y1 - y0) / scale[1])
    for lat in (rect[1], rect[3]):  # the scales are furthest off at the window's edges
        m_at, n_at = radii(lat, a, inv_f)
        east_at = n_at * math.cos(math.radians(lat))
        if max(abs(m * rc / east_at - 1.0), abs(m / m_at - 1.0)) > tolerance:
            return None
    return crs, rect, (lon0, lat0), scale


def _span(lo: float, hi: float, origin: float, step: float, count: int) -> tuple[int, int]:
    """First and last cell (index along an axis whose cell centres are origin + (i + ½)·step)
    whose centres cover [lo, hi]: the last centre at or before lo, the first at or after hi."""
    a, b = ((v - origin) / step - 0.5 for v in (lo, hi))
    a, b = min(a, b), max(a, b)
    i0 = math.floor(a + _TOL)
    i1 = math.ceil(b - _TOL)
    return max(0, min(i0, count - 1)), max(0, min(i1, count - 1))


def cell_centre_grid(ds, rect, origin, scale, label):
    """The DEM's cells covering a rectangle of its own coordinates, as terrain nodes.

    Args:
        ds: the open dataset (north-up or bottom-up, not rotated).
        rect: (umin, vmin, umax, vmax) in the dataset's coordinates.
        origin: (u0, v0), the dataset coordinates of the local origin.
        scale: (ax, ay), local metres per unit of the dataset's coordinates.

    Returns:
        (heights south row first with NaN where nodata, x0_m, y0_m, dx_m, dy_m)."""
    from rasterio.windows import Window

    t = ds.transform
    (u0, v0), (ax, ay) = origin, scale
    i0, i1 = _span(rect[0], rect[2], t.c, t.a, ds.width)
    j0, j1 = _span(rect[1], rect[3], t.f, t.e, ds.height)
    if i1 <= i0:  # at least two nodes a side
        i0, i1 = (i0, i0 + 1) if i0 + 1 < ds.width else (i0 - 1, i0)
    if j1 <= j0:
        j0, j1 = (j0, j0 + 1) if j0 + 1 < ds.height else (j0 - 1, j0)
    values, _ = read_heights(ds, Window(i0, j0, i1 - i0 + 1, j1 - j0 + 1), 1, label)
    south = j1 if t.e < 0 else j0  # rows run north to south when e < 0
    heights = values[::-1] if t.e < 0 else values
    x0 = ax * (t.c + (i0 + 0.5) * t.a - u0)
    y0 = ay * (t.f + (south + 0.5) * t.e - v0)
    return np.ascontiguousarray(heights), x0, y0, ax * abs(t.a), ay * abs(t.e)


def filled_nodata(terrain, curve=None) -> dict:
    """What was filled of a terrain's nodata, for report.json's scene section: ``nodes`` filled,
    their ``share`` of the terrain's nodes, ``max_distance_m`` from a filled node to the
    nearest real one, and ``near_path``: the filled nodes within one cell diagonal of the
    ground track of ``curve`` ((N, ≥2) points; None: not counted), the nodes the heights under
    the path are interpolated from."""
    mask = getattr(terrain, "filled_mask", None)
    n = int(terrain.filled_cells)
    out = {"nodes": n, "share": n / terrain.heights_m.size, "max_distance_m": 0.0}
    if curve is not None:
        out["near_path"] = 0
    if mask is None or not n:
        return out
    from scipy.ndimage import distance_transform_edt
    from scipy.spatial import cKDTree

    dist = distance_transform_edt(mask, sampling=(terrain.dy_m, terrain.dx_m))
    out["max_distance_m"] = float(dist.max())
    if curve is not None:
        j, i = np.nonzero(mask)
        nodes = np.column_stack([terrain.x0_m + i * terrain.dx_m, terrain.y0_m + j * terrain.dy_m])
        track = np.asarray(curve, dtype=np.float64)[:, :2]
        # the track sampled every quarter cell: a point of it is within 1/8 cell of a sample
        s = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(track, axis=0).T))])
        step = 0.25 * min(terrain.dx_m, terrain.dy_m)
        at = np.linspace(0.0, s[-1], max(2, math.ceil(s[-1] / step) + 1))
        track = np.column_stack([np.interp(at, s, track[:, 0]), np.interp(at, s, track[:, 1])])
        reach = math.hypot(terrain.dx_m, terrain.dy_m) + 0.5 * step
        d, _ = cKDTree(track).query(nodes, distance_upper_bound=reach)
        out["near_path"] = int(np.count_nonzero(np.isfinite(d)))
    return out


def filled_warning(fill: dict) -> str:
    """The warning line for a planned path over filled nodata (:func:`filled_nodata`), or ""."""
    if not fill.get("near_path"):
        return ""
    return (
        f"warning: {fill['near_path']} of the {fill['nodes']} nodata node(s) filled by "
        "interpolation lie under the planned path (within a cell of its track; the fill "
        f"reaches {fill['max_distance_m']:.0f} m from real data): the terrain there is a "
        "guess, and the clearance checks trust it"
    )
