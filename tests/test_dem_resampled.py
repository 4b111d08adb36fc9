"""A DEM read in blocks (over the node budget) or resampled (units that are not ground metres)
is never lowered: the terrain is nowhere below the DEM's cells, so the clearance checks, which
trust the terrain, cannot pass a flight through the DEM's own ground."""

import numpy as np
import pytest
from geotiff import write_geotiff
from rasterio.transform import from_origin
from rasterio.warp import transform as warp_transform
from scipy.interpolate import RegularGridInterpolator

import psoba.dem
from psoba.dem import load_dem

N = 240


def spiky():
    """Flat 500 m, one-cell spikes up to 30 m, and a wall one cell thick and 60 m high."""
    rng = np.random.default_rng(3)
    elev = 500.0 + 30.0 * rng.random((N, N)) ** 8
    elev[120, 30:210] = 560.0
    return elev.astype(np.float32)


CASES = {  # crs, cell (its units), west, north, node budget
    "utm decimated": ("EPSG:32633", 1.0, 500_000.0, 6_650_000.0, 80 * 80),
    "geographic decimated": ("EPSG:4326", 1 / 3600, 15.0, 60.1, 80 * 80),
    "feet resampled": ("EPSG:2229", 30.0, 6_400_000.0, 1_900_000.0, None),
    "feet resampled and decimated": ("EPSG:2229", 30.0, 6_400_000.0, 1_900_000.0, 90 * 90),
    "web mercator resampled": ("EPSG:3857", 30.0, 1_600_000.0, 8_400_000.0, None),
}


@pytest.mark.parametrize("case", list(CASES))
def test_the_terrain_is_nowhere_below_the_dems_cells(tmp_path, monkeypatch, case):
    crs, cell, west, north, budget = CASES[case]
    elev = spiky()
    path = write_geotiff(tmp_path / "d.tif", elev, from_origin(west, north, cell, cell), crs)
    if budget:
        monkeypatch.setattr(psoba.dem, "MAX_DEM_NODES", budget)
    ter = load_dem(str(path))
    assert ("decimated" in ter.source) == bool(budget)
    assert ter.heights_m.max() == pytest.approx(560.0)  # the wall's top is kept
    # every cell centre, and points between them (the DEM's own bilinear surface)
    rng = np.random.default_rng(5)
    cols, rows = np.meshgrid(np.arange(N) + 0.5, np.arange(N) + 0.5)
    cols = np.concatenate([cols.ravel(), rng.uniform(0.5, N - 0.5, 20000)])
    rows = np.concatenate([rows.ravel(), rng.uniform(0.5, N - 0.5, 20000)])
    surface = RegularGridInterpolator((np.arange(N) + 0.5, np.arange(N) + 0.5), elev)
    truth = surface(np.column_stack([rows, cols]))
    x, y = warp_transform(crs, ter.crs, list(west + cols * cell), list(north - rows * cell))
    xy = np.column_stack([x, y]) - np.asarray(ter.offset_m)
    inside = ter.contains(xy)
    assert inside.mean() > 0.9
    below = truth[inside] - ter.height(xy[inside])
    assert below.max() <= 1e-3, f"{below.max():.2f} m below the DEM"


def test_a_thin_wall_keeps_its_height_when_decimated(tmp_path, monkeypatch):
    """A wall 3 cells thick and 30 m high, read in 3 × 3 blocks: its whole top stays 30 m
    (block means made it a 17 m hump)."""
    elev = np.full((300, 300), 500.0, dtype=np.float32)
    elev[149:152, 20:280] = 530.0
    path = write_geotiff(
        tmp_path / "w.tif", elev, from_origin(500_000.0, 6_650_000.0, 1.0, 1.0), "EPSG:32633"
    )
    monkeypatch.setattr(psoba.dem, "MAX_DEM_NODES", 110 * 110)
    ter = load_dem(str(path))
    assert "nodes 3 cells apart" in ter.source and "highest cell" in ter.source
    xs = 500_000.0 + np.arange(30.5, 270.0, 0.25)
    for row in (149, 150, 151):  # the wall's cell centres
        ys = np.full_like(xs, 6_650_000.0 - row - 0.5)
        local = np.column_stack([xs, ys]) - np.asarray(ter.offset_m)
        assert ter.height(local).min() >= 530.0 - 1e-6
