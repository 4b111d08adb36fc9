"""GIS features wholly off the terrain are left out with one warning line naming them; a
polygon partly on the terrain is kept whole."""

import json

import numpy as np
from geotiff import write_geotiff

from psoba.dem import load_dem, local_to_lonlat
from psoba.gis import read_prisms


def utm_terrain(path, n=40, cell=30.0):
    from rasterio.transform import from_origin

    z = np.full((n, n), 120.0, dtype="float32")
    write_geotiff(path, z, from_origin(300000.0, 6250000.0, cell, cell), "EPSG:32756")
    return load_dem(str(path))


def ring(t, x0, y0, w):
    xy = np.array([[x0, y0], [x0 + w, y0], [x0 + w, y0 + w], [x0, y0 + w], [x0, y0]], float)
    return local_to_lonlat(t, xy).tolist()


def test_features_off_the_terrain_are_named_in_one_warning(tmp_path, capsys):
    t = utm_terrain(tmp_path / "flat.tif")  # 1170 m square
    feats = [
        ("inside", "Polygon", [ring(t, 100, 100, 50)]),
        ("edge", "Polygon", [ring(t, 1150, 500, 60)]),  # straddles the east edge: kept whole
        ("twin", "MultiPolygon", [[ring(t, 300, 300, 40)], [ring(t, 3000, 300, 40)]]),
        ("outside", "Polygon", [ring(t, 5000, 5000, 50)]),
    ]
    doc = {
        "type": "FeatureCollection",
        "features": [
            {
                "type": "Feature",
                "properties": {"name": name, "height": 10.0},
                "geometry": {"type": kind, "coordinates": coords},
            }
            for name, kind, coords in feats
        ],
    }
    path = tmp_path / "blocks.geojson"
    path.write_text(json.dumps(doc))
    prisms = read_prisms(path, t, "building")
    assert [p.name for p in prisms] == ["inside", "edge", "twin"]
    edge = prisms[1].footprint_m
    assert max(x for x, _ in edge) > t.bounds[2] + 30  # not clipped to the terrain
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1
    (line,) = err
    assert line.startswith(f"warning: {path}: left out, wholly off the terrain: ")
    assert "outside" in line and "twin (1 of its 2 parts)" in line
    assert "inside" not in line and "edge" not in line
    assert "kept 3 of its 4 polygon feature(s), as 3 polygon(s)" in line


def test_no_warning_when_everything_is_on_the_terrain(tmp_path, capsys):
    t = utm_terrain(tmp_path / "flat.tif")
    doc = {
        "type": "FeatureCollection",
        "features": [
            {
                "type": "Feature",
                "properties": {"name": "a", "height": 5.0},
                "geometry": {"type": "Polygon", "coordinates": [ring(t, 200, 200, 30)]},
            }
        ],
    }
    (tmp_path / "a.geojson").write_text(json.dumps(doc))
    assert len(read_prisms(tmp_path / "a.geojson", t, "building")) == 1
    assert capsys.readouterr().err == ""


def test_features_holding_no_polygon_are_named_in_one_warning(tmp_path, capsys):
    # a helipad as a point, a null geometry: once dropped without a word
    t = utm_terrain(tmp_path / "flat.tif")
    ((lon, lat),) = local_to_lonlat(t, np.array([[200.0, 200.0]])).tolist()
    feats = [
        {"type": "Feature", "properties": {"name": "zone"}, "geometry": {"type": "Polygon", "coordinates": [ring(t, 100, 100, 50)]}},
        {"type": "Feature", "properties": {"name": "helipad"}, "geometry": {"type": "Point", "coordinates": [lon, lat]}},
        {"type": "Feature", "properties": {"name": "broken"}, "geometry": None},
    ]  # fmt: skip
    path = tmp_path / "z.geojson"
    path.write_text(json.dumps({"type": "FeatureCollection", "features": feats}))
    assert len(read_prisms(path, t, "no_fly")) == 1
    (line,) = [v for v in capsys.readouterr().err.splitlines() if v.startswith("warning")]
    assert "left out 2 feature(s) holding no polygon (feature 1, 2: 1 with no geometry" in line
