"""A resampled DEM's terrain is raised to be never below its cells (on a slope by up to about
two cells' rise); the vehicle's pad in mission.plan is the DEM's own surface, so that the
relative altitudes a ground station flies from the real pad are the absolute ones validated."""

import json

import numpy as np
import rasterio
from geotiff import write_geotiff
from rasterio.transform import from_origin
from rasterio.warp import transform as warp_transform

from validation.cli import main

N, CELL, X0, Y0 = 200, 30.0, 1_000_000.0, 5_700_000.0  # EPSG:3857 at 45.5° N: resampled


def _slope(tmp_path):
    cols = np.arange(N)[None, :].repeat(N, axis=0)
    elev = (100.0 + 10.0 * np.clip(cols - 40, 0, 20)).astype("float32")  # 100 → 300 m, a plateau
    t = from_origin(X0, Y0, CELL, CELL)
    path = write_geotiff(tmp_path / "slope.tif", elev, t, "EPSG:3857")

    def lonlat(row, col):
        x, y = rasterio.transform.xy(t, row, col)
        lon, lat = warp_transform("EPSG:3857", "EPSG:4326", [x], [y])
        return lon[0], lat[0]

    (slon, slat), (glon, glat) = lonlat(100, 50), lonlat(100, 180)  # on the slope, on the plateau
    scene = tmp_path / "slope.toml"
    scene.write_text(
        f'name = "slope"\n[terrain]\ndem = "{path.name}"\n[mission]\n'
        f"start = {{ lat = {slat:.7f}, lon = {slon:.7f}, agl = 0.0 }}\n"
        f"goal = {{ lat = {glat:.7f}, lon = {glon:.7f}, agl = 0.0 }}\ncruise_speed = 8.0\n"
        '[airspace]\nceiling_agl = 40.0\nmin_clearance = 10.0\n[sensors]\nprofile = "ideal"\n'
    )
    return scene, elev[100, 50], elev[100, 180]


def test_the_pad_of_a_raised_terrain_is_the_dems_own(tmp_path, capsys):
    scene, start_dem, goal_dem = _slope(tmp_path)
    out = tmp_path / "o"
    args = ["--scene", str(scene), "--out", str(out), "--pop", "10", "--iterations", "5",
            "--replan", "0", "--no-recording"]  # fmt: skip
    assert main(args) in (0, 1)
    said = capsys.readouterr().out
    start = next(r for r in said.splitlines() if r.startswith("start "))
    raised = float(start.split("ground ")[1].split(" m")[0])
    assert raised > start_dem + 5.0 and "the DEM's own surface" in start  # raised on the slope
    plan = json.loads((out / "mission.plan").read_text())["mission"]
    home = plan["plannedHomePosition"][2]
    assert abs(home - start_dem) < 1.0, (home, start_dem)  # the DEM's own, not the raised one
    land = next(i for i in plan["items"] if i["command"] == 21)["params"][6]
    assert abs(home + land - goal_dem) < 1.0  # the landing on the plateau's own surface
    report = json.loads((out / "report.json").read_text())
    z0 = report["scene"]["start_m"][2]
    takeoff = next(i for i in plan["items"] if i["command"] == 22)["params"][6]
    assert home + takeoff > z0  # the take-off climbs to the absolute height flown, from lower
