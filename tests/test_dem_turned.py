"""A projected DEM reprojected to ground metres whose grid is turned from north (REMA's and
ArcticDEM's polar stereographic, LAEA Europe off its centre): its extent is the largest
north-aligned rectangle inside its turned outline, never "impossible"."""

import math

import numpy as np
import pytest
import shapely
from geotiff import write_geotiff
from rasterio.transform import from_origin
from rasterio.warp import transform as warp_transform

from psoba.dem import load_dem
from psoba.dem_frame import inscribed_rectangle

CELL, N = 10.0, 200


def polar_dem(path, crs, lon, lat):
    """A 2 km DEM around (lon, lat) in ``crs``; heights a plane in the CRS's own metres."""
    (cx,), (cy,) = warp_transform("EPSG:4326", crs, [lon], [lat])
    west, north = cx - N * CELL / 2, cy + N * CELL / 2
    rows, cols = np.mgrid[0:N, 0:N]
    elev = 400.0 + 0.1 * cols * CELL + 0.05 * (N - rows) * CELL
    write_geotiff(path, elev.astype(np.float32), from_origin(west, north, CELL, CELL), crs)
    return str(path), west, north


@pytest.mark.parametrize(
    ("crs", "lon", "lat", "turn"),
    [
        ("EPSG:3031", 0.0, -77.85, 0.0),
        ("EPSG:3031", 30.0, -77.85, 30.0),
        ("EPSG:3031", 60.0, -77.85, 60.0),
        ("EPSG:3031", 166.7, -77.85, 166.7),  # McMurdo
        ("EPSG:3413", 15.6, 78.2, 60.6),  # Svalbard: the grid turned by lon + 45°
        ("EPSG:3413", -147.7, 64.8, 102.7),  # Fairbanks
    ],
)
def test_a_turned_polar_stereographic_dem_keeps_its_inscribed_square(tmp_path, crs, lon, lat, turn):
    path, west, north = polar_dem(tmp_path / "p.tif", crs, lon, lat)
    ter = load_dem(path)
    # the DEM's cell centres span 1990 units; a unit is k ground metres; turned θ, the largest
    # north-aligned square inside is s / (|cos θ| + |sin θ|)
    (lon2,), (lat2,) = warp_transform(crs, "EPSG:4326", [west + 1000.0], [north - 1000.0])
    (x1,), (y1,) = warp_transform(crs, "EPSG:4326", [west + 1010.0], [north - 1000.0])
    k = (
        math.hypot(
            math.radians(x1 - lon2) * 6_400_000 * math.cos(math.radians(lat2)),
            math.radians(y1 - lat2) * 6_357_000,
        )
        / 10.0
    )
    th = math.radians(turn)
    side = (N - 1) * CELL * k / (abs(math.cos(th)) + abs(math.sin(th)))
    assert ter.width_m == pytest.approx(side, rel=0.02)
    assert ter.depth_m == pytest.approx(side, rel=0.02)
    # nothing of it is nodata, and the heights are the DEM's (each node the highest cell
    # within about a cell of it: at most about two cells' rise, 3 m, above)
    assert ter.filled_cells == 0
    rng = np.random.default_rng(4)
    pts = rng.uniform([0.0, 0.0], [ter.width_m, ter.depth_m], (300, 2))
    u, v = warp_transform(
        ter.crs, crs, list(pts[:, 0] + ter.offset_m[0]), list(pts[:, 1] + ter.offset_m[1])
    )
    cols, rows_from_north = (np.array(u) - west) / CELL - 0.5, (north - np.array(v)) / CELL - 0.5
    truth = 400.0 + 0.1 * cols * CELL + 0.05 * (N - rows_from_north) * CELL
    above = ter.height(pts) - truth
    assert above.min() >= -1e-3 and above.max() < 3.0


def test_the_inscribed_rectangle_of_a_turned_square():
    th = math.radians(30.0)
    corners = np.array([[0, 0], [1, 0], [1, 1], [0, 1]], dtype=float) - 0.5
    rot = np.array([[math.cos(th), -math.sin(th)], [math.sin(th), math.cos(th)]])
    p = corners @ rot.T
    rect = inscribed_rectangle(p[:, 0], p[:, 1])
    x0, y0, x1, y1 = rect
    side = 1.0 / (math.cos(th) + math.sin(th))  # the largest: a square
    assert x1 - x0 == pytest.approx(side, rel=5e-3) and y1 - y0 == pytest.approx(side, rel=5e-3)
    assert (x1 - x0) * (y1 - y0) >= 0.998 * side**2
    assert shapely.Polygon(p).contains(shapely.box(*rect).buffer(-1e-9))
