"""DEM loading: every format round-trips through a file the test writes; orientation; nodata."""

import math
from pathlib import Path

import numpy as np
import pytest
import rasterio
from geotiff import write_geotiff
from matplotlib import cbook
from rasterio.transform import from_origin

from psoba.dem import dem_extent_m, load_dem, local_to_lonlat, lonlat_to_local
from psoba.errors import DemError


def plane(x, y):
    return 100.0 + 0.1 * x + 0.05 * y


def write_tif(path, elev, transform, crs, nodata=None):
    return write_geotiff(path, elev, transform, crs, nodata=nodata)


def projected_plane_tif(tmp_path, nodata_cells=(), cell=30.0, shape=(40, 50)):
    ny, nx = shape
    # Cell centres in the local frame: the south-west cell centre is (0, 0).
    lx = np.arange(nx) * cell
    ly = (ny - 1 - np.arange(ny)) * cell  # row 0 is the north edge
    elev = plane(lx[None, :], ly[:, None]).astype(np.float32)
    for r, c in nodata_cells:
        elev[r, c] = -9999.0
    t = from_origin(500000.0, 4000000.0, cell, cell)
    return write_tif(tmp_path / "utm.tif", elev, t, "EPSG:32616", nodata=-9999.0)


def test_projected_geotiff_round_trip(tmp_path):
    ter = load_dem(str(projected_plane_tif(tmp_path)))
    assert ter.shape == (40, 50)
    assert ter.width_m == pytest.approx(49 * 30.0)
    assert ter.depth_m == pytest.approx(39 * 30.0)
    pts = np.random.default_rng(1).uniform([0, 0], [ter.width_m, ter.depth_m], size=(200, 2))
    np.testing.assert_allclose(ter.height(pts), plane(pts[:, 0], pts[:, 1]), atol=1e-3)
    assert ter.filled_cells == 0


def test_window_is_a_windowed_read_of_the_same_heights(tmp_path):
    path = str(projected_plane_tif(tmp_path))
    win = (300.0, 150.0, 900.0, 750.0)
    ter = load_dem(path, window_m=win)
    assert ter.bounds == pytest.approx((0.0, 0.0, 600.0, 600.0))
    pts = np.random.default_rng(2).uniform(0, 600, size=(100, 2))
    np.testing.assert_allclose(
        ter.height(pts), plane(pts[:, 0] + 300.0, pts[:, 1] + 150.0), atol=1e-3
    )


def test_geographic_geotiff_is_projected_to_metres_north_up(tmp_path):
    lon0, lat0, res = -84.5, 36.5, 1 / 1200
    ny, nx = 120, 150
    lon = lon0 + (np.arange(nx) + 0.5) * res
    lat = lat0 + (ny - np.arange(ny) - 0.5) * res  # row 0 north
    elev = (200.0 + 1000.0 * (lon[None, :] - lon0) + 3000.0 * (lat[:, None] - lat0)).astype(
        np.float32
    )
    path = write_tif(
        tmp_path / "geo.tif", elev, from_origin(lon0, lat0 + ny * res, res, res), "EPSG:4326"
    )
    ter = load_dem(str(path))
    # 0.1° of latitude is about 11.1 km, 0.125° of longitude at 36.55° N about 11.2 km.
    assert ter.depth_m == pytest.approx((ny - 1) * res * 110_990, rel=3e-3)
    assert ter.width_m == pytest.approx(
        (nx - 1) * res * 111_320 * np.cos(np.radians(36.55)), rel=3e-3
    )
    x0, y0, x1, y1 = ter.bounds  # the nodes on the cell centres, from up to a cell off the origin
    pts = np.random.default_rng(3).uniform([x0, y0], [x1, y1], size=(200, 2))
    ll = local_to_lonlat(ter, pts)
    expect = 200.0 + 1000.0 * (ll[:, 0] - lon0) + 3000.0 * (ll[:, 1] - lat0)
    np.testing.assert_allclose(ter.height(pts), expect, atol=0.05)
    # north is up: going north raises the heights by 3000 m per degree
    assert (
        ter.height(np.array([[100.0, 5000.0]]))[0] > ter.height(np.array([[100.0, 0.0]]))[0] + 100
    )
    np.testing.assert_allclose(lonlat_to_local(ter, ll), pts, atol=1e-6)


def test_srtm_hgt_round_trip_with_voids_filled(tmp_path):
    n = 1201  # SRTM3: 3 arc-seconds, tile N36W085 spans 36–37 N, 85–84 W, rows from the north
    rows, cols = np.mgrid[0:n, 0:n]
    elev = (300 + (n - 1 - rows) // 4 + cols // 8).astype(">i2")
    elev[600, 600] = -32768  # a void
    path = tmp_path / "N36W085.hgt"
    path.write_bytes(elev.tobytes())
    ter = load_dem(str(path), window_m=(40_000.0, 50_000.0, 45_000.0, 55_000.0))
    # the nodes are the tile's cell centres that cover the window (less than a cell beyond it)
    x0, y0, x1, y1 = ter.bounds
    assert -ter.dx_m < x0 <= 0 and 5000.0 <= x1 < 5000.0 + ter.dx_m
    assert -ter.dy_m < y0 <= 0 and 5000.0 <= y1 < 5000.0 + ter.dy_m
    lo, hi = ter.elevation_range_m
    assert 300 < lo < hi < 300 + 300 + 150
    # north-up: the tile's heights grow north and east
    assert ter.height(np.array([[2500.0, 4900.0]]))[0] > ter.height(np.array([[2500.0, 100.0]]))[0]
    full = load_dem(str(path), window_m=(20_000.0, 45_000.0, 70_000.0, 66_000.0))
    assert full.filled_cells >= 1
    assert np.all(np.isfinite(full.heights_m))
    assert full.elevation_range_m[0] > 300  # the void was not read as −32768 m


def test_esri_ascii_round_trip(tmp_path):
    ny, nx, cell = 20, 30, 10.0
    lx = np.arange(nx) * cell
    ly = (ny - 1 - np.arange(ny)) * cell
    elev = plane(lx[None, :], ly[:, None])
    head = f"ncols {nx}\nnrows {ny}\nxllcorner 1000.0\nyllcorner 2000.0\ncellsize {cell}\nNODATA_value -9999\n"
    body = "\n".join(" ".join(f"{v:.3f}" for v in row) for row in elev)
    path = tmp_path / "dem.asc"
    path.write_text(head + body + "\n")
    ter = load_dem(str(path))
    assert ter.shape == (ny, nx)
    pts = np.random.default_rng(4).uniform([0, 0], [ter.width_m, ter.depth_m], size=(100, 2))
    np.testing.assert_allclose(ter.height(pts), plane(pts[:, 0], pts[:, 1]), atol=1e-3)


def test_npz_metric_round_trip(tmp_path):
    ny, nx, cell = 25, 35, 20.0
    lx = np.arange(nx) * cell
    ly = (ny - 1 - np.arange(ny)) * cell
    path = tmp_path / "dem.npz"
    np.savez(path, elevation=plane(lx[None, :], ly[:, None]), cell_m=cell)
    ter = load_dem(str(path))
    pts = np.random.default_rng(5).uniform([0, 0], [ter.width_m, ter.depth_m], size=(100, 2))
    np.testing.assert_allclose(ter.height(pts), plane(pts[:, 0], pts[:, 1]), atol=1e-3)


def test_relative_path_resolves_against_base_dir(tmp_path):
    projected_plane_tif(tmp_path)
    ter = load_dem("utm.tif", base_dir=tmp_path)
    assert ter.shape == (40, 50)


# ------------------------------------------------------------ the built-in DEM
def test_jacksboro_north_is_north():
    raw = cbook.get_sample_data("jacksboro_fault_dem.npz")
    z = raw["elevation"].astype(float)
    lon_w, lon_e = sorted([float(raw["xmin"]), float(raw["xmax"])])
    lat_s, lat_n = sorted([float(raw["ymin"]), float(raw["ymax"])])
    assert (lon_w, lat_s, lat_n) == pytest.approx((-84.41375, 36.44625, 36.7329167), abs=1e-5)
    ter = load_dem("builtin:jacksboro")
    # The local frame's corners are the DEM's corners (inset by half a cell).
    sw, ne = local_to_lonlat(ter, np.array([[0.0, 0.0], [ter.width_m, ter.depth_m]]))
    assert sw == pytest.approx([lon_w, lat_s], abs=2e-3)
    assert ne == pytest.approx([lon_e, lat_n], abs=2e-3)
    # Compare with the raw array read north-first (row 0 = 36.73 N) at many cell centres: the
    # same heights; read south-first they would differ by hundreds of metres.
    rng = np.random.default_rng(6)
    r = rng.integers(5, z.shape[0] - 5, 300)
    c = rng.integers(5, z.shape[1] - 5, 300)
    res = (lon_e - lon_w) / z.shape[1]
    ll = np.column_stack([lon_w + (c + 0.5) * res, lat_n - (r + 0.5) * res])
    got = ter.height(lonlat_to_local(ter, ll))
    assert np.median(np.abs(got - z[r, c])) < 10.0
    assert np.median(np.abs(got - z[z.shape[0] - 1 - r, c])) > 50.0
    # Jellico, Tennessee (36.5876 N, 84.1269 W) lies in a valley at about 300 m.
    jellico = lonlat_to_local(ter, np.array([[-84.1269, 36.5876]]))
    assert 280.0 < ter.height(jellico)[0] < 360.0
    assert ter.elevation_range_m == pytest.approx((236.0, 1076.0), abs=10.0)


# ------------------------------------------------------------ bad DEMs
def test_missing_file(tmp_path):
    with pytest.raises(DemError, match="not found"):
        load_dem(str(tmp_path / "nope.tif"))


def test_not_a_dem(tmp_path):
    p = tmp_path / "fake.tif"
    p.write_text("this is not a GeoTIFF\n")
    with pytest.raises(DemError, match="not a readable DEM"):
        load_dem(str(p))


def test_truncated_geotiff(tmp_path):
    ny, nx = 400, 400
    elev = np.random.default_rng(7).uniform(100, 200, (ny, nx)).astype(np.float32)
    p = write_tif(tmp_path / "full.tif", elev, from_origin(0, 12000, 30, 30), "EPSG:32616")
    data = p.read_bytes()
    cut = tmp_path / "cut.tif"
    cut.write_bytes(data[: len(data) // 3])
    with pytest.raises(DemError) as exc:
        load_dem(str(cut))
    assert "\n" not in str(exc.value)


def test_all_nodata_is_refused(tmp_path):
    elev = np.full((20, 20), -9999.0, dtype=np.float32)
    p = write_tif(
        tmp_path / "void.tif", elev, from_origin(0, 600, 30, 30), "EPSG:32616", nodata=-9999.0
    )
    with pytest.raises(DemError, match="nodata"):
        load_dem(str(p))


def test_nan_everywhere_is_refused(tmp_path):
    p = tmp_path / "nan.npz"
    np.savez(p, elevation=np.full((10, 10), np.nan), cell_m=10.0)
    with pytest.raises(DemError, match="nodata"):
        load_dem(str(p))


def test_heights_no_terrain_has_are_named_as_such_not_as_voids(tmp_path):
    # centimetres: no nodata cell, every value out of the plausible range
    elev = np.full((20, 20), 30000.0, dtype=np.float32)
    path = write_tif(tmp_path / "cm.tif", elev, from_origin(500000, 5200000, 30, 30), "EPSG:32632")
    with pytest.raises(
        DemError, match=r"values no terrain has: 100 % of the DEM's cells read 30000"
    ):
        load_dem(str(path))


def test_mostly_nodata_window_refused_small_holes_filled(tmp_path):
    holes = [(r, c) for r in range(0, 30) for c in range(0, 50)]  # 75 % of the 40 × 50 grid
    with pytest.raises(DemError, match=r"75 % of the window holds no height \(nodata\)"):
        load_dem(str(projected_plane_tif(tmp_path, nodata_cells=holes)))
    few = [(10, 10), (10, 11), (11, 10), (30, 40)]
    ter = load_dem(str(projected_plane_tif(tmp_path, nodata_cells=few)))
    assert ter.filled_cells == 4
    # filled by interpolation: close to the plane, never −9999
    np.testing.assert_allclose(
        ter.heights_m, load_dem(str(projected_plane_tif(tmp_path))).heights_m, atol=2.0
    )


def test_window_outside_the_dem(tmp_path):
    path = str(projected_plane_tif(tmp_path))
    w, d = dem_extent_m(path)
    with pytest.raises(DemError, match="outside the DEM"):
        load_dem(path, window_m=(0.0, 0.0, w + 500.0, d))
    with pytest.raises(DemError, match="empty"):
        load_dem(path, window_m=(100.0, 100.0, 50.0, 200.0))


def test_unknown_builtin_and_suffix(tmp_path):
    with pytest.raises(DemError, match="builtin:jacksboro"):
        load_dem("builtin:everest")
    p = tmp_path / "dem.xyz"
    p.write_text("1 2 3\n")
    with pytest.raises(DemError, match="unknown DEM format"):
        load_dem(str(p))


def test_npz_without_elevation(tmp_path):
    p = tmp_path / "bad.npz"
    np.savez(p, heights=np.zeros((4, 4)))
    with pytest.raises(DemError, match="'elevation'"):
        load_dem(str(p))
    q = tmp_path / "corrupt.npz"
    q.write_bytes(b"PK\x03\x04 broken")
    with pytest.raises(DemError, match="npz"):
        load_dem(str(q))
    assert Path(q).exists()


# ------------------------------------------------------------ coordinate systems that lie
def mercator_plane_tif(tmp_path, crs="EPSG:3857", lon_lat=(-84.0, 36.0), cell=30.0, n=60):
    """A DEM whose heights rise 0.1 m per ground metre east and 0.05 per ground metre north, in a
    projected CRS whose units are not ground metres; returns (path, ground metres per unit)."""
    from rasterio.warp import transform

    x0, y0 = (v[0] for v in transform("EPSG:4326", crs, [lon_lat[0]], [lon_lat[1]]))
    # ground metres per unit at the DEM's centre, measured through longitude and latitude
    lon, lat = transform(crs, "EPSG:4326", [x0, x0 + 100.0, x0], [y0, y0, y0 + 100.0])
    k_east = np.radians(lon[1] - lon[0]) * 6_386_000 * np.cos(np.radians(lat[0])) / 100.0
    k_north = np.radians(lat[2] - lat[0]) * 6_357_000 / 100.0  # rough radii at 36° N
    cols, rows = np.arange(n), np.arange(n)
    east = (cols - (n - 1) / 2) * cell * k_east  # ground metres from the centre
    north = ((n - 1) / 2 - rows) * cell * k_north
    elev = (500.0 + 0.1 * east[None, :] + 0.05 * north[:, None]).astype(np.float32)
    t = from_origin(x0 - n * cell / 2, y0 + n * cell / 2, cell, cell)
    return write_tif(tmp_path / "merc.tif", elev, t, crs), k_east


@pytest.mark.parametrize(
    ("crs", "cell"), [("EPSG:3857", 30.0), ("EPSG:2263", 100.0)]
)  # Web Mercator at 36° N; New York Long Island, US survey feet
def test_a_crs_whose_units_are_not_ground_metres_is_reprojected(tmp_path, crs, cell):
    lon_lat = (-84.0, 36.0) if crs == "EPSG:3857" else (-73.9, 40.7)
    path, k = mercator_plane_tif(tmp_path, crs, lon_lat, cell)
    ter = load_dem(str(path))
    assert f"{crs} reprojected to ground metres" in ter.source
    # distances are ground metres: 59 cells of `cell` units, `k` ground metres each (within the
    # largest north-aligned rectangle inside the reprojected outline)
    assert ter.width_m == pytest.approx(59 * cell * k, rel=5e-3)
    assert ter.depth_m == pytest.approx(59 * cell * k, rel=5e-3)
    # and so are slopes: 0.1 m per ground metre east, 0.05 north, everywhere inside
    pts = np.random.default_rng(8).uniform(
        [0.1 * ter.width_m, 0.1 * ter.depth_m], [0.9 * ter.width_m, 0.9 * ter.depth_m], (50, 2)
    )
    # (each node the highest cell within about a cell of it: the plane raised by about 1.5
    # cells' rise, so the slopes are a least-squares plane's, the heights within a cell's rise)
    h = ter.height(pts)
    design = np.column_stack([np.ones(len(pts)), pts])
    coef, *_ = np.linalg.lstsq(design, h, rcond=None)
    # (19 % off in Mercator units at 36° N; 3.3 times in feet)
    assert coef[1] == pytest.approx(0.1, rel=0.08) and coef[2] == pytest.approx(0.05, rel=0.08)
    assert np.max(np.abs(h - design @ coef)) < 0.1 * cell * k
    if crs == "EPSG:3857":
        assert k == pytest.approx(np.cos(np.radians(36.0)), rel=2e-3)  # 19 % short per unit


def test_utm_is_ground_metres_and_not_reprojected(tmp_path):
    from psoba.dem_frame import ground_scale

    path = projected_plane_tif(tmp_path)
    with rasterio.open(path) as ds:
        lo, hi, skew = ground_scale(ds, "utm")
    assert 0.999 < lo <= hi < 1.001 and skew < 0.01
    assert load_dem(str(path)).source == str(path)


@pytest.mark.parametrize(
    ("crs", "origin", "words"),
    [
        ("EPSG:4326", (500000.0, 4000000.0), "beyond ±90°"),  # UTM numbers in a lon/lat file
        ("EPSG:32616", (1e12, 1e12), "cannot be placed"),  # far outside any UTM zone
        ("EPSG:3857", (0.0, 1e8), "m on the ground"),  # at the pole, where Mercator never gets
    ],
)
def test_a_georeference_impossible_for_its_crs_is_one_line(tmp_path, crs, origin, words):
    elev = np.full((20, 20), 100.0, dtype=np.float32)
    p = write_tif(tmp_path / "lie.tif", elev, from_origin(*origin, 30.0, 30.0), crs)
    with pytest.raises(DemError) as exc:
        load_dem(str(p))
    msg = str(exc.value)
    assert words in msg and "georeference" in msg and crs in msg and "\n" not in msg


# ------------------------------------------------------------ big DEMs
def test_a_dem_over_the_node_budget_is_read_as_block_maxima(tmp_path, monkeypatch):
    import psoba.dem

    path = projected_plane_tif(tmp_path, cell=10.0, shape=(120, 150))
    full = load_dem(str(path))
    monkeypatch.setattr(psoba.dem, "MAX_DEM_NODES", 2500)
    ter = load_dem(str(path))
    # 150 × 120 nodes would be 18 000: blocks of 3 × 3 cells give 50 × 41 nodes, 30 m apart
    assert ter.shape[0] * ter.shape[1] <= 2500 < full.shape[0] * full.shape[1]
    assert "decimated to stay within 2,500 nodes: nodes 3 cells apart" in ter.source
    assert ter.dx_m == pytest.approx(30.0, rel=0.01) and ter.width_m == pytest.approx(full.width_m)
    # each node the highest cell within about a node of it: never below the plane, and at most
    # two nodes' rise (0.15 m/m × 60 m) above it
    pts = np.random.default_rng(9).uniform([0, 0], [ter.width_m, ter.depth_m], (200, 2))
    above = ter.height(pts) - plane(pts[:, 0], pts[:, 1])
    assert above.min() >= -1e-3 and above.max() <= 9.0


def test_block_means_leave_nodata_and_impossible_heights_out(tmp_path, monkeypatch):
    import psoba.dem

    holes = [(r, c) for r in range(30, 37) for c in range(30, 37)]  # a block of nodata or more
    path = projected_plane_tif(tmp_path, nodata_cells=holes, cell=10.0, shape=(90, 90))
    with rasterio.open(path, "r+") as ds:  # and an undeclared void of −32768 in another block
        ds.write(np.full((1, 1), -32768.0, dtype=np.float32), 1, window=((60, 61), (60, 61)))
    monkeypatch.setattr(psoba.dem, "MAX_DEM_NODES", 1000)
    ter = load_dem(str(path))
    assert "decimated" in ter.source and ter.filled_cells >= 1
    assert ter.elevation_range_m[0] > 90.0  # neither −9999 nor −32768 was averaged into a height
    pts = np.array([[600.0, 280.0], [300.0, 570.0]])
    above = ter.height(pts) - plane(pts[:, 0], pts[:, 1])  # block maxima: above the plane
    assert above.min() >= -1e-3 and above.max() <= 9.0


def test_a_geographic_dem_keeps_its_frame_under_a_window_from_its_corner(tmp_path):
    # a window from [0, 0] once moved the origin (about 90 m east at 36° N on a 0.4° DEM)
    lon0, lat0, res = -84.5, 36.0, 0.01
    n = 40
    elev = np.full((n, n), 300.0, dtype=np.float32)
    path = write_tif(
        tmp_path / "g.tif", elev, from_origin(lon0, lat0 + n * res, res, res), "EPSG:4326"
    )
    whole = load_dem(str(path))
    win = load_dem(str(path), window_m=(0.0, 0.0, 5000.0, 5000.0))
    o = np.array([[0.0, 0.0]])
    np.testing.assert_allclose(local_to_lonlat(whole, o), local_to_lonlat(win, o), atol=1e-9)
    # beyond it the east-west scale is each frame's own, the ground's at its centre's latitude:
    # tan φ·Δφ = 0.23 % apart here, 2.2 m at 1 km east (against the 90 m the origin moved)
    p = np.array([[1000.0, 1000.0]])
    (a,), (b,) = local_to_lonlat(whole, p), local_to_lonlat(win, p)
    assert abs(a[0] - b[0]) * 90_000 < 3.0 and abs(a[1] - b[1]) * 111_000 < 0.1


def test_holes_on_the_border_and_in_corners_fill_within_their_surroundings():
    # a corner triangle once filled to -1.4e9 m, an edge column to NaN
    from psoba.dem_fill import harmonic_fill

    yy, xx = np.mgrid[0:30, 0:40].astype(float)
    plane_h = 300.0 + 2.0 * xx + 1.0 * yy
    for hole in (xx + yy < 8, xx == 0, (xx < 2) & (yy < 2) & ~((xx == 1) & (yy == 1))):
        filled = harmonic_fill(np.where(hole, 0.0, plane_h), hole)
        assert filled is not None and np.all(np.isfinite(filled))
        assert (
            plane_h[~hole].min() <= filled[hole].min()
            and filled[hole].max() <= plane_h[~hole].max()
        )
    everything = np.ones_like(plane_h, dtype=bool)
    assert harmonic_fill(plane_h, everything) is None


def test_a_hole_in_a_plane_is_filled_with_the_plane_without_a_seam(tmp_path):
    # the inverse-distance fill left a step of metres where the two edges' values met
    from psoba.dem_fill import harmonic_fill

    yy, xx = np.mgrid[0:40, 0:50].astype(float)
    plane_h = 300.0 + 0.3 * xx + 0.1 * yy
    hole = np.zeros_like(plane_h, dtype=bool)
    hole[10:17, 20:27] = True
    hole[0:3, 45:50] = True  # at the border too
    rough = np.where(hole, 0.0, plane_h)
    inner = hole.copy()
    inner[0:3, 45:50] = False
    filled = harmonic_fill(rough, hole)
    np.testing.assert_allclose(filled[inner], plane_h[inner], atol=1e-9)  # a plane stays one
    # on the border, level across it: within the heights around the hole, no step
    edge = filled[0:4, 44:50]
    assert plane_h[0:4, 44:50].min() <= edge.min() and edge.max() <= plane_h[0:4, 44:50].max()
    assert np.abs(np.diff(filled[0:4, 44:50], axis=1)).max() < 2 * 0.3  # the plane rises 0.3 a cell
    holes = [(r, c) for r in range(10, 17) for c in range(20, 27)]
    ter = load_dem(str(projected_plane_tif(tmp_path, nodata_cells=holes)))
    pts = np.random.default_rng(5).uniform([0, 0], [ter.width_m, ter.depth_m], size=(300, 2))
    np.testing.assert_allclose(ter.height(pts), plane(pts[:, 0], pts[:, 1]), atol=1e-3)


@pytest.mark.parametrize("res", [1 / 1200, 0.05])  # on the equirectangular frame, and resampled
def test_a_geographic_dem_frame_is_on_the_wgs84_datum(tmp_path, res):
    # GIS files in a national grid (OSGB36) landed 89 m off on a WGS84 DEM: the frame had
    # the WGS84 ellipsoid but no datum, so PROJ applied no datum shift into it
    from rasterio.crs import CRS
    from rasterio.warp import transform

    lon0, lat0, n = -3.25, 55.90, 60
    elev = np.full((n, n), 100.0, dtype=np.float32)
    path = write_tif(
        tmp_path / f"e{n}.tif", elev, from_origin(lon0, lat0 + n * res, res, res), "EPSG:4326"
    )
    ter = load_dem(str(path))
    frame, wgs84, osgb = CRS.from_user_input(ter.crs), CRS.from_epsg(4326), CRS.from_epsg(27700)
    e, nn = transform(wgs84, osgb, [-3.2], [55.95])
    direct = transform(osgb, frame, e, nn)
    via = transform(wgs84, frame, [-3.2], [55.95])
    assert math.dist([v[0] for v in direct], [v[0] for v in via]) < 1.0
