"""A GIS polygon's long edges follow the file's coordinates (straight in longitude and latitude
for GeoJSON, as PX4 draws a fence), not the chord between its vertices in the DEM's grid."""

import json

import numpy as np
import pytest
from geotiff import write_geotiff
from rasterio.transform import from_origin
from rasterio.warp import transform as warp_transform

from psoba.dem import load_dem, lonlat_to_local
from psoba.gis import read_prisms
from psoba.polygons import polygon_signed_distance


def wide_utm(tmp_path):
    """30 × 30 km, 100 m cells, flat, UTM 33N around 60° N 15° E."""
    (cx,), (cy,) = warp_transform("EPSG:4326", "EPSG:32633", [15.0], [60.0])
    elev = np.full((300, 300), 200.0, dtype=np.float32)
    t = from_origin(cx - 15_000.0, cy + 15_000.0, 100.0, 100.0)
    return load_dem(str(write_geotiff(tmp_path / "wide.tif", elev, t, "EPSG:32633")))


def box_geojson(path, west, south, east, north):
    ring = [[west, south], [east, south], [east, north], [west, north], [west, south]]
    feature = {
        "type": "Feature",
        "properties": {"name": "restriction"},
        "geometry": {"type": "Polygon", "coordinates": [ring]},
    }
    path.write_text(json.dumps({"type": "FeatureCollection", "features": [feature]}))
    return path


def test_a_long_edge_follows_its_latitude(tmp_path):
    """A 16.7 km edge along 59.95° N: 11 m north of it at 15° E is 11 m inside (the chord
    between its corners lies 9.5 m north of the parallel there)."""
    ter = wide_utm(tmp_path)
    (zone,) = read_prisms(
        box_geojson(tmp_path / "z.geojson", 14.85, 59.95, 15.15, 60.05), ter, "no_fly"
    )
    for lat, inside in ((59.95 + 1e-4, 11.13), (59.95 + 2e-4, 22.26), (60.05 - 1e-4, 11.13)):
        xy = lonlat_to_local(ter, np.array([[15.0, lat]]))
        d = float(polygon_signed_distance(xy, np.asarray(zone.vertices))[0])
        assert d == pytest.approx(-inside, abs=0.3)
    # cut only as much as needed: within 5 cm of the file's edges, in a few dozen pieces
    assert 8 < len(zone.vertices) < 100


def test_short_edges_keep_their_vertices(tmp_path):
    ter = wide_utm(tmp_path)
    (zone,) = read_prisms(
        box_geojson(tmp_path / "s.geojson", 14.999, 59.999, 15.0005, 60.0), ter, "no_fly"
    )
    assert len(zone.vertices) == 4  # 83 m × 111 m: each chord within 5 cm of its edge
