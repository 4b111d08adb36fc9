"""Digital elevation models: read the window a scene asks for into a :class:`Terrain`.

Formats: GeoTIFF (``.tif``/``.tiff``), SRTM (``.hgt``), ESRI ASCII grid (``.asc``), NumPy
``.npz`` and the built-in ``builtin:jacksboro`` (the USGS 3-arc-second DEM that matplotlib ships
as ``jacksboro_fault_dem.npz``: the Cumberland Mountains around Jellico, Tennessee). All of them
are read through rasterio (opened by :mod:`psoba.dem_formats`), so a window is a windowed read:
only the cells under the window (and, where resampled, a two-cell margin) are loaded, and a
3601 × 3601 SRTM tile never has to fit in memory whole.

The local frame
    x east, y north, metres, origin at the south-west corner of the window (or of the whole DEM
    when the scene gives no window). The window is given in the DEM's frame: a projected DEM
    whose units are ground metres keeps its own CRS. A geographic DEM (degrees), or a projected
    one whose units are not ground metres (Web Mercator, feet, equirectangular:
    :func:`psoba.dem_frame.ground_scale`), is placed on a transverse Mercator centred on the
    DEM (scale 1 on its central meridian, under 0.01 % off within 100 km), and "the DEM's
    extent" is then the largest north-aligned rectangle inside its projected outline.
    Coordinates impossible for the DEM's CRS are a one-line DemError. Either way the extent is
    spanned by the outermost cell centres (a DEM's value belongs to its cell's centre). A file
    without a coordinate system (an .asc without .prj, an .npz with ``cell_m``) is taken as
    metres.

The nodes
    One on every cell centre under the window and just beyond it (:mod:`psoba.dem_grid`),
    holding the cell's value: the terrain reproduces the DEM. A geographic DEM's terrain is on
    an equirectangular frame at the window (its cells fall on a regular grid there). A DEM read
    in blocks (below, "Size"), or in projected units that are not ground metres, is resampled
    onto nodes spaced like its cells (or blocks), the first and last on the window's edges, so
    that the terrain is nowhere below the DEM's cells: each cell (or block) first takes the
    highest of the 3 × 3 around it, then each node the highest of those it covers
    (``Resampling.max``). Bilinear interpolation between nodes never lies below the cell under
    a point, nor below the bilinear surface of the cells; on a slope the terrain lies up to
    about two cells' (two blocks') rise above the DEM. A peak or a wall is never lowered.

Nodata
    Cells the file declares as nodata, NaN cells, and values no terrain on Earth has (below
    −450 m or above 8900 m) are never read as terrain. A window with more than half its nodes
    missing is refused; smaller holes are filled smoothly, by the harmonic surface across them
    (:mod:`psoba.dem_fill`; past 250 000 cells GDAL's smoothed fill); their number is kept in
    ``Terrain.filled_cells``, where they are in ``Terrain.filled_mask`` (report.json: :func:`psoba.dem_grid.filled_nodata`).

Heights
    In metres: the band's scale and offset applied, feet converted, other units refused
    (:func:`psoba.dem_formats.height_units`). Rows stored south first (a positive y cell size)
    are read as well as north first; a geographic DEM past 180° of longitude is refused.

Size
    A window of more than ``MAX_DEM_NODES`` nodes is read as the highest cell of each f × f
    block of cells (the least f that fits; nodata and implausible cells left out), in strips,
    and resampled as above; the terrain's ``source`` says so. Block means would lower walls
    and peaks (a 3 m wall 30 m high read as a 17 m hump), and the clearance checks, which
    trust the terrain, would pass a flight through the DEM's own ground.
"""

from __future__ import annotations

import math
import warnings
from pathlib import Path

import numpy as np

from .dem_fill import harmonic_fill
from .dem_formats import (
    BUILTIN_DEMS,
    FORMATS,
    MAX_PLAUSIBLE_M,
    MIN_PLAUSIBLE_M,
    height_units,
    implausible_words,
    lazy_rasterio,
    open_dem,
    read_heights,
)
from .dem_frame import GROUND_SCALE_TOLERANCE, Frame
from .dem_grid import cell_centre_grid, geographic_frame
from .errors import DemError
from .terrain import Terrain

MAX_NODATA_FRACTION = 0.5
# At most this many terrain nodes (2048 × 2048): a run holds 150 to 190 bytes a node (the heights,
# their differences and interpolation coefficients, the summary's slope grid): 0.84 GB at its
# peak for a 6000 × 6000 DEM read at 2001 × 2001 (3000 × 3000 read whole: 1.39 GB). A larger
# DEM (or window) is read as the highest cell of f × f blocks, and its source says so.
MAX_DEM_NODES = 2048 * 2048
__all__ = [
    "BUILTIN_DEMS",
    "FORMATS",
    "MAX_DEM_NODES",
    "MAX_PLAUSIBLE_M",
    "MIN_PLAUSIBLE_M",
    "dem_extent_m",
    "load_dem",
    "local_to_lonlat",
    "lonlat_to_local",
    "open_dem",
]
_METRIC_STAND_IN = "+proj=eqc +lat_ts=0 +lon_0=0 +x_0=0 +y_0=0 +ellps=WGS84 +units=m +no_defs"


def dem_extent_m(spec: str, base_dir: Path | None = None) -> tuple[float, float]:
    """(width, depth) of a DEM's extent in its local metric frame, metres."""
    with open_dem(spec, base_dir) as (ds, label, assumed):
        return Frame(ds, label, assumed).size


# ------------------------------------------------------------------ loading
def load_dem(
    spec: str,
    base_dir: Path | None = None,
    window_m: tuple[float, float, float, float] | None = None,
) -> Terrain:
    """Read a DEM (or the window of it a scene asks for) into a :class:`Terrain`.

    Args:
        spec: ``builtin:jacksboro`` or a path to a .tif/.tiff/.hgt/.asc/.npz file.
        base_dir: directory a relative path is resolved against (the scene file's).
        window_m: (xmin, ymin, xmax, ymax) in metres from the DEM's south-west corner; None for
            the whole DEM.

    Returns:
        Terrain with its origin at the window's south-west corner.

    Raises:
        DemError: the file is missing or unreadable, the window is outside the DEM, or the
            window is mostly nodata.
    """
    lazy_rasterio()
    from rasterio.fill import fillnodata

    with open_dem(spec, base_dir) as (ds, label, assumed):
        frame = Frame(ds, label, assumed)
        width, depth = frame.size
        if window_m is None:
            wx0, wy0, wx1, wy1 = 0.0, 0.0, width, depth
        else:
            wx0, wy0, wx1, wy1 = (float(v) for v in window_m)
            if not all(math.isfinite(v) for v in (wx0, wy0, wx1, wy1)):
                raise DemError(
                    f"{label}: window {list(window_m)} has a value that is not a finite number"
                )
            if not (wx0 < wx1 and wy0 < wy1):
                raise DemError(
                    f"{label}: window {list(window_m)} is empty; give [xmin, ymin, xmax, ymax] "
                    "with xmin < xmax and ymin < ymax"
                )
            tol = 1e-6 * max(width, depth)
            if wx0 < -tol or wy0 < -tol or wx1 > width + tol or wy1 > depth + tol:
                raise DemError(
                    f"{label}: window {list(window_m)} lies outside the DEM, whose extent is "
                    f"[0, 0, {width:.0f}, {depth:.0f}] m from its south-west corner; "
                    "give a window inside it"
                )
            wx0, wy0 = max(wx0, 0.0), max(wy0, 0.0)
            wx1, wy1 = min(wx1, width), min(wy1, depth)
        ox, oy = frame.rect[0], frame.rect[1]
        # Destination nodes: first and last on the window's edges, spaced like the DEM's cells
        # (or like blocks of f × f of them, when the cells are more than MAX_DEM_NODES).
        factor = 1
        while True:
            nx = max(2, round((wx1 - wx0) / (factor * frame.cell[0])) + 1)
            ny = max(2, round((wy1 - wy0) / (factor * frame.cell[1])) + 1)
            if nx * ny <= MAX_DEM_NODES:
                break
            factor = max(factor + 1, math.ceil(factor * math.sqrt(nx * ny / MAX_DEM_NODES)))
        X0, Y0, X1, Y1 = ox + wx0, oy + wy0, ox + wx1, oy + wy1
        crs = frame.crs
        offset, x0_m, y0_m = (X0, Y0), 0.0, 0.0
        geo = None
        if factor == 1 and frame.geographic:  # no window: the whole rectangle, as [0, 0, w, d]
            geo = geographic_frame(frame, ds, (X0, Y0, X1, Y1), GROUND_SCALE_TOLERANCE)
        resampled = factor > 1 or (frame.reprojected and geo is None)
        if not resampled:  # the DEM's own cells, one node on each cell centre (psoba.dem_grid)
            if geo is not None:
                crs, rect, origin, scale = geo
                offset = (0.0, 0.0)
            else:
                rect, origin, scale = (X0, Y0, X1, Y1), (X0, Y0), (1.0, 1.0)
            heights, x0_m, y0_m, dx, dy = cell_centre_grid(ds, rect, origin, scale, label)
        else:
            heights, ground, dx, dy = _resampled(
                ds, frame, label, factor, (X0, Y0, X1, Y1), (nx, ny)
            )
        missing = ~np.isfinite(heights)
        n_missing = int(missing.sum())
        if n_missing > MAX_NODATA_FRACTION * heights.size:
            raise DemError(
                f"{label}: {100 * n_missing / heights.size:.0f} % of the window holds no height "
                f"(nodata{implausible_words(ds, label)}); choose a window over valid terrain, "
                "fill the DEM's voids, or give its heights in metres (the band's scale and unit)"
            )
        if n_missing:  # smoothly: the harmonic surface across each hole (psoba.dem_fill)
            smooth = harmonic_fill(np.where(missing, 0.0, heights), missing)
            if smooth is None:  # too many cells to solve for: GDAL's fill, smoothed
                filled = fillnodata(
                    np.where(missing, 0.0, heights).astype(np.float32),
                    mask=(~missing).astype(np.uint8),
                    max_search_distance=max(heights.shape),
                    smoothing_iterations=10,
                ).astype(np.float64)
                smooth = np.where(missing, filled, heights)
            heights = smooth
        crs_text = crs.to_wkt() if crs is not None else ""
        notes = [n for n in (frame.note, height_units(ds, label)[2]) if n]
        if frame.geographic and factor == 1 and resampled:
            notes.append(
                "resampled on a transverse Mercator: on an equirectangular frame its cells "
                f"would be more than {100 * GROUND_SCALE_TOLERANCE:g} % off scale"
            )
        if factor > 1:
            notes.append(
                f"decimated to stay within {MAX_DEM_NODES:,} nodes: nodes {factor} cells apart, "
                "each the highest cell within about a node of it, so that the terrain is nowhere "
                "below the DEM's cells (on a slope, up to about two nodes' rise above them)"
            )
        elif resampled:
            notes.append(
                "each node the highest cell within about a cell of it, so that the terrain is "
                "nowhere below the DEM's cells (on a slope, up to about two cells' rise above them)"
            )
        below = None  # the DEM's own surface, for where a vehicle stands (its exports' home)
        if resampled:
            g = np.minimum(np.where(np.isfinite(ground), ground, heights), heights)
            below = Terrain(g, dx, dy, x0_m, y0_m, label, crs_text, offset)
        return Terrain(
            heights,
            dx_m=dx,
            dy_m=dy,
            x0_m=x0_m,
            y0_m=y0_m,
            source=f"{label} ({'; '.join(notes)})" if notes else label,
            crs=crs_text,
            offset_m=offset,
            filled_cells=n_missing,
            filled_mask=_frozen(missing) if n_missing else None,
            ground=below,
        )


def _resampled(ds, frame, label, factor, rect, shape):
    """The heights of a window of a DEM resampled onto nodes spaced like its cells (or its f × f
    blocks) so that the terrain is nowhere below its cells (the module's "The nodes"), the first
    and last on the window's edges: for a DEM read in blocks, or one whose projected CRS is not
    in ground metres; and, from the same read, the DEM's own surface on those nodes (block means,
    bilinear), where a vehicle stands (``Terrain.ground``). Returns (heights, ground, both south
    row first, NaN where missing; dx, dy)."""
    from rasterio.enums import Resampling
    from rasterio.transform import from_origin
    from rasterio.warp import reproject

    (X0, Y0, X1, Y1), (nx, ny) = rect, shape
    dx, dy = (X1 - X0) / (nx - 1), (Y1 - Y0) / (ny - 1)
    win = frame.source_window(ds, X0, Y0, X1, Y1)
    if win.width < 1 or win.height < 1:
        raise DemError(f"{label}: the window covers no cell of the DEM; give a window inside it")
    (high, mean), src_t = read_heights(ds, win, factor, label, means=True)
    # each cell (or block) the highest of the 3 × 3 around it, then each node the highest of
    # those it covers: the terrain between nodes is nowhere below the DEM (the module's "Size")
    high = _dilated(high)
    if src_t.e > 0:  # rows stored south to north: north first, as reproject reads them
        high, mean = high[::-1], mean[::-1]
        src_t = src_t * src_t.translation(0, high.shape[0]) * src_t.scale(1, -1)
    # A file without a coordinate system is taken as metres: resample it in a stand-in
    # metric CRS (source and destination alike, so the transform is the identity).
    work_crs = frame.crs if frame.crs is not None else _METRIC_STAND_IN
    dst_t = from_origin(X0 - 0.5 * dx, Y1 + 0.5 * dy, dx, dy)
    out = []
    for values, how in ((high, Resampling.max), (mean, Resampling.bilinear)):
        dst = np.full((ny, nx), np.nan, dtype=np.float64)
        if not np.all(np.isnan(values)):
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                reproject(
                    values,
                    dst,
                    src_transform=src_t,
                    src_crs=ds.crs if frame.crs is not None else work_crs,
                    src_nodata=np.nan,
                    dst_transform=dst_t,
                    dst_crs=work_crs,
                    dst_nodata=np.nan,
                    resampling=how,
                )
        out.append(
            dst[::-1].copy()
        )  # rasterio rows run north to south; the terrain's south to north
    return out[0], out[1], dx, dy


def _dilated(values: np.ndarray) -> np.ndarray:
    """Each finite cell of a grid the highest finite cell of the 3 × 3 around it (a NaN cell, a
    nodata one, stays NaN: it is filled, and counted, later)."""
    from scipy.ndimage import maximum_filter

    missing = np.isnan(values)
    high = maximum_filter(np.where(missing, -np.inf, values), size=3, mode="nearest")
    return np.where(missing, np.nan, high)


def _require_crs(terrain: Terrain) -> None:
    if not terrain.crs:
        raise DemError(
            "this terrain has no coordinate system (synthetic); it has no longitude or latitude"
        )


def local_to_lonlat(terrain: Terrain, xy: np.ndarray) -> np.ndarray:
    """Longitude and latitude (degrees, WGS84) of local points (N, 2) of a DEM terrain: (N, 2)."""
    from rasterio.warp import transform as warp_transform

    _require_crs(terrain)
    p = np.atleast_2d(np.asarray(xy, dtype=np.float64))
    lon, lat = warp_transform(
        terrain.crs,
        "EPSG:4326",
        list(p[:, 0] + terrain.offset_m[0]),
        list(p[:, 1] + terrain.offset_m[1]),
    )
    return np.column_stack([lon, lat])


def lonlat_to_local(terrain: Terrain, lonlat: np.ndarray) -> np.ndarray:
    """Local (x, y) metres of points given as (N, 2) longitude, latitude (WGS84 degrees)."""
    from rasterio.warp import transform as warp_transform

    _require_crs(terrain)
    p = np.atleast_2d(np.asarray(lonlat, dtype=np.float64))
    x, y = warp_transform("EPSG:4326", terrain.crs, list(p[:, 0]), list(p[:, 1]))
    return np.column_stack(
        [np.asarray(x) - terrain.offset_m[0], np.asarray(y) - terrain.offset_m[1]]
    )


def _frozen(a: np.ndarray) -> np.ndarray:
    a.setflags(write=False)
    return a
