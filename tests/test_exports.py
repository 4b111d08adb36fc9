"""The exports of a georeferenced run, parsed back with real parsers: json for QGroundControl's
plan, ElementTree with the KML namespace for KML, pyogrio for GeoJSON. Every coordinate must
come back within 0.5 m and every altitude within 0.1 m of what was planned or flown."""

import json
import xml.etree.ElementTree as ET

import numpy as np
import pytest
import shapely

from psoba.dem import lonlat_to_local
from validation import cli, exports

KML = {"k": "http://www.opengis.net/kml/2.2"}
JACKSBORO = {"lat": (36.45, 36.73), "lon": (-84.41, -84.08)}


@pytest.fixture(scope="module")
def real_dem(tmp_path_factory):
    """``validate --scene real_dem``, its folder, and the outcome the exports were made from."""
    seen = {}
    write = exports.write_exports

    def spy(folder, outcome):
        seen["outcome"] = outcome
        return write(folder, outcome)

    mp = pytest.MonkeyPatch()
    mp.setattr(exports, "write_exports", spy)
    d = tmp_path_factory.mktemp("real_dem")
    try:
        code = cli.main(["--scene", "real_dem", "--out", str(d), "--quiet", "--no-recording"])
    finally:
        mp.undo()
    return code, d, seen["outcome"]


def local(o, lonlat_alt):
    """Local (x, y, z) of (lon, lat, alt) rows."""
    p = np.asarray(lonlat_alt, dtype=float)
    return np.column_stack([lonlat_to_local(o.scene.terrain, p[:, :2]), p[:, 2]])


def assert_round_trip(got, want):
    got, want = np.asarray(got), np.asarray(want)
    assert got.shape == want.shape
    assert np.hypot(*(got[:, :2] - want[:, :2]).T).max() < 0.5
    assert np.abs(got[:, 2] - want[:, 2]).max() < 0.1


def test_validate_real_dem_writes_every_export(real_dem):
    code, d, o = real_dem
    assert code == 0 and o.verdict == "flyable"
    for name in exports.EXPORTS:
        assert (d / name).stat().st_size > 0, name
    assert not list(d.glob(".validate-*"))


def test_mission_plan_round_trips(real_dem):
    _, d, o = real_dem
    plan = json.loads((d / "mission.plan").read_text())
    assert (plan["fileType"], plan["version"], plan["groundStation"]) == (
        "Plan",
        1,
        "QGroundControl",
    )
    assert plan["rallyPoints"] == {"points": [], "version": 2}
    mission = plan["mission"]
    assert mission["version"] == 2 and mission["firmwareType"] == exports.AUTOPILOT_PX4
    items = mission["items"]
    assert [i["doJumpId"] for i in items] == list(range(1, len(items) + 1))
    assert all(i["type"] == "SimpleItem" and len(i["params"]) == 7 for i in items)
    # real_dem's goal is in the air: the flight ends hovering there, and so does the mission
    assert not exports.lands(o.scene)
    assert items[0]["command"] == exports.NAV_TAKEOFF
    assert items[-1]["command"] == exports.NAV_LOITER_UNLIM
    assert not [i for i in items if i["command"] == exports.NAV_LAND]
    nav = [i for i in items if i["command"] != exports.DO_CHANGE_SPEED]
    assert all(i["frame"] == exports.FRAME_RELATIVE for i in nav)  # above home
    speeds = [i["params"][1] for i in items if i["command"] == exports.DO_CHANGE_SPEED]
    assert speeds and all(1.0 <= v <= o.scene.mission.cruise_speed_mps for v in speeds)
    # the header's speeds are those flown (after a slowing replan, not the scene's)
    assert mission["cruiseSpeed"] == mission["hoverSpeed"] == max(speeds)
    assert items[1]["command"] == exports.DO_CHANGE_SPEED  # a speed before the first leg
    lat0, lon0, home = mission["plannedHomePosition"]
    m = o.scene.mission
    assert home == pytest.approx(m.start_m[2] - m.start_agl_m, abs=0.1)  # the ground at the start
    assert_round_trip(local(o, [[lon0, lat0, home]]), [[*m.start_m[:2], home]])
    rows = [[i["params"][5], i["params"][4], i["params"][6] + home] for i in nav]
    lats, lons = [r[1] for r in rows], [r[0] for r in rows]
    assert min(lats) >= JACKSBORO["lat"][0] and max(lats) <= JACKSBORO["lat"][1]
    assert min(lons) >= JACKSBORO["lon"][0] and max(lons) <= JACKSBORO["lon"][1]
    waypoints, _ = exports.route(o)
    takeoff = np.array([m.takeoff_m])
    hold = np.array([m.goal_m])  # at the goal's own altitude
    assert_round_trip(local(o, rows), np.vstack([takeoff, waypoints[1:], hold]))
    # every sample of the planned curve within the tolerance of the legs
    assert len(waypoints) < len(o.plan.curve) / 3
    legs = shapely.LineString(waypoints)
    gap = shapely.distance(legs, shapely.points(o.plan.curve))  # horizontal
    assert gap.max() <= exports.waypoint_tolerance(o.scene) + 1e-6
    # the flight restriction as an exclusion fence, clockwise, on the prism's outline
    (fence,) = plan["geoFence"]["polygons"]
    assert fence["inclusion"] is False and fence["version"] == 1
    ring = local(o, [[lo, la, 0.0] for la, lo in fence["polygon"]])[:, :2]
    assert shapely.Polygon(ring).exterior.is_ccw is False
    (tfr,) = o.scene.no_fly_prisms.prisms
    assert len(ring) == len(tfr.vertices)
    assert shapely.Polygon(ring).symmetric_difference(shapely.Polygon(tfr.vertices)).area < 1.0


def test_mission_plan_lands_only_at_a_goal_on_the_ground(real_dem):
    from dataclasses import replace

    *_, o = real_dem
    m = o.scene.mission
    ground = m.goal_m[2] - m.goal_agl_m
    # the same goal on the ground: the flight descends from landing_m to it, and so does the mission
    low = replace(m, goal_m=(*m.goal_m[:2], ground), goal_agl_m=0.0, landing_m=m.goal_m)
    on_ground = replace(o, scene=replace(o.scene, mission=low))
    assert exports.lands(on_ground.scene)
    last = exports.mission_plan(on_ground)["mission"]["items"][-1]
    assert last["command"] == exports.NAV_LAND
    home = m.start_m[2] - m.start_agl_m
    assert_round_trip(
        local(o, [[last["params"][5], last["params"][4], last["params"][6] + home]]),
        [[*m.goal_m[:2], ground]],
    )
    assert "NAV_LAND" in exports.mission_end(on_ground.scene)
    assert "holding at the goal, 30 m above the ground" in exports.mission_end(o.scene)
    # a goal 5 m up under a 10 m clearance: the flight descends to it and holds there, not lands
    held = replace(m, goal_m=(*m.goal_m[:2], ground + 5.0), goal_agl_m=5.0, landing_m=m.goal_m)
    hover = replace(o, scene=replace(o.scene, mission=held))
    assert not exports.lands(hover.scene)
    last = exports.mission_plan(hover)["mission"]["items"][-1]
    assert last["command"] == exports.NAV_LOITER_UNLIM
    assert last["params"][6] + home == pytest.approx(ground + 5.0)
    assert "holding at the goal, 5 m above the ground" in exports.mission_end(hover.scene)


def test_the_exported_line_says_how_the_mission_ends(tmp_path, capsys):
    argv = ["--scene", "real_dem", "--out", str(tmp_path), "--no-recording"]
    assert cli.main([*argv, "--pop", "10", "--iterations", "3"]) == 0
    (line,) = [r for r in capsys.readouterr().out.splitlines() if r.startswith("exported")]
    assert "mission.plan ends holding at the goal" in line and "NAV_LOITER_UNLIM" in line


def kml_lines(path):
    """{placemark name: (altitudeMode, coordinates (N, 3))} of a KML file's LineStrings."""
    root = ET.parse(path).getroot()
    assert root.tag == "{http://www.opengis.net/kml/2.2}kml"
    out = {}
    for pm in root.iterfind(".//k:Placemark", KML):
        line = pm.find("k:LineString", KML)
        if line is None:
            continue
        text = line.find("k:coordinates", KML).text.split()
        coords = [[float(v) for v in c.split(",")] for c in text]
        out[pm.find("k:name", KML).text] = (line.find("k:altitudeMode", KML).text, coords)
    return out


def test_kml_round_trips(real_dem):
    _, d, o = real_dem
    mode, coords = kml_lines(d / "plan.kml")["planned path"]
    assert mode == "absolute"
    assert_round_trip(local(o, coords), o.plan.curve)
    mode, coords = kml_lines(d / "flight.kml")["flown track"]
    assert mode == "absolute"
    assert_round_trip(local(o, coords), exports.flight_track(o))
    root = ET.parse(d / "plan.kml").getroot()
    names = {pm.find("k:name", KML).text for pm in root.iterfind(".//k:Placemark", KML)}
    assert {"start", "goal", "grain tower", "temporary flight restriction"} <= names
    for ring in root.iterfind(".//k:LinearRing/k:coordinates", KML):
        pts = ring.text.split()
        assert pts[0] == pts[-1]  # KML's rings are closed


def read_geojson(path):
    """(geometries, {field: values}) of a GeoJSON file read by GDAL through pyogrio."""
    import pyogrio

    meta, _, wkb, fields = pyogrio.raw.read(path)
    assert meta["crs"] in ("EPSG:4326", "EPSG:4979")  # WGS84 (GDAL: 3-D for a Z coordinate)
    return shapely.from_wkb(wkb), dict(zip(meta["fields"], fields, strict=True))


def test_geojson_round_trips_through_pyogrio(real_dem):
    _, d, o = real_dem
    geoms, fields = read_geojson(d / "plan.geojson")
    kinds = list(fields["kind"])
    (line,) = [g for g, k in zip(geoms, kinds, strict=True) if k == "planned path"]
    assert_round_trip(local(o, shapely.get_coordinates(line, include_z=True)), o.plan.curve)
    points = [g for g, k in zip(geoms, kinds, strict=True) if k == "waypoint"]
    got = local(o, np.vstack([shapely.get_coordinates(p, include_z=True) for p in points]))
    assert_round_trip(got, exports.route(o)[0])
    assert kinds.count("building") == 5 and kinds.count("no-fly zone") == 1
    (zone,) = [g for g, k in zip(geoms, kinds, strict=True) if k == "no-fly zone"]
    floor = fields["floor_m"][kinds.index("no-fly zone")]
    corners = local(o, shapely.get_coordinates(zone, include_z=True))
    under = o.scene.terrain.height(corners[:, :2])  # at its floor, else on the ground under it
    expected = under if floor is None or not np.isfinite(floor) else np.full(len(corners), floor)
    np.testing.assert_allclose(corners[:, 2], expected, atol=0.1)
    geoms, fields = read_geojson(d / "flight.geojson")
    (track,) = geoms
    assert fields["exit_status"][0] == "completed"
    assert_round_trip(
        local(o, shapely.get_coordinates(track, include_z=True)), exports.flight_track(o)
    )


def test_no_exports_without_a_georeference_and_none_left_stale(tmp_path):
    for name in exports.EXPORTS:
        (tmp_path / name).write_text("an earlier run's")
    argv = ["--scene", "paper", "--out", str(tmp_path), "--quiet", "--no-recording"]
    assert cli.main([*argv, "--pop", "10", "--iterations", "2", "--nodes", "6"]) in (0, 1)
    assert (tmp_path / "report.json").exists()
    assert not [n for n in exports.EXPORTS if (tmp_path / n).exists()]


def test_an_interrupted_export_leaves_nothing(tmp_path, monkeypatch, capsys):
    def interrupted(folder, outcome):
        (folder / "mission.plan").write_text("half")
        raise KeyboardInterrupt

    monkeypatch.setattr(exports, "write_exports", interrupted)
    out = tmp_path / "out"
    argv = ["--scene", "paper", "--out", str(out), "--quiet", "--no-recording"]
    assert cli.main([*argv, "--pop", "10", "--iterations", "2", "--nodes", "6"]) == 130
    assert "nothing was written" in capsys.readouterr().err
    assert not any(out.iterdir())


def test_thin_keeps_the_curve_within_tolerance():
    t = np.linspace(0, 2 * np.pi, 500)
    curve = np.column_stack([100 * np.cos(t), 100 * np.sin(t), 5 * t])
    keep = exports.thin(curve, 0.5)
    assert keep[0] == 0 and keep[-1] == len(curve) - 1 and 10 < len(keep) < 100
    legs = shapely.LineString(curve[keep])
    assert shapely.distance(legs, shapely.points(curve[:, :2])).max() <= 0.5
