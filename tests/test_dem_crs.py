"""What a DEM's coordinate system places where: a local (engineering) CRS is no georeference,
and a geographic DEM on a datum other than WGS84 is moved by its datum shift (PROJ's)."""

import numpy as np
import pytest
from geotiff import write_geotiff
from rasterio.transform import from_origin

from psoba.dem import load_dem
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
