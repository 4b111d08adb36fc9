"""Opening a DEM file of any supported format as a rasterio dataset (see :mod:`psoba.dem`),
reading its cells (whole or as block means), and what its coordinate system really measures.

Formats: GeoTIFF (``.tif``/``.tiff``), SRTM (``.hgt``), ESRI ASCII grid (``.asc``), NumPy
``.npz`` and the built-in ``builtin:jacksboro`` (matplotlib's sample DEM). Every source is opened
through rasterio (an ``.npz`` as an in-memory GeoTIFF), so :func:`psoba.dem.load_dem` reads them
all alike.

The ``.npz`` format
    ``elevation`` (rows north first) and either ``cell_m`` (a projected grid, metres; optional
    ``crs`` with ``x0``, ``y0``: where the grid's south-west corner lies in it), or the geographic bounds ``xmin, xmax`` (longitudes) and ``ymin, ymax`` (latitudes)
    as matplotlib's sample file has them (whose ``ymin``/``ymax`` labels are swapped: the bounds
    are taken as the smaller and larger value, and row 0 is the northern edge).
"""

from __future__ import annotations

import contextlib
import math
import re
import warnings
import zipfile
from collections.abc import Iterator
from pathlib import Path

import numpy as np

from .errors import DemError

BUILTIN_DEMS = ("jacksboro",)


def sample_dem_path() -> Path:
    """matplotlib's sample DEM (``mpl-data/sample_data``), found without importing matplotlib."""
    from importlib.util import find_spec

    root = Path(find_spec("matplotlib").origin).parent
    return root / "mpl-data" / "sample_data" / "jacksboro_fault_dem.npz"


MIN_PLAUSIBLE_M = -450.0  # the Dead Sea shore
MAX_PLAUSIBLE_M = 8900.0  # above Everest
FORMATS = ".tif, .tiff, .hgt, .asc or .npz"


def lazy_rasterio():
    """The rasterio module, imported on first use."""
    import rasterio  # deferred: rasterio (GDAL) takes a while to import

    return rasterio


# ------------------------------------------------------------------ opening
def _memfile_from_array(elev: np.ndarray, transform, crs, nodata=None):
    """An in-memory GeoTIFF dataset (north-up) of a 2-D array, so every source reads alike."""
    rasterio = lazy_rasterio()
    mem = rasterio.io.MemoryFile()
    with mem.open(
        driver="GTiff",
        height=elev.shape[0],
        width=elev.shape[1],
        count=1,
        dtype=elev.dtype,
        crs=crs,
        transform=transform,
        nodata=nodata,
    ) as ds:
        ds.write(elev, 1)
    return mem


def _npz_cell(value, label: str) -> float:
    """An .npz DEM's ``cell_m``: one positive finite number (a 0-d array, not a boolean)."""
    v = np.asarray(value)
    if not (v.ndim == 0 and v.dtype.kind in "iuf" and math.isfinite(float(v)) and float(v) > 0):
        shown = repr(v.item()) if v.ndim == 0 else f"an array of shape {v.shape}"
        raise DemError(
            f"{label}: 'cell_m' = {shown} must be one positive number of metres "
            "(the cells' size, the same along x and y)"
        )
    return float(v)


def _npz_number(value, key: str, label: str) -> float:
    """An .npz DEM's ``x0`` or ``y0``: one finite number (a 0-d array, not a boolean)."""
    v = np.asarray(value)
    if not (v.ndim == 0 and v.dtype.kind in "iuf" and math.isfinite(float(v))):
        shown = repr(v.item()) if v.ndim == 0 else f"an array of shape {v.shape}"
        raise DemError(f"{label}: '{key}' = {shown} must be one finite number (in the CRS's units)")
    return float(v)


def _npz_crs(value, label: str):
    """An .npz DEM's ``crs`` (text PROJ reads: ``EPSG:32616``, WKT, a PROJ string) as a CRS."""
    rasterio = lazy_rasterio()
    v = np.asarray(value)
    text = None
    if v.ndim == 0 and v.dtype.kind in "US":
        text = v.item().decode("utf-8", "replace") if v.dtype.kind == "S" else str(v.item())
    try:
        if text is None:
            raise rasterio.errors.CRSError("not a text")
        with rasterio.Env():  # GDAL's error goes to rasterio's log, not stderr: it is told below
            return rasterio.crs.CRS.from_user_input(text)
    except rasterio.errors.CRSError as exc:
        shown = text if text is not None else f"an array of {v.dtype} and shape {v.shape}"
        raise DemError(
            f"{label}: 'crs' = {shown!r} is not a coordinate system ({first_line(exc)}); "
            "give an EPSG code like 'EPSG:32616', WKT or a PROJ string, or leave 'crs' out "
            "for a grid in metres"
        ) from None


def _open_npz(data, label: str):
    rasterio = lazy_rasterio()
    from rasterio.transform import from_origin

    keys = set(data.keys())
    if "elevation" not in keys:
        raise DemError(
            f"{label}: an .npz DEM needs an 'elevation' array (it has {sorted(keys)}); "
            "save the heights under the key 'elevation'"
        )
    elev = np.asarray(data["elevation"])
    if elev.ndim != 2 or elev.shape[0] < 2 or elev.shape[1] < 2:
        raise DemError(
            f"{label}: 'elevation' must be a 2-D grid of at least 2 × 2, got shape {elev.shape}"
        )
    if not np.issubdtype(elev.dtype, np.number):
        raise DemError(f"{label}: 'elevation' must hold numbers, not {elev.dtype}")
    elev = elev.astype(np.float32)
    ny, nx = elev.shape
    if "cell_m" in keys:
        cell = _npz_cell(data["cell_m"], label)
        crs = _npz_crs(data["crs"], label) if "crs" in keys else None
        x0, y0 = 0.0, 0.0
        if crs is not None:  # where the grid lies in it: never at its false origin
            if not {"x0", "y0"} <= keys:
                raise DemError(
                    f"{label}: 'crs' is given without the grid's place in it; give 'x0' and "
                    "'y0', the coordinates of its south-west corner (the outer edge of its "
                    "south-west cell), or leave 'crs' out for a grid in metres"
                )
            x0, y0 = (_npz_number(data[k], k, label) for k in ("x0", "y0"))
            if crs.is_projected:  # cell_m is metres: in the CRS's own units (US feet: / 0.3048)
                cell = cell / float(crs.linear_units_factor[1])
        transform = from_origin(x0, y0 + ny * cell, cell, cell)
        return _memfile_from_array(elev, transform, crs, nodata=None), False  # metres, as told
    if {"xmin", "xmax", "ymin", "ymax"} <= keys:
        xs = sorted(float(np.asarray(data[k])) for k in ("xmin", "xmax"))
        ys = sorted(float(np.asarray(data[k])) for k in ("ymin", "ymax"))
        if not (-180 <= xs[0] < xs[1] <= 180 and -90 <= ys[0] < ys[1] <= 90):
            raise DemError(
                f"{label}: bounds x {xs}, y {ys} are not longitudes and latitudes in degrees; "
                "give xmin/xmax in −180…180 and ymin/ymax in −90…90, or 'cell_m' for a metric grid"
            )
        # The bounds are the outer edges of the grid (matplotlib's sample: 403 × 1/1200° =
        # its longitude span).
        transform = from_origin(xs[0], ys[1], (xs[1] - xs[0]) / nx, (ys[1] - ys[0]) / ny)
        return _memfile_from_array(elev, transform, rasterio.crs.CRS.from_epsg(4326)), False
    raise DemError(
        f"{label}: an .npz DEM needs either 'cell_m' (metres) or the bounds 'xmin', 'xmax', "
        "'ymin', 'ymax' (degrees) beside 'elevation'"
    )


@contextlib.contextmanager
def open_dem(spec: str, base_dir: Path | None = None) -> Iterator[tuple[object, str, bool]]:
    """Open a DEM as a rasterio dataset.

    Yields (dataset, label, assumed_metres): ``assumed_metres`` is true where the file has no
    coordinate system and its units are taken as metres (an .npz's ``cell_m`` says metres). A
    raster without a geotransform (a plain image TIFF) is a one-line DemError: GDAL would give
    it 1-unit cells and read it upside down.
    """
    rasterio = lazy_rasterio()
    if spec.startswith("builtin:"):
        name = spec.split(":", 1)[1]
        if name not in BUILTIN_DEMS:
            raise DemError(
                f"unknown built-in DEM {spec!r}; the built-in DEMs are "
                + ", ".join(f"builtin:{n}" for n in BUILTIN_DEMS)
            )
        try:
            data = np.load(sample_dem_path())
        except (OSError, ValueError, AttributeError) as exc:
            raise DemError(
                f"{spec}: matplotlib's sample DEM could not be read ({exc}); reinstall matplotlib"
            ) from None
        mem, assumed = _open_npz(data, spec)
        with mem, mem.open() as ds:
            yield ds, spec, assumed
        return

    path = Path(spec)
    if base_dir is not None and not path.is_absolute():
        path = base_dir / path
    label = str(path)
    if not path.exists():
        raise DemError(f"DEM file not found: {label}; give the path of a {FORMATS} file")
    if not path.is_file():
        raise DemError(f"DEM path is not a file: {label}; give the path of a {FORMATS} file")
    suffix = path.suffix.lower()
    if suffix == ".npz":
        try:
            data = np.load(path, allow_pickle=False)
        except (OSError, ValueError, zipfile.BadZipFile, EOFError) as exc:
            raise DemError(
                f"{label}: not a readable .npz file ({exc}); give a NumPy .npz DEM"
            ) from None
        with data:
            mem, assumed = _open_npz(data, label)
        with mem, mem.open() as ds:
            yield ds, label, assumed
        return
    if suffix not in (".tif", ".tiff", ".hgt", ".asc"):
        raise DemError(
            f"{label}: unknown DEM format {suffix or '(no suffix)'!r}; give a {FORMATS} file"
        )
    try:
        with warnings.catch_warnings(record=True) as said:
            warnings.simplefilter("always")
            ds = rasterio.open(path)
    except rasterio.errors.RasterioError as exc:
        hint = " (an SRTM tile must keep its name, like N36W085.hgt)" if suffix == ".hgt" else ""
        raise DemError(f"{label}: not a readable DEM{hint}: {first_line(exc)}") from None
    with ds:
        if any(issubclass(w.category, rasterio.errors.NotGeoreferencedWarning) for w in said):
            _not_georeferenced(ds, label)
        if ds.count < 1 or ds.width < 2 or ds.height < 2:
            raise DemError(f"{label}: no elevation band of at least 2 × 2 cells in this file")
        if ds.transform.b != 0 or ds.transform.d != 0:
            raise DemError(
                f"{label}: rotated rasters are not supported; warp it north-up (gdalwarp)"
            )
        if ds.transform.a < 0:
            raise DemError(
                f"{label}: its columns run from east to west (negative x cell size); warp it "
                "north-up (gdalwarp)"
            )
        yield ds, label, ds.crs is None


def _not_georeferenced(ds, label: str):
    """The one-line DemError for a raster without a geotransform (a plain image TIFF, or one
    placed by ground control points only): its cells' size and which way is north are unknown."""
    how = (
        "it is placed by ground control points only, which are not read"
        if ds.gcps[0]
        else "no geotransform: neither its corner coordinates nor its cell size"
    )
    raise DemError(
        f"{label}: has no georeference ({how}), so its cells' size and which row is north are "
        "unknown; give it them (gdal_translate -a_ullr … -a_srs …, or gdalwarp for control "
        "points), or save the grid as an .npz with 'cell_m' (rows north first)"
    )


# ------------------------------------------------------------------ heights
_US_FOOT = 1200.0 / 3937.0
_LENGTH_UNITS = {  # a band's unit (GDAL's "unit type"), lower case: metres per unit
    **dict.fromkeys(("m", "metre", "metres", "meter", "meters"), 1.0),
    **dict.fromkeys(("ft", "foot", "feet", "international foot", "foot (international)"), 0.3048),
    **dict.fromkeys(
        ("us survey foot", "us-ft", "ftus", "us_survey_foot", "foot_us", "us foot"), _US_FOOT
    ),
}
_VERTICAL_UNIT = re.compile(r'VERT_CS\[.*?UNIT\["([^"]*)",\s*([0-9.eE+-]+)', re.S)


def _unit_words(factor: float) -> str:
    if abs(factor - 1.0) < 1e-9:
        return "metres"
    return "US survey feet" if abs(factor - _US_FOOT) < 1e-9 else "feet"


def height_units(ds, label: str) -> tuple[float, float, str]:
    """How a DEM's stored values become metres: (gain, offset, note) with metres = value · gain
    + offset. The band's scale and offset (GDAL's, as rasterio's ``scales``/``offsets``) come
    first, then its vertical unit: the band's unit type or the unit of a compound CRS's vertical
    part (EPSG:26917+6360: NAVD88 in US survey feet). Feet are converted; any other unit, or two
    units that disagree, is a one-line DemError. The note says what was done ("" if nothing)."""
    scale = float(ds.scales[0]) if ds.scales and ds.scales[0] is not None else 1.0
    offset = float(ds.offsets[0]) if ds.offsets and ds.offsets[0] is not None else 0.0
    if not (math.isfinite(scale) and math.isfinite(offset)) or scale == 0.0:
        raise DemError(
            f"{label}: its band's scale {scale:g} and offset {offset:g} do not make heights; "
            "fix them (gdal_edit.py -scale / -offset)"
        )
    factors: dict[float, str] = {}
    unit = (ds.units[0] or "").strip() if ds.units else ""
    if unit:
        f = _LENGTH_UNITS.get(unit.lower())
        if f is None:
            raise DemError(
                f"{label}: its heights are in {unit!r}, not metres or feet; convert them to "
                "metres (gdal_calc.py) or set the band's unit (gdal_edit.py -units m)"
            )
        factors[f] = f"band unit {unit!r}"
    if ds.crs is not None:
        found = _VERTICAL_UNIT.search(ds.crs.to_wkt())
        if found:
            f = float(found.group(2))
            if not any(abs(f - g) < 1e-6 for g in (1.0, 0.3048, _US_FOOT)):
                raise DemError(
                    f"{label}: its vertical coordinate system measures heights in "
                    f"{found.group(1)!r}, not metres or feet; convert them to metres (gdalwarp "
                    "-t_srs with a vertical CRS in metres)"
                )
            f = min((1.0, 0.3048, _US_FOOT), key=lambda g: abs(f - g))
            if factors and all(min(f, g) / max(f, g) > 0.9999 for g in factors):
                factors = {f: f"vertical CRS unit {found.group(1)!r}"}  # feet both: the CRS's
            else:
                factors.setdefault(f, f"vertical CRS unit {found.group(1)!r}")
    if len(factors) > 1:
        said = " but ".join(factors.values())
        raise DemError(
            f"{label}: its heights' unit is ambiguous ({said}); make them agree "
            "(gdal_edit.py -units)"
        )
    k = next(iter(factors), 1.0)
    notes = []
    if scale != 1.0 or offset != 0.0:
        notes.append(f"stored values × {scale:g} + {offset:g}")
    if k != 1.0:
        notes.append(f"heights in {_unit_words(k)} converted to metres")
    return scale * k, offset * k, ", ".join(notes)


# ------------------------------------------------------------------ reading
def read_heights(ds, win, factor: int, label: str, means: bool = False):
    """The window's heights in metres (float64, NaN where nodata or implausible: after the
    band's scale, offset and unit, :func:`height_units`) and their transform; with ``factor``
    > 1 the highest cell of each of its factor × factor blocks (with ``means``, the pair of the
    highest and the mean, from the same read), read in strips of about 256 rows so that no more
    than the result and one strip are ever in memory."""
    rasterio = lazy_rasterio()
    from rasterio.windows import Window

    gain, shift, _ = height_units(ds, label)

    def cells(w):
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                src = ds.read(1, window=w, masked=True)
        except rasterio.errors.RasterioError as exc:
            raise DemError(
                f"{label}: the DEM's data cannot be read (is the file truncated?): {first_line(exc)}"
            ) from None
        v = np.ma.filled(src.astype(np.float64), np.nan) * gain + shift
        v[(v < MIN_PLAUSIBLE_M) | (v > MAX_PLAUSIBLE_M)] = np.nan
        return v

    t = ds.window_transform(win)
    if factor == 1:
        v = cells(win)
        return ((v, v) if means else v), t
    h, w = int(win.height), int(win.width)
    out_w = -(-w // factor)
    out = np.empty((-(-h // factor), out_w))
    mean = np.empty_like(out) if means else None
    step = factor * max(1, 256 // factor)
    for r0 in range(0, h, step):
        strip = cells(Window(win.col_off, win.row_off + r0, w, min(step, h - r0)))
        rows = -(-strip.shape[0] // factor)
        padded = np.full((rows * factor, out_w * factor), np.nan)
        padded[: strip.shape[0], :w] = strip
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # a block of nodata only: its maximum is NaN
            blocks = padded.reshape(rows, factor, out_w, factor)
            out[r0 // factor : r0 // factor + rows] = np.nanmax(blocks, axis=(1, 3))
            if means:
                mean[r0 // factor : r0 // factor + rows] = np.nanmean(blocks, axis=(1, 3))
    return ((out, mean) if means else out), t @ t.scale(factor)


# ------------------------------------------------------------------ coordinate systems


def crs_name(crs) -> str:
    epsg = None
    with contextlib.suppress(Exception):
        epsg = crs.to_epsg()
    if epsg:
        return f"EPSG:{epsg}"
    text = crs.to_string()
    return text if len(text) <= 60 else text[:57] + "..."


def transform_points(label: str, src, dst, xs, ys) -> tuple[np.ndarray, np.ndarray]:
    """Points from ``src`` to ``dst`` (rasterio.warp.transform), or a DemError when PROJ cannot
    place them (coordinates impossible for the CRS): one line, never PROJ's traceback."""
    from rasterio.warp import transform as warp_transform

    try:
        x, y = warp_transform(src, dst, list(xs), list(ys))
    except Exception as exc:  # PROJ errors are not all RasterioErrors
        raise DemError(
            f"{label}: its coordinates cannot be placed in its coordinate system "
            f"{crs_name(src)} ({first_line(exc)}); its georeference is wrong: fix the CRS or "
            "the corner coordinates (gdal_edit.py -a_srs / -a_ullr)"
        ) from None
    x, y = np.asarray(x, dtype=np.float64), np.asarray(y, dtype=np.float64)
    if not (np.all(np.isfinite(x)) and np.all(np.isfinite(y))):
        raise DemError(
            f"{label}: its coordinates are impossible in its coordinate system {crs_name(src)} "
            "(they do not map onto the Earth); its georeference is wrong: fix the CRS or the "
            "corner coordinates (gdal_edit.py -a_srs / -a_ullr)"
        )
    return x, y


def bounds(ds) -> tuple[float, float, float, float]:
    """(left, bottom, right, top) of a dataset, bottom below top whether its rows run north to
    south (the usual) or south to north (a positive y cell size)."""
    b = ds.bounds
    return b.left, min(b.bottom, b.top), b.right, max(b.bottom, b.top)


def impossible(label: str, ds, what: str) -> DemError:
    left, bottom, right, top = bounds(ds)
    return DemError(
        f"{label}: its bounds ({left:.6g}, {bottom:.6g}) to ({right:.6g}, {top:.6g}) are "
        f"impossible in its coordinate system {crs_name(ds.crs)} ({what}); its georeference is "
        "wrong: fix the CRS or the corner coordinates (gdal_edit.py -a_srs / -a_ullr)"
    )


def first_line(exc: BaseException) -> str:
    text = str(exc).strip().splitlines()
    return text[0] if text else type(exc).__name__


def implausible_words(ds, label: str, size: int = 512) -> str:
    """For a refusal of a window that is mostly nodata: how much of the DEM (read at most
    ``size`` cells a side, nearest neighbour) holds values that are data but no terrain's
    heights (outside ``MIN_PLAUSIBLE_M``…``MAX_PLAUSIBLE_M`` after the band's scale, offset and
    unit), with their range; "" when none does."""
    gain, shift, _ = height_units(ds, label)
    shape = (min(ds.height, size), min(ds.width, size))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        src = ds.read(1, masked=True, out_shape=shape)
    v = np.ma.compressed(src).astype(np.float64) * gain + shift
    v = v[np.isfinite(v)]
    bad = v[(v < MIN_PLAUSIBLE_M) | (v > MAX_PLAUSIBLE_M)]
    if not bad.size:
        return ""
    return (
        f", or values no terrain has: {100 * bad.size / src.size:.0f} % of the DEM's cells read "
        f"{bad.min():.6g} to {bad.max():.6g} m, outside {MIN_PLAUSIBLE_M:g} to "
        f"{MAX_PLAUSIBLE_M:g} m: heights in other units, or a band scale not set?"
    )
