"""What a DEM's coordinate system places where: a local (engineering) CRS is no georeference,
and a geographic DEM on a datum other than WGS84 is moved by its datum shift (PROJ's)."""

import numpy as np
import pytest
from geotiff import write_geotiff
from rasterio.crs import CRS
from rasterio.transform import from_origin
from rasterio.warp import transform as warp_transform

from psoba.dem import load_dem, local_to_lonlat, lonlat_to_local
from psoba.errors import SceneError
from psoba.gis import georeferenced, place_text
from psoba.scene import load_scene

LOCAL_CS = (
    'LOCAL_CS["Arbitrary (m)",UNIT["metre",1,AUTHORITY["EPSG","9001"]],'
    'AXIS["Easting",EAST],AXIS["Northing",NORTH]]'
)


def slope(n=60):
    rows, cols = np.mgrid[0:n, 0:n]
    return (500.0 + 0.5 * cols + 0.25 * (n - 1 - rows)).astype(np.float32)


# ------------------------------------------------------------------ local CRS
def local_dem(path):
    return write_geotiff(path, slope(), from_origin(1000.0, 2000.0, 1.0, 1.0), LOCAL_CS)


def test_a_local_crs_is_read_as_metres_without_latitude_or_longitude(tmp_path):
    ter = load_dem(str(local_dem(tmp_path / "local.tif")))
    assert not georeferenced(ter)
    assert place_text(ter, (10.0, 10.0)) == ""
    assert "local" in ter.source and "without latitude or longitude" in ter.source
    assert ter.dx_m == 1.0 and ter.heights_m.shape == (60, 60)
    np.testing.assert_allclose(ter.heights_m, slope()[::-1])


def scene(tmp_path, start):
    local_dem(tmp_path / "local.tif")
    p = tmp_path / "s.toml"
    p.write_text(
        f'name = "s"\n[terrain]\ndem = "local.tif"\n[mission]\nstart = {start}\n'
        "goal = [50.0, 50.0, 20.0]\n"
    )
    return p


def test_a_scene_on_a_local_crs_loads(tmp_path):
    sc = load_scene(str(scene(tmp_path, "[5.0, 5.0, 15.0]")))
    assert not sc.terrain.crs


def test_a_latitude_on_a_local_crs_is_one_line(tmp_path):
    with pytest.raises(SceneError, match="with a local one"):
        load_scene(str(scene(tmp_path, "{ lat = 60.0, lon = 10.0, agl = 15.0 }")))


# ------------------------------------------------------------------ datums other than WGS84
STEP, N = 0.0005, 120
TOKYO, OSGB = (139.66, 35.66), (-2.05, 53.96)  # the DEMs' south-west corners


def plane(corner, lon, lat):
    """The test DEM's height at its own (datum's) degrees: a plane, so interpolation is exact."""
    return 400.0 + 20000.0 * (lon - corner[0]) + 5000.0 * (lat - corner[1])


def datum_dem(path, crs, corner):
    rows, cols = np.mgrid[0:N, 0:N]
    lon = corner[0] + (cols + 0.5) * STEP
    lat = corner[1] + (N - rows - 0.5) * STEP
    elev = plane(corner, lon, lat).astype(np.float64)
    t = from_origin(corner[0], corner[1] + N * STEP, STEP, STEP)
    return str(write_geotiff(path, elev, t, crs))


@pytest.mark.parametrize(
    ("crs", "corner", "window"),
    [
        ("EPSG:4301", TOKYO, None),
        ("EPSG:4301", TOKYO, [300.0, 400.0, 4000.0, 5000.0]),
        ("EPSG:4277", OSGB, None),
        ("EPSG:4267", (-100.05, 39.96), None),
    ],
)
def test_a_geographic_dem_on_another_datum_is_shifted_to_wgs84(tmp_path, crs, corner, window):
    """Tokyo (EPSG:4301: 463 m), OSGB36 (EPSG:4277: 100 m), NAD27 (EPSG:4267: 35 m): a WGS84
    point gets the height the DEM holds where PROJ puts that point in the DEM's datum, and
    back."""
    ter = load_dem(datum_dem(tmp_path / "d.tif", crs, corner), window_m=window)
    lon84 = corner[0] + np.array([0.015, 0.02, 0.03])
    lat84 = corner[1] + np.array([0.01, 0.02, 0.03])
    lon_d, lat_d = warp_transform("EPSG:4326", crs, list(lon84), list(lat84))
    assert max(abs(lon_d[0] - lon84[0]), abs(lat_d[0] - lat84[0])) > 2e-4  # shifted
    xy = lonlat_to_local(ter, np.column_stack([lon84, lat84]))
    got = np.array([ter.height(p) for p in xy])
    np.testing.assert_allclose(got, plane(corner, np.array(lon_d), np.array(lat_d)), atol=0.05)
    back = local_to_lonlat(ter, xy)
    np.testing.assert_allclose(back, np.column_stack([lon84, lat84]), atol=1e-9)


def test_a_wgs84_dem_keeps_its_frame(tmp_path):
    """The frame of a WGS84 DEM is the equirectangular projection it always was, on the WGS84
    datum (not on a datum of its own with WGS84's ellipsoid, into which PROJ shifts nothing)."""
    ter = load_dem(datum_dem(tmp_path / "w.tif", "EPSG:4326", TOKYO))
    assert "+proj=eqc" in CRS.from_wkt(ter.crs).to_proj4()
    assert 'DATUM["WGS_1984"' in ter.crs and 'AUTHORITY["EPSG","6326"]' in ter.crs


def test_longitudes_in_grads_are_refused(tmp_path):
    from psoba.errors import DemError

    with pytest.raises(DemError, match="in grad, not degrees"):
        load_dem(datum_dem(tmp_path / "g.tif", "EPSG:4807", (0.5, 48.0)))
