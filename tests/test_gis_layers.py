"""A GIS file of several layers (a site's GeoPackage): the first is read unless the entry's
``layer`` names another, and a layer without polygons names the layers there are."""

import numpy as np
import pytest
import shapely
from geotiff import write_geotiff
from pyogrio.raw import write
from rasterio.transform import from_origin
from rasterio.warp import transform as warp_transform

from psoba.errors import SceneError
from psoba.scene import load_scene


def site(tmp_path):
    """A flat UTM DEM around 60° N 15° E and a GeoPackage: 'masts' (a point), then 'zones'
    (a square 100 m a side in the middle)."""
    (cx,), (cy,) = warp_transform("EPSG:4326", "EPSG:32633", [15.0], [60.0])
    elev = np.full((100, 100), 300.0, dtype=np.float32)
    t = from_origin(cx - 500.0, cy + 500.0, 10.0, 10.0)
    write_geotiff(tmp_path / "flat.tif", elev, t, "EPSG:32633")
    gpkg = tmp_path / "site.gpkg"
    mast = shapely.to_wkb(shapely.Point(cx, cy))
    zone = shapely.to_wkb(shapely.box(cx - 50.0, cy - 50.0, cx + 50.0, cy + 50.0))
    for layer, geom, kind in (("masts", mast, "Point"), ("zones", zone, "Polygon")):
        write(
            gpkg,
            np.array([geom], dtype=object),
            [],
            fields=[],
            crs="EPSG:32633",
            geometry_type=kind,
            layer=layer,
            driver="GPKG",
            append=layer != "masts",
        )


def scene(tmp_path, layer_line):
    site(tmp_path)
    p = tmp_path / "s.toml"
    p.write_text(
        'name = "s"\n[terrain]\ndem = "flat.tif"\n[mission]\nstart = [100.0, 100.0, 15.0]\n'
        f'goal = [900.0, 900.0, 15.0]\n[[no_fly]]\nfile = "site.gpkg"\n{layer_line}'
    )
    return str(p)


def test_a_first_layer_without_polygons_names_the_others(tmp_path):
    with pytest.raises(SceneError) as err:
        load_scene(scene(tmp_path, ""))
    text = str(err.value)
    assert "its layer 'masts', the one read, holds no polygons" in text
    assert "'zones' (Polygon)" in text and 'set layer = "zones"' in text


def test_the_layer_key_picks_a_layer(tmp_path):
    sc = load_scene(scene(tmp_path, 'layer = "zones"\n'))
    (zone,) = sc.no_fly_prisms.prisms
    x0, y0 = zone.vertices.min(axis=0)
    x1, y1 = zone.vertices.max(axis=0)
    assert (x1 - x0, y1 - y0) == (pytest.approx(100.0), pytest.approx(100.0))


def test_an_unknown_layer_names_those_there_are(tmp_path):
    with pytest.raises(SceneError, match=r"has no layer 'zone' \(its layers: 'masts' \(Point\)"):
        load_scene(scene(tmp_path, 'layer = "zone"\n'))
