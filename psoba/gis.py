"""Geography in: places by latitude and longitude, and polygon prisms from GIS files.

Both need a georeferenced terrain (a DEM with a coordinate system, ``Terrain.crs``): the local
frame is that CRS shifted to the terrain's south-west corner (``psoba.dem``), and everything
geographic is transformed through it with rasterio (PROJ).

GIS files (GeoJSON, GeoPackage, Shapefile, any format GDAL reads as vectors) are read with
pyogrio, their geometry with shapely. Each polygon, and each part of a multipolygon, becomes one
:class:`psoba.geometry.Prism` in local metres, holes kept; other geometry (points, lines) is
left out. Coordinates are transformed from the CRS the file declares (GeoJSON: WGS84), long
edges cut so that they stay the file's (:func:`_densified`). Heights
are metres above the ground at the polygon's centroid: a building stands from the ground up to
``height`` above it; a no-fly zone from ``floor`` (none or 0: from the ground) to ``ceiling``
(none: unbounded). Polygons wholly off the terrain are left out, named in one warning line on
standard error (with how many features and polygons were kept); a polygon partly on it is kept
whole; a file none of whose polygons lies on the terrain is refused.
"""

from __future__ import annotations

import math
import warnings
from pathlib import Path
from typing import Any

import numpy as np

from .dem import local_to_lonlat, lonlat_to_local
from .dem_grid import wgs84_radii
from .errors import InputError, SceneError
from .gis_notes import warn_not_polygons, warn_off_terrain
from .polygons import Prism, PrismKind
from .scene_ranges import scene_range
from .terrain import Terrain

GIS_FORMATS = "GeoJSON, GeoPackage or Shapefile"


def georeferenced(terrain: Terrain) -> bool:
    """The terrain has a coordinate system (a DEM's), so places on it have a latitude and longitude."""
    return bool(terrain.crs)


# ------------------------------------------------------------------ points
def geographic_to_local(terrain: Terrain, lat: float, lon: float) -> tuple[float, float]:
    """Local (x, y) metres of a WGS84 latitude and longitude (degrees)."""
    ((x, y),) = lonlat_to_local(terrain, np.array([[lon, lat]]))
    return float(x), float(y)


def lat_lon_text(lat: float, lon: float) -> str:
    """``36.5851 N, 84.1225 W``."""
    return f"{abs(lat):.4f} {'N' if lat >= 0 else 'S'}, {abs(lon):.4f} {'E' if lon >= 0 else 'W'}"


def place_text(terrain: Terrain, xy) -> str:
    """The latitude and longitude of a local point as text, or ``""`` on a terrain without a
    coordinate system."""
    if not georeferenced(terrain):
        return ""
    ((lon, lat),) = local_to_lonlat(terrain, np.asarray(xy, dtype=float)[None, :2])
    return lat_lon_text(float(lat), float(lon))


def grid_convergence_deg(terrain: Terrain, xy=(0.0, 0.0)) -> float:
    """The grid convergence at local ``xy`` (default the origin): the bearing of the local +y
    axis from true north, degrees clockwise (positive: grid north lies east of true north), from
    the terrain's own map to latitude and longitude; 0 on a terrain without a coordinate system.
    A true (east, north) vector has the local components of ``psoba.scene_wind.grid_from_true``."""
    if not georeferenced(terrain):
        return 0.0
    x, y = float(xy[0]), float(xy[1])
    h = 50.0
    (lon0, lat0), (lon1, lat1) = local_to_lonlat(terrain, np.array([[x, y - h], [x, y + h]]))
    dlon = (lon1 - lon0 + 180.0) % 360.0 - 180.0
    lat = 0.5 * (lat0 + lat1)
    m, n = wgs84_radii(lat)
    east = math.radians(dlon) * n * math.cos(math.radians(lat))
    north = math.radians(lat1 - lat0) * m
    return math.degrees(math.atan2(east, north))


def grid_north_text(terrain: Terrain) -> str:
    """``; grid north 63.85° east of true north (wind in true axes)``: the grid convergence at
    the origin, or ``""`` on a terrain without a coordinate system."""
    if not georeferenced(terrain):
        return ""
    g = grid_convergence_deg(terrain)
    side = "east" if g >= 0 else "west"
    return f"; grid north {abs(g):.2f}° {side} of true north (the wind is given in true axes)"


# ------------------------------------------------------------------ GIS files
def _read(path: Path, wanted: list[str], layer: str | None = None):
    """(crs, fields, geometries, {field: values}, layers) of a vector file's layer ``layer``
    (None: its first); ``layers`` is [(name, geometry type)] of all its layers, the one read
    first."""
    import pyogrio
    from pyogrio.errors import DataLayerError, DataSourceError, FieldError, GeometryError

    label = str(path)
    if not path.exists():
        raise InputError(f"GIS file not found: {label}; give the path of a {GIS_FORMATS} file")
    try:
        layers = [(str(n), str(g)) for n, g in pyogrio.list_layers(path)]
        names = [n for n, _ in layers]
        if layer is not None and layer not in names:
            have = ", ".join(f"{n!r} ({g})" for n, g in layers) or "none"
            raise InputError(
                f"{label}: has no layer {layer!r} (its layers: {have}); set layer to one of them"
            )
        at = names.index(layer) if layer is not None else 0
        layers = [layers[at]] + layers[:at] + layers[at + 1 :]
        info = pyogrio.read_info(path, layer=at)
        fields = [str(f) for f in info["fields"]]
        with warnings.catch_warnings():  # GDAL's notes (an unclosed ring): refused below
            warnings.simplefilter("ignore")
            meta, _, wkb, data = pyogrio.raw.read(
                path, layer=at, columns=[f for f in wanted if f in fields], force_2d=True
            )
    except (DataSourceError, DataLayerError, FieldError, GeometryError, OSError) as exc:
        text = str(exc).strip()
        first = text.splitlines()[0].split("; ")[0].rstrip(".") if text else type(exc).__name__
        raise InputError(
            f"{label}: not a readable GIS file ({first}); give a {GIS_FORMATS} file"
        ) from None
    values = dict(zip((str(f) for f in meta["fields"]), data, strict=True))
    return info["crs"], fields, list(wkb), values, layers


# No place on Earth lies farther than this from the origin of any coordinate system (metres,
# feet or degrees); beyond it a coordinate is garbage, and GEOS would overflow on it.
_MAX_COORDINATE = 1e9
_REPAIR = "repair it (QGIS: Fix geometries; shapely: make_valid)"


def _polygons(label: str, wkbs) -> list[tuple[int, Any]]:
    """(feature index, polygon) of every polygon and multipolygon part, repeated points removed.
    A feature whose geometry is not a valid polygon (a ring not closed, too few points, a
    coordinate not finite) is refused, naming it."""
    import shapely
    from shapely.errors import GEOSException

    def bad(i, why):
        return InputError(f"{label}: feature {i} is not a valid polygon ({why}); {_REPAIR}")

    out = []
    for i, w in enumerate(wkbs):
        if w is None:
            continue
        try:
            g = shapely.from_wkb(w)
        except GEOSException as exc:
            raise bad(i, str(exc).split(": ", 1)[-1]) from None
        if g.is_empty:
            continue
        parts = [q for p in getattr(g, "geoms", [g]) for q in getattr(p, "geoms", [p])]
        for part in parts:
            if part.geom_type != "Polygon" or part.is_empty:
                continue
            xy = shapely.get_coordinates(part)
            if not (np.isfinite(xy).all() and np.abs(xy).max() <= _MAX_COORDINATE):
                far = xy[~(np.abs(xy) <= _MAX_COORDINATE).all(axis=1)][0].tolist()
                raise bad(i, f"a corner at {far} is not a finite coordinate within ±1e9")
            if not shapely.is_valid(part):
                raise bad(i, shapely.is_valid_reason(part))
            out.append((i, shapely.remove_repeated_points(part)))
    return out


def _text(v) -> str:
    """An attribute as a name ("" when empty)."""
    if v is None or (isinstance(v, float) and math.isnan(v)):
        return ""
    return str(v)


def _attribute(label, values, key, i, what, name) -> float | None:
    """Feature i's number under ``key`` (None when the feature leaves it empty), within the
    range of the scene key it stands for (``buildings.height``, ``no_fly.floor``, …)."""
    v = values[key][i]
    if v is None or (isinstance(v, float) and math.isnan(v)):
        return None
    rng = scene_range(f"{'buildings' if what == 'height' else 'no_fly'}.{what}")
    shown = v.item() if isinstance(v, np.generic) else v
    where = f"{label}: feature {i} ({name}): {key} = {shown!r}"
    if isinstance(v, bool | np.bool_):
        raise InputError(f"{where} is a boolean, not a number; give its {what} in metres, {rng}")
    try:
        v = float(v)
    except (TypeError, ValueError):
        raise InputError(f"{where} is not a number; give its {what} in metres, {rng}") from None
    if not rng.holds(v):
        why = f" ({rng.why})" if rng.why else ""
        raise InputError(f"{where} is outside {rng}{why}; give its {what} in {rng}")
    return v


def read_prisms(
    path: str | Path,
    terrain: Terrain,
    kind: PrismKind,
    *,
    height: float | None = None,
    height_key: str | None = None,
    floor: float | None = None,
    floor_key: str | None = None,
    ceiling: float | None = None,
    ceiling_key: str | None = None,
    name_key: str | None = None,
    layer: str | None = None,
) -> tuple[Prism, ...]:
    """The prisms of a GIS file's polygons, in the local frame of ``terrain``.

    A building's ``height`` (one for all) or ``height_key`` (the attribute holding each
    feature's; default ``"height"``) is its height above the ground; a no-fly zone's ``floor``
    and ``ceiling`` (or their ``…_key`` attributes) are optional, metres above the ground (an
    empty attribute: none). ``name_key`` names the features (default: the ``name`` attribute
    when there is one). ``layer`` names the layer to read (default: the file's first).

    Raises:
        InputError: a one-line message naming the file and the fix.
    """
    import shapely
    from rasterio.warp import transform as warp_transform

    path = Path(path)
    label = str(path)
    if not georeferenced(terrain):
        raise InputError(
            f"{label}: a GIS file needs a terrain with a coordinate system, and this one has "
            "none (synthetic terrain, or a DEM without a CRS or with a local one); use a georeferenced DEM"
        )
    if kind == "building" and height is None and height_key is None:
        height_key = "height"
    keys = [k for k in (height_key, floor_key, ceiling_key, name_key, "name") if k]
    crs, fields, wkbs, values, layers = _read(path, keys, layer)
    polys = _polygons(label, wkbs)
    if not polys:
        others = f"{len(wkbs)} feature(s) of other geometry" if wkbs else "no features at all"
        if len(layers) > 1:
            rest = ", ".join(f"{n!r} ({g})" for n, g in layers[1:])
            polygonal = [n for n, g in layers[1:] if "polygon" in g.lower()]
            fix = f'set layer = "{polygonal[0]}"' if polygonal else "set layer to one with polygons"
            raise InputError(
                f"{label}: its layer {layers[0][0]!r}, the one read, holds no polygons "
                f"({others}); its other layers: {rest}; {fix}"
            )
        raise InputError(
            f"{label}: holds no polygons ({others}); give polygon or multipolygon features"
        )
    for what, key in (("height", height_key), ("floor", floor_key), ("ceiling", ceiling_key)):
        if key and key not in fields:
            have = ", ".join(fields) or "none"
            raise InputError(
                f"{label}: has no attribute {key!r} (its attributes: {have}); set {what}_key "
                f"to the one holding each feature's {what}, or give {what} = … for all of them"
            )
    if name_key and name_key not in fields:
        raise InputError(f"{label}: has no attribute {name_key!r}; set name_key to one it has")
    if crs is None:
        raise InputError(
            f"{label}: declares no coordinate system; give it one (a .prj beside a Shapefile, "
            "or save it as GeoJSON, which is WGS84)"
        )
    polys = _densified(polys, crs, terrain)
    rings = [[np.asarray(p.exterior.coords)[:-1]] for _, p in polys]
    for r, (_, p) in zip(rings, polys, strict=True):
        r += [np.asarray(h.coords)[:-1] for h in p.interiors]
    flat = np.concatenate([v for r in rings for v in r])
    try:
        xs, ys = warp_transform(crs, terrain.crs, list(flat[:, 0]), list(flat[:, 1]))
    except Exception as exc:  # rasterio raises CRSError or CPLE_* errors
        raise InputError(
            f"{label}: its coordinates cannot be transformed from {crs} ({exc}); check its CRS"
        ) from None
    local = np.column_stack([xs, ys]) - np.asarray(terrain.offset_m)
    if not np.isfinite(local).all():
        raise InputError(f"{label}: some coordinates fall outside its CRS {crs}; check the file")
    x0, y0, x1, y1 = terrain.bounds
    named = name_key or ("name" if "name" in fields else None)
    out, k, off = [], 0, {}
    for (i, _), r in zip(polys, rings, strict=True):
        parts = []
        for v in r:
            parts.append(local[k : k + len(v)])
            k += len(v)
        name = _text(values[named][i]) if named else ""
        name = name or f"{path.stem} {i}"
        lo, hi = parts[0].min(axis=0), parts[0].max(axis=0)
        if hi[0] < x0 or lo[0] > x1 or hi[1] < y0 or lo[1] > y1:
            off[i] = (name, off.get(i, (name, 0))[1] + 1)  # parts wholly off the terrain
            continue
        c = shapely.Polygon(parts[0], parts[1:]).centroid
        ground = float(terrain.height(np.array([c.x, c.y])))

        def given(value, key, what, i=i, name=name):  # one value for all, or feature i's
            return value if key is None else _attribute(label, values, key, i, what, name)

        if kind == "building":
            tall = given(height, height_key, "height")
            if not tall:
                raise InputError(
                    f"{label}: feature {i} ({name}) has no height above 0 under {height_key!r}; "
                    "give every footprint a height"
                )
            floor_m, top_m = -math.inf, ground + tall
        else:
            low, high = given(floor, floor_key, "floor"), given(ceiling, ceiling_key, "ceiling")
            floor_m = ground + low if low else -math.inf  # none or 0: from the ground
            top_m = ground + high if high is not None else math.inf
            if not floor_m < top_m:
                raise InputError(
                    f"{label}: feature {i} ({name}): its ceiling is not above its floor; "
                    "give a ceiling above the floor"
                )
        outer, *holes = (tuple(map(tuple, part.tolist())) for part in parts)
        try:
            out.append(Prism(outer, top_m, name, tuple(holes), floor_m, kind))
        except InputError as exc:
            raise InputError(f"{label}: feature {i}: {exc}") from None
    if not out:
        raise InputError(
            f"{label}: no polygon of it lies on the terrain [{x0:.0f}, {x1:.0f}] × "
            f"[{y0:.0f}, {y1:.0f}] m; check its coordinate system or the DEM window"
        )
    if off:
        warn_off_terrain(label, polys, off, len(out))
    warn_not_polygons(label, wkbs, polys)
    return tuple(out)


def _densified(polys, crs, terrain: Terrain, tol_m: float = 0.05):
    """The polygons with their edges cut, in the file's own CRS, wherever the edge's middle
    would lie more than ``tol_m`` from the chord between its ends once transformed into the
    terrain's frame (a 16.7 km edge along 59.95° N in UTM: 9.5 m), so that the prisms keep the
    file's edges (straight in its coordinates: in longitude and latitude for GeoJSON, as PX4
    joins a fence's vertices). Edges whose chord is within ``tol_m`` are kept as they are."""
    import shapely
    from rasterio.warp import transform as warp_transform

    def follow(ring):  # (V, 2) without the closing vertex
        for _ in range(16):  # each round halves the edges still too far off: 2^16 pieces at most
            nxt = np.roll(ring, -1, axis=0)
            mid = 0.5 * (ring + nxt)
            pts = np.concatenate([ring, mid])
            try:
                x, y = warp_transform(crs, terrain.crs, list(pts[:, 0]), list(pts[:, 1]))
            except Exception:  # refused with its message by the transform that follows
                return ring
            q = np.column_stack([x, y])
            v, m = q[: len(ring)], q[len(ring) :]
            off = np.hypot(*(m - 0.5 * (v + np.roll(v, -1, axis=0))).T)
            cut = ~(off <= tol_m)  # NaN: cut too
            if not cut.any():
                return ring
            out = np.empty((len(ring) + int(cut.sum()), 2))
            at = np.arange(len(ring)) + np.concatenate([[0], np.cumsum(cut)[:-1]])
            out[at] = ring
            out[at[cut] + 1] = mid[cut]
            ring = out
        return ring

    def closed(ring):
        r = follow(np.asarray(ring.coords)[:-1])
        return np.concatenate([r, r[:1]])

    return [
        (i, shapely.Polygon(closed(p.exterior), [closed(h) for h in p.interiors])) for i, p in polys
    ]


# ------------------------------------------------------------------ scene-file entries
def geographic_point(r, key: str, table: dict, n: int, terrain: Terrain | None):
    """(x, y) or (x, y, agl) of a scene file's point ``{ lat, lon(, agl) }`` (``r``: the scene
    file's reader of the table holding it)."""
    names = ("lat", "lon", "agl")[:n]
    form = "{ " + ", ".join(f"{k} = …" for k in names) + " }"
    if set(table) != set(names):
        got = ", ".join(sorted(table)) or "nothing"
        need = ", ".join(names)
        raise r.err(key, f"a geographic point with {got} (it takes {need})", f"give {form}")
    bad = [k for k in names if not _number(table[k])]
    if bad:
        raise r.err(key, f"{bad[0]} = {table[bad[0]]!r} is not a finite number", f"give {form}")
    lat, lon = float(table["lat"]), float(table["lon"])
    if not -90 <= lat <= 90:
        raise r.err(key, f"latitude {lat:g} is out of range", "give a latitude from −90 to 90°")
    if not -180 <= lon <= 180:
        raise r.err(key, f"longitude {lon:g} is out of range", "give a longitude from −180 to 180°")
    if terrain is None or not georeferenced(terrain):
        raise r.err(
            key,
            "a latitude and longitude need a terrain with a coordinate system, and this one has "
            "none (synthetic terrain, or a DEM without a CRS or with a local one)",
            "give the point in metres, [x, y, …], or use a georeferenced DEM",
        )
    xy = geographic_to_local(terrain, lat, lon)
    return (*xy, float(table["agl"])) if n == 3 else xy


def _number(v) -> bool:
    return not isinstance(v, bool) and isinstance(v, int | float) and math.isfinite(v)


def read_entry(r, base_dir: Path, terrain: Terrain, kind: PrismKind) -> tuple[Prism, ...]:
    """The prisms of a ``[[buildings]]`` or ``[[no_fly]]`` entry that gives a ``file``
    (``r``: the scene file's reader of the entry; the path is relative to the scene file)."""
    file = r.string("file")
    if not file.strip():
        raise r.err("file", "is empty", f"give the path of a {GIS_FORMATS} file")
    opts: dict[str, Any] = {}
    for k in ("height",) if kind == "building" else ("floor", "ceiling"):
        if r.has(k) and r.has(f"{k}_key"):
            raise r.err(k, f"both {k} and {k}_key are given", "give one of them")
        if r.has(k):
            opts[k] = r.number(k)
        if r.has(f"{k}_key"):
            opts[f"{k}_key"] = r.string(f"{k}_key")
    name_key = r.string("name_key", "") or None
    layer = r.string("layer", "") or None
    r.done()
    p = Path(file)
    if not p.is_absolute():
        p = base_dir / p
    try:
        return read_prisms(p, terrain, kind, name_key=name_key, layer=layer, **opts)
    except InputError as exc:
        raise SceneError(f"{r.file}: {r.where}.file: {exc}") from None
