"""The validated mission for ground stations and maps: QGroundControl, KML, GeoJSON.

Written by ``validate`` beside the report, staged with the run's other outputs, and only when the
scene's terrain is georeferenced (a DEM with a coordinate system; ``docs/design.md``, "Exports"):

    mission.plan    QGroundControl's plan (JSON, its published "Plan File Format"), only for a
                    flyable verdict: take-off, a speed item, the waypoints with a speed item
                    wherever the flown speed changes, and the end that was flown: a landing
                    at a goal on the ground, a hold at a goal in the air; as exclusion geofences the
                    no-fly zones a fence without heights can state (``exports_geometry``).
                    Altitudes are relative to the home position, the ground under
                    the start (MAV_FRAME_GLOBAL_RELATIVE_ALT, frame 3)
    plan.kml        Google Earth: the planned path, its waypoints, start and goal, buildings
                    (extruded to their roofs) and no-fly zones; absolute altitudes
    flight.kml      Google Earth: the flown track (when the plan was flown); absolute altitudes
    plan.geojson, flight.geojson   the same as GeoJSON (RFC 7946: WGS84 longitude, latitude),
                    the third coordinate the absolute altitude

Absolute altitudes are the terrain's: metres above the DEM's vertical datum (mean sea level for
the built-in DEM), what KML's ``absolute`` means; they are not heights above the WGS84 ellipsoid.
Longitudes are within ±180°; GeoJSON lines and polygons across the antimeridian are cut there.

The waypoints are the planned curve thinned by Douglas–Peucker in 3-D: every sample of the curve
lies within ``waypoint_tolerance`` of the straight legs between them.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from psoba.dem import local_to_lonlat, lonlat_to_local
from psoba.gis import georeferenced

from .exports_geometry import (
    crosses_antimeridian,
    fence_note,
    fence_zones,
    geofence,
    split_line,
    split_rings,
)
from .pipeline import Outcome, lands_on_ground

EXPORTS = ("mission.plan", "plan.kml", "flight.kml", "plan.geojson", "flight.geojson")
# QGroundControl and MAVLink constants (MAV_CMD, MAV_FRAME, MAV_AUTOPILOT, MAV_TYPE)
NAV_WAYPOINT, NAV_LOITER_UNLIM, NAV_LAND, NAV_TAKEOFF, DO_CHANGE_SPEED = 16, 17, 21, 22, 178
FRAME_GLOBAL, FRAME_MISSION, FRAME_RELATIVE = 0, 2, 3
AUTOPILOT_PX4, TYPE_QUADROTOR = 12, 2
SPEED_STEP_MPS = 1.0  # speed items are rounded to this, and written when the speed changes by it
TRACK_HZ = 5.0  # the flown track's samples per second in flight.kml and flight.geojson


# ------------------------------------------------------------------ geometry
def waypoint_tolerance(scene) -> float:
    """Metres the straight legs may leave the planned curve: a quarter of the minimum
    clearance, within 0.1–1 m."""
    return float(np.clip(0.25 * scene.airspace.min_clearance_m, 0.1, 1.0))


def thin(curve: np.ndarray, tolerance: float) -> np.ndarray:
    """Indices of the points of ``curve`` (N, 3) that Douglas–Peucker keeps: every point lies
    within ``tolerance`` of the polyline through the kept ones; the ends are kept."""
    c = np.asarray(curve, dtype=float)
    keep = np.zeros(len(c), dtype=bool)
    keep[[0, -1]] = True
    stack = [(0, len(c) - 1)]
    while stack:
        i, j = stack.pop()
        if j - i < 2:
            continue
        a, b = c[i], c[j]
        ab = b - a
        w = c[i + 1 : j] - a
        t = np.clip(w @ ab / max(float(ab @ ab), 1e-12), 0.0, 1.0)
        d = np.linalg.norm(w - t[:, None] * ab, axis=1)
        k = int(np.argmax(d))
        if d[k] > tolerance:
            keep[i + 1 + k] = True
            stack += [(i, i + 1 + k), (i + 1 + k, j)]
    return np.flatnonzero(keep)


def track_indices(n: int, log_hz: float) -> np.ndarray:
    """Indices of a log of ``n`` samples at ``log_hz`` written as the flown track (``TRACK_HZ``,
    the last sample always)."""
    step = max(1, round(log_hz / TRACK_HZ))
    return np.unique(np.append(np.arange(0, n, step), n - 1))


def _lonlat(terrain, xyz) -> list[list[float]]:
    p = np.atleast_2d(np.asarray(xyz, dtype=float))
    ll = local_to_lonlat(terrain, p[:, :2])
    return [[float(lo), float(la), float(z)] for (lo, la), z in zip(ll, p[:, 2], strict=True)]


def _zones(sc):
    """(name, rings (local, anticlockwise outer), floor, top, circle or None) of each no-fly zone."""
    return [(f.name, f.rings, f.floor_m, f.top_m, f.zone) for f in fence_zones(sc)]


def _blocks(sc):
    """(name, rings, roof) of each building."""
    out = []
    for b in sc.buildings:
        (cx, cy), (w, d, _) = b.center_m, b.size_m
        r = np.array([[cx - w / 2, cy - d / 2], [cx + w / 2, cy - d / 2], [cx + w / 2, cy + d / 2]])
        out.append((b.name, [np.vstack([r, [cx - w / 2, cy + d / 2]])], b.roof_m))
    out += [(pr.name, list(pr.rings), pr.top_m) for pr in sc.building_prisms.prisms]
    return out


def _wound(ring: np.ndarray, clockwise: bool) -> np.ndarray:
    x, y = ring[:, 0], ring[:, 1]
    area2 = float(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1)))
    return ring[::-1] if (area2 < 0) != clockwise else ring


# ------------------------------------------------------------------ the route
def route(o: Outcome):
    """The mission's waypoints (K, 3, absolute local) and their arc length along the flown
    reference (K,): the thinned planned curve, from the take-off point to the landing point."""
    sc, curve = o.scene, o.plan.curve
    idx = thin(curve, waypoint_tolerance(sc))
    s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(curve, axis=0), axis=1))])
    m = sc.mission
    climb = math.dist(m.start_m, curve[0])  # the vertical take-off leg before the curve
    return curve[idx], s[idx] + climb


def leg_speeds(o: Outcome, s_wp: np.ndarray) -> np.ndarray:
    """The flown reference's speed at the middle of each leg (K−1,), m/s, at least 1 m/s."""
    ref = o.reference
    speed = np.linalg.norm(ref.vel, axis=1)
    mid = 0.5 * (s_wp[:-1] + s_wp[1:])
    v = np.interp(mid, ref.s, speed)
    return np.clip(v, 1.0, ref.limits.cruise_mps)


# ------------------------------------------------------------------ mission.plan
def _item(seq, command, frame, params) -> dict:
    return {
        "autoContinue": True,
        "command": command,
        "doJumpId": seq,
        "frame": frame,
        "params": params,
        "type": "SimpleItem",
    }


def _ground(t, p) -> float:
    return float(t.ground_height(np.array([p[:2]], dtype=float))[0])


def lands(scene) -> bool:
    """Whether the flight ends with a landing: a goal on the ground (less than
    ``ON_GROUND_M`` above it) under its landing point, as the simulator flies it. A goal in the
    air is held, also one under the minimum clearance, which the flight descends to and holds."""
    m = scene.mission
    return tuple(m.landing_m) != tuple(m.goal_m) and lands_on_ground(scene)


def mission_end(scene) -> str:
    """How mission.plan ends, for the ``exported`` line."""
    m = scene.mission
    if lands(scene):
        return "ends landing at the goal (NAV_LAND), as flown"
    return (
        f"ends holding at the goal, {m.goal_agl_m:g} m above the ground (NAV_LOITER_UNLIM), "
        "as flown; no landing was flown or checked"
    )


def mission_plan(o: Outcome) -> dict:
    """The QGroundControl plan of a flown outcome (see the module docstring)."""
    sc, m, t = o.scene, o.scene.mission, o.scene.terrain
    # the pad's height: the DEM's own surface where the terrain is raised above it (a resampled
    # DEM), so that the relative altitudes put the vehicle at the absolute ones flown
    home_alt = m.start_m[2] - m.start_agl_m if t.ground is None else _ground(t, m.start_m)
    home = _lonlat(t, m.start_m)[0]
    wps, s_wp = route(o)
    speeds = np.round(leg_speeds(o, s_wp) / SPEED_STEP_MPS) * SPEED_STEP_MPS
    ll = _lonlat(t, wps)
    items = []

    def add(command, frame, params):
        items.append(_item(len(items) + 1, command, frame, params))

    # take-off straight up to the first waypoint's height (yaw None: QGC's NaN, unchanged)
    add(NAV_TAKEOFF, FRAME_RELATIVE, [0, 0, 0, None, home[1], home[0], wps[0][2] - home_alt])
    current = None
    for k in range(1, len(wps)):
        if current is None or abs(speeds[k - 1] - current) >= SPEED_STEP_MPS / 2:
            current = float(speeds[k - 1])
            add(DO_CHANGE_SPEED, FRAME_MISSION, [1, current, -1, 0, 0, 0, 0])
        lon, lat, z = ll[k]
        add(NAV_WAYPOINT, FRAME_RELATIVE, [0, 0, 0, None, lat, lon, z - home_alt])
    ((glon, glat, gz),) = _lonlat(t, m.goal_m)
    if lands(sc):  # the flight's landing leg, down to the ground under the goal
        land = gz - m.goal_agl_m if t.ground is None else _ground(t, m.goal_m)
        add(NAV_LAND, FRAME_RELATIVE, [0, 0, 0, None, glat, glon, land - home_alt])
    else:  # the flight ends hovering at the goal (down to it from the route's last waypoint)
        add(NAV_LOITER_UNLIM, FRAME_RELATIVE, [0, 0, 0, None, glat, glon, gz - home_alt])
    cruise = float(speeds.max()) if len(speeds) else m.cruise_speed_mps  # as flown (replans)
    return {
        "fileType": "Plan",
        "version": 1,
        "groundStation": "QGroundControl",
        "mission": {
            "cruiseSpeed": cruise,
            "hoverSpeed": cruise,
            "firmwareType": AUTOPILOT_PX4,
            "vehicleType": TYPE_QUADROTOR,
            "plannedHomePosition": [home[1], home[0], home_alt],
            "items": items,
            "version": 2,
        },
        "geoFence": geofence(fence_zones(sc), t, _lonlat, _wound),
        "rallyPoints": {"points": [], "version": 2},
    }


# ------------------------------------------------------------------ KML
def _kml_plan(o: Outcome, path: Path) -> None:
    import simplekml

    sc, t = o.scene, o.scene.terrain
    absolute = simplekml.AltitudeMode.absolute
    kml = simplekml.Kml(name=f"{sc.name}: {o.algorithm} plan, seed {o.seed}")
    kml.document.description = f"verdict {o.verdict}; altitudes absolute (the DEM's datum)"
    line = kml.newlinestring(name="planned path", coords=_lonlat(t, o.plan.curve))
    line.altitudemode = absolute
    line.style.linestyle.color = simplekml.Color.red
    line.style.linestyle.width = 3
    folder = kml.newfolder(name="waypoints")
    for k, c in enumerate(_lonlat(t, route(o)[0])):
        pt = folder.newpoint(name=f"WP {k}", coords=[c])
        pt.altitudemode = absolute
    m = sc.mission
    for name, p in (("start", m.start_m), ("goal", m.goal_m)):
        pt = kml.newpoint(name=name, coords=_lonlat(t, p))
        pt.altitudemode = absolute

    def rings_ll(rings, z):
        return [
            _lonlat(t, np.column_stack([np.vstack([r, r[:1]]), np.full(len(r) + 1, z)]))
            for r in rings
        ]

    for name, rings, roof in _blocks(sc):
        rr = rings_ll(rings, roof)
        pol = kml.newpolygon(name=name or "building", outerboundaryis=rr[0], innerboundaryis=rr[1:])
        pol.altitudemode, pol.extrude = absolute, 1
        pol.style.polystyle.color = simplekml.Color.changealphaint(200, simplekml.Color.sienna)
    for fz in fence_zones(sc):
        rr = rings_ll(fz.rings, 0.0)
        pol = kml.newpolygon(
            name=fz.name or "no-fly zone", outerboundaryis=rr[0], innerboundaryis=rr[1:]
        )
        pol.altitudemode = simplekml.AltitudeMode.clamptoground
        why = fz.left_out()
        pol.description = (
            f"no-fly zone from {_height(fz.floor_m, 'the ground')} to "
            f"{_height(fz.top_m, 'unbounded')}"
            + (f"; not in mission.plan's geofence ({why}: a fence has no heights)" if why else "")
        )
        pol.style.polystyle.color = simplekml.Color.changealphaint(90, simplekml.Color.red)
    kml.save(str(path))


def _height(z: float, none: str) -> str:
    return f"{z:.1f} m" if math.isfinite(z) else none


def _kml_flight(o: Outcome, path: Path) -> None:
    import simplekml

    log, t = o.log, o.scene.terrain
    kml = simplekml.Kml(name=f"{o.scene.name}: flight, seed {o.seed}")
    kml.document.description = f"{log.status.value}: {log.message}; verdict {o.verdict}"
    line = kml.newlinestring(name="flown track", coords=_lonlat(t, flight_track(o)))
    line.altitudemode = simplekml.AltitudeMode.absolute
    line.style.linestyle.color = simplekml.Color.blue
    line.style.linestyle.width = 3
    kml.save(str(path))


def _log_step(log) -> int:
    """Physics steps between logged samples."""
    if len(log.t) < 2:
        return 1
    return max(1, round(float(log.t[1] - log.t[0]) * log.rate_hz))


def flight_track(o: Outcome) -> np.ndarray:
    """The flown positions (K, 3) written to flight.kml and flight.geojson."""
    log = o.log
    return log.pos[track_indices(len(log.t), log.rate_hz / _log_step(log))]


# ------------------------------------------------------------------ GeoJSON
def _feature(geometry: dict, **properties) -> dict:
    return {"type": "Feature", "properties": properties, "geometry": geometry}


def _geo(coords):
    """Coordinates rounded to 1e-8° (about 1 mm) and altitudes to 1 mm."""
    c = np.asarray(coords, dtype=float).reshape(-1, 3)
    return np.column_stack([np.round(c[:, :2], 8), np.round(c[:, 2], 3)]).tolist()


def _line(coords) -> dict:
    """A LineString, or a MultiLineString of its parts when it crosses the antimeridian."""
    parts = split_line(coords)
    if len(parts) == 1:
        return {"type": "LineString", "coordinates": _geo(coords)}
    return {"type": "MultiLineString", "coordinates": [_geo(p) for p in parts]}


def _collection(name: str, features: list) -> dict:
    return {"type": "FeatureCollection", "name": name, "features": features}


def _geojson_plan(o: Outcome) -> dict:
    sc, t, m = o.scene, o.scene.terrain, o.scene.mission
    feats = [
        _feature(
            _line(_lonlat(t, o.plan.curve)),
            kind="planned path",
            algorithm=o.algorithm,
            seed=o.seed,
            verdict=o.verdict,
            length_m=o.plan.length_m,
        )
    ]
    ground = t.height(route(o)[0][:, :2])
    for k, (c, g) in enumerate(zip(_lonlat(t, route(o)[0]), ground, strict=True)):
        feats.append(
            _feature(
                {"type": "Point", "coordinates": _geo([c])[0]},
                kind="waypoint",
                index=k,
                agl_m=round(c[2] - float(g), 3),
            )
        )
    for name, p in (("start", m.start_m), ("goal", m.goal_m)):
        feats.append(_feature({"type": "Point", "coordinates": _geo(_lonlat(t, p))[0]}, kind=name))

    def poly(rings, z):
        """A polygon at the absolute height z, or (z None) draped on the terrain under each
        vertex; a MultiPolygon of its parts when it crosses the antimeridian."""

        def ring(xy):
            xy = np.vstack([xy, xy[:1]])
            zs = t.height(xy) if z is None else np.full(len(xy), z)
            return _lonlat(t, np.column_stack([xy, zs]))

        ll = [ring(_wound(rings[0], False)), *(ring(_wound(h, True)) for h in rings[1:])]
        if not crosses_antimeridian(ll):
            return {"type": "Polygon", "coordinates": [_geo(r) for r in ll]}
        parts = []
        for part in split_rings([np.array(r)[:-1] for r in ll]):
            wound = [_wound(r, k > 0) for k, r in enumerate(part)]  # wound, then sampled
            closed = [np.vstack([r, r[:1]]) for r in wound]
            if z is None:
                zs = [t.height(lonlat_to_local(t, r)) for r in closed]
            else:
                zs = [np.full(len(r), z) for r in closed]
            parts.append([_geo(np.column_stack([r, h])) for r, h in zip(closed, zs, strict=True)])
        return {"type": "MultiPolygon", "coordinates": parts}

    for name, rings, roof in _blocks(sc):
        feats.append(_feature(poly(rings, roof), kind="building", name=name, top_m=roof))
    for fz in fence_zones(sc):
        floor, top = fz.floor_m, fz.top_m
        feats.append(
            _feature(
                poly(fz.rings, floor if math.isfinite(floor) else None),  # its floor, or the ground
                kind="no-fly zone",
                name=fz.name,
                floor_m=floor if math.isfinite(floor) else None,
                top_m=top if math.isfinite(top) else None,
                in_geofence=not fz.left_out(),
            )
        )
    return _collection(f"{sc.name} plan", feats)


def _geojson_flight(o: Outcome) -> dict:
    log = o.log
    feat = _feature(
        _line(_lonlat(o.scene.terrain, flight_track(o))),
        kind="flown track",
        exit_status=log.status.value,
        duration_s=log.duration_s,
        verdict=o.verdict,
    )
    return _collection(f"{o.scene.name} flight", [feat])


# ------------------------------------------------------------------ all of them
def write_exports(folder: Path, o: Outcome) -> list[Path]:
    """Write the exports of ``o`` into ``folder`` (the run's staging folder) and return their
    paths: none on a scene without a georeference; ``mission.plan`` for a flyable verdict,
    ``flight.*`` for a flown plan."""
    if not georeferenced(o.scene.terrain):
        return []
    folder = Path(folder)
    out = []

    def text(name, doc):
        p = folder / name
        p.write_text(json.dumps(doc, indent=1, allow_nan=False) + "\n", encoding="utf-8")
        out.append(p)

    if o.verdict == "flyable":
        text("mission.plan", mission_plan(o))
    _kml_plan(o, folder / "plan.kml")
    out.append(folder / "plan.kml")
    text("plan.geojson", _geojson_plan(o))
    if o.log is not None and len(o.log.t):
        _kml_flight(o, folder / "flight.kml")
        out.append(folder / "flight.kml")
        text("flight.geojson", _geojson_flight(o))
    return out


def export_note(o: Outcome) -> str:
    """What the written exports leave out, one line for the run's summary ("" when nothing):
    the no-fly zones mission.plan's geofence cannot state (``exports_geometry``)."""
    if o.verdict != "flyable" or not georeferenced(o.scene.terrain):
        return ""
    return fence_note(fence_zones(o.scene))


def remove_stale_exports(folder: Path, written: list[Path]) -> None:
    """Remove from ``folder`` the exports an earlier run left there that this run did not write
    (an old mission.plan beside a new unflyable report would be taken for this run's)."""
    keep = {p.name for p in written}
    for name in EXPORTS:
        if name not in keep:
            (Path(folder) / name).unlink(missing_ok=True)
