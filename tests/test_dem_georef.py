"""A DEM that does not say where it is: a plain image TIFF is refused (GDAL would read it as
1-unit cells, upside down), and a grid without a coordinate system says its units were taken
as metres, in the summary and in the refusal of a grid too small to be metres."""

import warnings

import numpy as np
import pytest
import rasterio

from psoba.dem import load_dem
from psoba.errors import DemError


def falling_north_to_south(n=60):
    """Rows north first, as every image: 1000 m on the first (north) row, 100 m on the last."""
    return np.repeat(np.linspace(1000.0, 100.0, n)[:, None], n, axis=1).astype(np.float32)


def test_a_tiff_without_a_geotransform_is_refused(tmp_path):
    path = tmp_path / "image.tif"
    elev = falling_north_to_south()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # rasterio's NotGeoreferencedWarning on writing
        with rasterio.open(
            path, "w", driver="GTiff", height=60, width=60, count=1, dtype="float32"
        ) as ds:
            ds.write(elev, 1)
    with pytest.raises(DemError, match=r"has no georeference \(no geotransform") as err:
        load_dem(str(path))
    assert "\n" not in str(err.value) and ".npz with 'cell_m'" in str(err.value)


def write_asc(path, xll, yll, cell, elev):
    n = elev.shape[0]
    head = f"ncols {n}\nnrows {n}\nxllcorner {xll}\nyllcorner {yll}\ncellsize {cell}\n"
    path.write_text(head + "\n".join(" ".join(f"{v:.1f}" for v in row) for row in elev) + "\n")
    return str(path)


def test_an_asc_without_prj_says_its_units_were_taken_as_metres(tmp_path):
    elev = falling_north_to_south()
    ter = load_dem(write_asc(tmp_path / "m.asc", 0.0, 0.0, 1.0, elev))
    assert "no coordinate system: its units taken as metres" in ter.source
    assert ter.height(np.array([30.0, 1.0])) < 200.0  # the south row is the low one


def test_an_asc_in_degrees_without_prj_names_the_cause(tmp_path):
    elev = falling_north_to_south()
    with pytest.raises(DemError, match="no coordinate system, so its units were taken as metres"):
        load_dem(write_asc(tmp_path / "deg.asc", -118.3, 34.0, 1 / 3600, elev))


def test_an_npz_in_metres_is_not_said_to_be_assumed(tmp_path):
    path = tmp_path / "g.npz"
    np.savez(path, elevation=falling_north_to_south(), cell_m=2.0)
    assert load_dem(str(path)).source == str(path)


def test_an_npz_with_a_crs_needs_its_place_in_it(tmp_path):
    """A crs without x0, y0 would put the grid at the CRS's false origin (UTM 16N's: in the
    Pacific off the Galápagos)."""
    path = tmp_path / "c.npz"
    np.savez(path, elevation=falling_north_to_south(), cell_m=10.0, crs="EPSG:32616")
    with pytest.raises(DemError, match="'crs' is given without the grid's place in it"):
        load_dem(str(path))


def test_an_npz_with_a_crs_and_its_corner_lies_there(tmp_path):
    from psoba.dem import local_to_lonlat

    path = tmp_path / "c.npz"
    np.savez(
        path,
        elevation=falling_north_to_south(),
        cell_m=10.0,
        crs="EPSG:32616",
        x0=740_000.0,
        y0=4_049_000.0,
    )
    ter = load_dem(str(path))
    # the south-west cell's centre, the terrain's origin, is 5 m inside the corner
    assert ter.offset_m == (740_005.0, 4_049_005.0)
    ((lon, lat),) = local_to_lonlat(ter, np.array([[0.0, 0.0]]))
    assert -84.5 < lon < -84.0 and 36.4 < lat < 36.8


def test_an_npz_cell_in_metres_stays_metres_in_a_crs_in_feet(tmp_path):
    """``cell_m`` is metres: in a CRS whose unit is the US survey foot it is 98.4 of its units,
    not 30 (a grid a third of its size)."""
    from psoba.dem import load_dem

    for crs, x0, y0 in (("EPSG:2263", 980000.0, 190000.0), ("EPSG:32618", 580000.0, 4500000.0)):
        path = tmp_path / f"{crs[5:]}.npz"
        np.savez(path, elevation=np.full((100, 100), 50.0), cell_m=30.0, crs=crs, x0=x0, y0=y0)
        t = load_dem(str(path))
        assert t.width_m == pytest.approx(2970.0, rel=1e-3) and t.dx_m == pytest.approx(
            30.0, rel=1e-3
        )
