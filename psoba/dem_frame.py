"""A DEM's metric frame (see :mod:`psoba.dem`): the CRS its terrain is placed in, and the
rectangle of the DEM in it.

A projected DEM in ground metres keeps its own CRS; a geographic DEM, or a projected one whose
units are not ground metres, is placed on a transverse Mercator centred on it, and its extent is
the largest north-aligned rectangle inside its outline there (:func:`inscribed_rectangle`). A
DEM in a local (engineering) CRS, which has no transformation to WGS84, has no georeference: it
is taken as metres, like a DEM without a CRS.
"""

from __future__ import annotations

import contextlib
import math
import re
import warnings

import numpy as np

from .dem_formats import (
    bounds,
    crs_name,
    impossible,
    lazy_rasterio,
    transform_points,
)
from .dem_grid import _A as _WGS84_A
from .dem_grid import _F as _WGS84_F
from .dem_grid import geodetic_datum
from .errors import DemError
from .scene_ranges import scene_range

# A projected CRS is taken as ground metres when one of its units is within 0.5 % of a metre
# along both axes, at right angles to 0.3°, at the DEM's centre and corners (UTM: 0.1 % at
# worst; Web Mercator at 36° N: 23.6 %); otherwise the DEM is reprojected like a geographic one.
GROUND_SCALE_TOLERANCE = 0.005
GROUND_SKEW_DEG = 0.3


def ground_scale(ds, label: str) -> tuple[float, float, float]:
    """How far a projected DEM's units are from ground metres, at its centre and corners.

    Returns (smallest, largest) ground metres per unit along its axes, and the largest departure
    of its axes from a right angle on the ground (degrees). Raises DemError if its coordinates
    are impossible for its CRS (they do not map to longitude and latitude and back)."""
    left, bottom, right, top = bounds(ds)
    rx, ry = abs(ds.res[0]), abs(ds.res[1])
    # the centre and the corner cells' centres, and one cell east and north of each
    w, e, s, n = left + 0.5 * rx, right - 0.5 * rx, bottom + 0.5 * ry, top - 0.5 * ry
    px = np.array([0.5 * (left + right), w, e, w, e])
    py = np.array([0.5 * (bottom + top), s, s, n, n])
    xs = np.concatenate([px, px + rx, px])
    ys = np.concatenate([py, py, py + ry])
    lon, lat = transform_points(label, ds.crs, "EPSG:4326", xs, ys)
    if np.any(np.abs(lat) > 90.0):
        raise impossible(label, ds, "latitudes beyond the poles")
    back_x, back_y = transform_points(label, "EPSG:4326", ds.crs, lon, lat)
    if np.max(np.hypot(back_x - xs, back_y - ys)) > 0.01 * max(rx, ry):
        raise impossible(label, ds, "they do not map to longitude and latitude and back")
    m = len(px)
    phi = np.radians(lat[:m])
    e2 = _WGS84_F * (2 - _WGS84_F)
    root = np.sqrt(1 - e2 * np.sin(phi) ** 2)
    meridian, normal = _WGS84_A * (1 - e2) / root**3, _WGS84_A / root  # radii of curvature

    def ground(k):  # east and north ground metres of the step k (1: along x, 2: along y)
        dlon = (lon[k * m : (k + 1) * m] - lon[:m] + 180.0) % 360.0 - 180.0
        dlat = lat[k * m : (k + 1) * m] - lat[:m]
        return np.radians(dlon) * normal * np.cos(phi), np.radians(dlat) * meridian

    ex, nx_ = ground(1)
    ey, ny_ = ground(2)
    kx, ky = np.hypot(ex, nx_) / rx, np.hypot(ey, ny_) / ry
    angle = np.degrees(np.arctan2(ex * ny_ - nx_ * ey, ex * ey + nx_ * ny_))
    scales = np.concatenate([kx, ky])
    if not (0.01 < scales.min() and scales.max() < 1e4):  # e.g. Web Mercator at the poles
        raise impossible(
            label, ds, f"a unit of it would be {scales.min():.3g} m on the ground there"
        )
    return float(scales.min()), float(scales.max()), float(np.max(np.abs(angle - 90.0)))


def inscribed_rectangle(px, py) -> tuple[float, float, float, float] | None:
    """The largest axis-aligned rectangle (x0, y0, x1, y1) inside the polygon of vertices
    (px, py) (closed implicitly; one interval across at every height, as the outline of a
    DEM's grid turned or skewed by a projection is), or None if it has none.

    Its bottom and top are searched among 512 heights and the vertices' (the polygon's width
    across is linear between those, so its narrowest across a band is at one of them)."""
    px, py = np.asarray(px, dtype=np.float64), np.asarray(py, dtype=np.float64)
    qx, qy = np.roll(px, -1), np.roll(py, -1)
    levels = np.union1d(np.linspace(py.min(), py.max(), 512), py)
    lo_y, hi_y = np.minimum(py, qy), np.maximum(py, qy)
    span = np.where(hi_y > lo_y, qy - py, 1.0)
    t = (levels[:, None] - py[None, :]) / span[None, :]
    x = px[None, :] + t * (qx - px)[None, :]
    on = (levels[:, None] >= lo_y[None, :]) & (levels[:, None] <= hi_y[None, :])
    left = np.where(on, x, np.inf).min(axis=1)
    right = np.where(on, x, -np.inf).max(axis=1)
    best, rect = 0.0, None
    for i in range(len(levels) - 1):
        lmax = np.maximum.accumulate(left[i:])
        rmin = np.minimum.accumulate(right[i:])
        area = (levels[i:] - levels[i]) * (rmin - lmax)
        j = int(np.argmax(area))
        if area[j] > best:
            best, rect = float(area[j]), (lmax[j], levels[i], rmin[j], levels[i + j])
    return None if rect is None else tuple(float(v) for v in rect)


# ------------------------------------------------------------------ frames
class Frame:
    """The DEM's metric frame: a CRS, the transforms to it, and the DEM's rectangle in it."""

    def __init__(self, ds, label: str, assumed_metres: bool) -> None:
        rasterio = lazy_rasterio()

        self.src_crs = ds.crs
        self.label = label
        self.note = ""  # how the DEM's coordinates were taken, when it is not plain
        left, bottom, right, top = bounds(ds)
        centres = None  # the extent inside the outermost cell centres, when reckoned so
        self.geographic = bool(ds.crs is not None and ds.crs.is_geographic)
        self.reprojected = self.geographic
        if self.geographic:
            geodetic_datum(ds.crs, label)  # degrees, or a one-line DemError
            tol_x, tol_y = abs(ds.res[0]), abs(ds.res[1])
            if bottom < -90.0 - tol_y or top > 90.0 + tol_y:
                raise impossible(label, ds, "latitudes beyond ±90°")
            if left < -180.0 - tol_x or right > 360.0 + tol_x:
                raise impossible(label, ds, "longitudes beyond −180° to 360°")
            if right > 180.0 + tol_x:  # PROJ gives longitudes in −180…180
                where, fix = (
                    ("lie beyond 180°", "shift them into −180…180° (gdal_translate -a_ullr)")
                    if left >= 180.0 - tol_x
                    else ("cross the antimeridian", "cut it at 180° (gdalwarp -te)")
                )
                raise DemError(
                    f"{label}: its longitudes {left:.6g}° to {right:.6g}° {where}, which is not "
                    f"supported (longitudes are read in −180…180°); {fix}"
                )
            lon_c, lat_0 = 0.5 * (left + right), bottom
        elif ds.crs is not None and ds.crs.is_projected:
            lo, hi, skew = ground_scale(ds, label)
            if max(1.0 - lo, hi - 1.0) > GROUND_SCALE_TOLERANCE or skew > GROUND_SKEW_DEG:
                self.reprojected = True
                k = f"{lo:.3g} m" if hi - lo < 5e-4 else f"{lo:.3g} to {hi:.3g} m"
                self.note = (
                    f"{crs_name(ds.crs)} reprojected to ground metres; a unit of it is {k} here"
                )
                lon, lat = transform_points(
                    label,
                    ds.crs,
                    "EPSG:4326",
                    [0.5 * (left + right), left, right, left, right],
                    [0.5 * (bottom + top), bottom, bottom, top, top],
                )
                lon_c, lat_0 = float(lon[0]), float(np.min(lat))
        if self.reprojected:
            self.crs = rasterio.crs.CRS.from_proj4(
                f"+proj=tmerc +lat_0={lat_0:.10f} +lon_0={lon_c:.10f} +k=1 +x_0=0 +y_0=0 "
                "+datum=WGS84 +units=m +no_defs"
            )
            n = 64
            t = np.linspace(0.0, 1.0, n)
            edges = {
                "west": (np.full(n, left), bottom + t * (top - bottom)),
                "east": (np.full(n, right), bottom + t * (top - bottom)),
                "south": (left + t * (right - left), np.full(n, bottom)),
                "north": (left + t * (right - left), np.full(n, top)),
            }
            proj = {
                k: transform_points(label, ds.crs, self.crs, v[0], v[1]) for k, v in edges.items()
            }
            x0 = max(proj["west"][0])
            x1 = min(proj["east"][0])
            y0 = max(proj["south"][1])
            y1 = min(proj["north"][1])
            if not self.geographic:  # its grid may be turned on the transverse Mercator
                hx, hy = 0.5 * abs(ds.res[0]), 0.5 * abs(ds.res[1])
                ring = [  # the outermost cell centres' outline, anticlockwise from south-west
                    (left + hx + t * (right - left - 2 * hx), np.full(n, bottom + hy)),
                    (np.full(n, right - hx), bottom + hy + t * (top - bottom - 2 * hy)),
                    (right - hx - t * (right - left - 2 * hx), np.full(n, top - hy)),
                    (np.full(n, left + hx), top - hy - t * (top - bottom - 2 * hy)),
                ]
                ox, oy = transform_points(
                    label,
                    ds.crs,
                    self.crs,
                    np.concatenate([r[0] for r in ring]),
                    np.concatenate([r[1] for r in ring]),
                )
                centres = inscribed_rectangle(ox, oy)
            # Native cell size in metres at the DEM's centre.
            sx, sy = 0.5 * (left + right), 0.5 * (bottom + top)
            cx, cy = transform_points(
                label,
                ds.crs,
                self.crs,
                [sx, sx + ds.res[0], sx],
                [sy, sy, sy + ds.res[1]],
            )
            self.cell = (
                float(np.hypot(cx[1] - cx[0], cy[1] - cy[0])),
                float(np.hypot(cx[2] - cx[0], cy[2] - cy[0])),
            )
            if self.geographic:  # as it always was: the axes' own lengths
                self.cell = (abs(cx[1] - cx[0]), abs(cy[2] - cy[0]))
        else:
            self.crs = ds.crs
            unit = 1.0
            if ds.crs is not None and not ds.crs.is_projected and not _on_earth(ds):
                # an engineering CRS (LOCAL_CS: photogrammetry's "local coordinates"): no
                # transformation to WGS84, so no georeference; metres, as without a CRS
                unit = _local_unit(ds.crs)
                self.crs, assumed_metres = None, True
                self.note = (
                    f"its coordinate system {_crs_title(ds.crs)} is local, with no "
                    "transformation to WGS84: read as metres, without latitude or longitude"
                )
            elif ds.crs is not None:
                with contextlib.suppress(Exception):
                    unit = float(ds.crs.linear_units_factor[1])
            if unit != 1.0:
                local = self.crs is None  # a local grid: no transformation to a metric CRS
                raise DemError(
                    f"{label}: horizontal units are not metres ({unit:g} m a unit); "
                    + ("scale its grid to metres (its cell size and corner times "
                       f"{unit:g})" if local else "reproject the DEM to a metric CRS "
                       "(gdalwarp -t_srs EPSG:326xx)")
                )  # fmt: skip
            x0, y0, x1, y1 = left, bottom, right, top
            self.cell = (abs(ds.res[0]), abs(ds.res[1]))
        # The extent is spanned by the outermost cell centres, half a cell inside the outer
        # edges (a DEM's value belongs to its cell's centre); heights between are interpolated.
        half_x, half_y = 0.5 * self.cell[0], 0.5 * self.cell[1]
        x0, x1, y0, y1 = x0 + half_x, x1 - half_x, y0 + half_y, y1 - half_y
        if centres is not None:  # inside the cell centres' outline, turned or skewed
            x0, y0, x1, y1 = centres
        if not (x0 < x1 and y0 < y1):
            raise impossible(label, ds, "it has no extent on the ground")
        self.rect = (x0, y0, x1, y1)  # DEM extent in self.crs
        self.assumed_metres = assumed_metres
        if assumed_metres and not self.note:
            self.note = "no coordinate system: its units taken as metres"
            low = scene_range("terrain.extent").low
            if min(x1 - x0, y1 - y0) < low:  # degrees, most likely (an .asc without its .prj)
                raise DemError(
                    f"{label}: has no coordinate system, so its units were taken as metres, "
                    f"which makes it {x1 - x0:.6g} m × {y1 - y0:.6g} m, under {low:g} m a side; "
                    "if its units are degrees or feet, give it its coordinate system (a .prj "
                    "beside an .asc, or gdal_edit.py -a_srs EPSG:4326)"
                )

    @property
    def georeferenced(self) -> bool:
        return self.crs is not None

    @property
    def size(self) -> tuple[float, float]:
        x0, y0, x1, y1 = self.rect
        return x1 - x0, y1 - y0

    def source_window(self, ds, xmin, ymin, xmax, ymax):
        """The pixel window of the source covering a rectangle of self.crs, with a margin."""
        from rasterio.windows import Window

        if self.reprojected:
            # the rectangle's outline: its south and north edges, then its west and east edges
            t = np.linspace(0.0, 1.0, 32)
            along_x, along_y = xmin + t * (xmax - xmin), ymin + t * (ymax - ymin)
            xs = np.concatenate([along_x, along_x, np.full(32, xmin), np.full(32, xmax)])
            ys = np.concatenate([np.full(32, ymin), np.full(32, ymax), along_y, along_y])
            lon, lat = transform_points(self.label, self.crs, ds.crs, xs, ys)
            bl, bb, br, bt = min(lon), min(lat), max(lon), max(lat)
        else:
            bl, bb, br, bt = xmin, ymin, xmax, ymax
        inv = ~ds.transform
        c0, r0 = inv @ (bl, bt)
        c1, r1 = inv @ (br, bb)
        margin = 2
        col0 = max(0, math.floor(min(c0, c1)) - margin)
        row0 = max(0, math.floor(min(r0, r1)) - margin)
        col1 = min(ds.width, math.ceil(max(c0, c1)) + margin)
        row1 = min(ds.height, math.ceil(max(r0, r1)) + margin)
        return Window(col0, row0, col1 - col0, row1 - row0)


def _on_earth(ds) -> bool:
    """Whether a DEM's CRS (neither geographic nor projected) transforms to WGS84 at its centre."""
    from rasterio.warp import transform as warp_transform

    left, bottom, right, top = bounds(ds)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            lon, lat = warp_transform(
                ds.crs, "EPSG:4326", [0.5 * (left + right)], [0.5 * (bottom + top)]
            )
    except Exception:  # PROJ: "Cannot find coordinate operations"
        return False
    return bool(np.isfinite(lon[0]) and np.isfinite(lat[0]))


def _local_unit(crs) -> float:
    """Metres per unit of a local (engineering) CRS, from its WKT's first UNIT (1 if none)."""
    found = re.search(r'UNIT\["[^"]*",\s*([0-9.eE+-]+)', crs.to_wkt())
    return float(found.group(1)) if found else 1.0


def _crs_title(crs) -> str:
    """A CRS's name as its WKT gives it (``"Arbitrary (m)"``), or its short text."""
    found = re.match(r'\s*\w+\["([^"]*)"', crs.to_wkt())
    return f'"{found.group(1)}"' if found else crs_name(crs)
