"""Reading a scene from TOML (docs/design.md, "Scene files"): the schema, its checks, messages.

:func:`load_scene` reads a built-in scene or a file into a :class:`psoba.scene.Scene`. Every key is
typed, every unknown key refused, every error one :class:`SceneError` line naming the file, the key
and the fix. Heights above the ground become absolute altitudes here, and the mission's points are
checked against the terrain, the ceiling and every obstacle. A point may be given by latitude and
longitude on a georeferenced terrain, buildings and no-fly zones by a GIS file (:mod:`psoba.gis`).
"""

from __future__ import annotations

import math
import re
import tomllib
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from .dem import load_dem
from .errors import InputError, SceneError, require_toml_integers
from .gis import geographic_point, read_entry
from .mission_points import check_mission_points
from .scene import (
    GROUND_M,
    MAX_FLIGHT_S,
    RANGES,
    Airspace,
    Building,
    Mission,
    NoFlyZone,
    Range,
    Scene,
    SensorsChoice,
    Threat,
    VehicleChoice,
    Weather,
    is_number,
)
from .scene_wind import load_wind
from .terrain import Peak, Terrain, synthetic_terrain

XY = "[x, y] in metres, or { lat = …, lon = … }"
XYZ = "[x, y, height above ground] in metres, or { lat = …, lon = …, agl = … }"

BUILTIN_SCENES = ("paper", "real_dem")
_XYZ = ("x", "y", "height above ground")


def builtin_scene_path(name: str) -> Path:
    """The packaged TOML file of a built-in scene."""
    return Path(str(resources.files("psoba.scenes").joinpath(f"{name}.toml")))


class _Reader:
    """Typed access to a TOML table that records which keys were read, to reject the others."""

    def __init__(self, file: str, table: dict[str, Any], where: str) -> None:
        self.file, self.table, self.where, self.used = file, table, where, set()

    def err(self, key: str, problem: str, fix: str) -> SceneError:
        loc = f"{self.where}.{key}" if self.where else key
        return SceneError(f"{self.file}: {loc}: {problem}; {fix}")

    def has(self, key: str) -> bool:
        self.used.add(key)  # a key asked after is a known one (an unknown key's hint lists it)
        return key in self.table

    def get(self, key: str, default: Any = ...) -> Any:
        self.used.add(key)
        if key not in self.table:
            if default is ...:
                raise self.err(key, "missing", f"add the key '{key}'")
            return default
        return self.table[key]

    def _range(self, key: str) -> Range | tuple[Range, ...] | None:
        """The range of ``key`` here (RANGES, by the key's path without array indices)."""
        return RANGES.get(re.sub(r"\[\d+\]", "", self._child(key)))

    def _out_of(self, key: str, what: str, v: float, rng: Range) -> SceneError:
        why = f" ({rng.why})" if rng.why else ""
        return self.err(key, f"{what}{v:g} is outside {rng}{why}", f"give a number in {rng}")

    def number(self, key: str, default: Any = ...) -> float:
        """A number within the key's range (RANGES); ``default`` when the key is absent."""
        v = self.get(key, default)
        if v is default and default is not ...:
            return v
        if not is_number(v):
            raise self.err(key, f"{v!r} is not a finite number", "give a number")
        rng = self._range(key)
        assert isinstance(rng, Range), f"no range for {self._child(key)}"
        if not rng.holds(v):
            raise self._out_of(key, "", v, rng)
        return float(v)

    def vector(
        self, key: str, n: int, default: Any = ..., *, what: str = "", names: tuple[str, ...] = ()
    ) -> tuple[float, ...]:
        """``n`` numbers, each within its range (RANGES; ``names`` name them in messages)."""
        v = self.get(key, default)
        if v is default and default is not ...:
            return v
        if not (isinstance(v, list) and len(v) == n and all(is_number(e) for e in v)):
            raise self.err(
                key, f"{v!r} is not a list of {n} finite numbers", f"give {what or f'{n} numbers'}"
            )
        rng = self._range(key)
        if rng is not None:
            ranges = rng if isinstance(rng, tuple) else (rng,) * n
            for i, (e, r) in enumerate(zip(v, ranges, strict=True)):
                if not r.holds(e):
                    raise self._out_of(key, f"{names[i]} " if names else "", e, r)
        return tuple(float(e) for e in v)

    def point(
        self, key: str, n: int, terrain: Terrain | None, what: str, names: tuple[str, ...] = ()
    ) -> tuple[float, ...]:
        """[x, y(, agl)] in metres, or a table { lat, lon(, agl) } on a georeferenced terrain."""
        v = self.get(key)
        if isinstance(v, dict):
            return geographic_point(self, key, v, n, terrain)
        return self.vector(key, n, what=what, names=names)

    def string(self, key: str, default: Any = ...) -> str:
        v = self.get(key, default)
        if not isinstance(v, str):
            raise self.err(key, f"{v!r} is not a string", "give a quoted string")
        return v

    def sub(self, key: str, required: bool = False) -> _Reader | None:
        v = self.get(key, ... if required else None)
        if v is None:
            return None
        if not isinstance(v, dict):
            raise self.err(key, "is not a table", f"write it as [{self._child(key)}]")
        return _Reader(self.file, v, self._child(key))

    def subs(self, key: str) -> list[_Reader]:
        v = self.get(key, [])
        if not isinstance(v, list) or not all(isinstance(e, dict) for e in v):
            raise self.err(
                key, "is not an array of tables", f"write each entry as [[{self._child(key)}]]"
            )
        return [_Reader(self.file, e, f"{self._child(key)}[{i}]") for i, e in enumerate(v)]

    def _child(self, key: str) -> str:
        return f"{self.where}.{key}" if self.where else key

    def done(self) -> None:
        extra = sorted(set(self.table) - self.used)
        if extra:
            raise self.err(
                extra[0],
                "unknown key",
                f"remove it (known keys here: {', '.join(sorted(self.used))})",
            )


def _load_terrain(r: _Reader, base_dir: Path) -> Terrain:
    has_dem, has_syn = r.has("dem"), r.has("extent")
    if has_dem == has_syn:
        raise r.err(
            "dem",
            "give either 'dem' (a DEM) or 'extent' with 'peaks' (synthetic terrain)",
            "set exactly one of them",
        )
    if has_dem:
        dem = r.string("dem")
        window = r.vector("window", 4, None, what="[xmin, ymin, xmax, ymax] in metres")
        try:
            terrain = load_dem(dem, base_dir, window)
        except InputError as exc:
            raise SceneError(f"{r.file}: {r.where}.dem: {exc}") from None
        r.done()
        ext, size = RANGES["terrain.extent"], (terrain.width_m, terrain.depth_m)
        if not all(ext.holds(v) for v in size):  # as a synthetic terrain's extent
            big = max(size) > ext.high
            fix = f"a window of at most {ext.high:g}" if big else f"a DEM of at least {ext.low:g}"
            what = f"{dem}: its terrain is {size[0]:.6g} m × {size[1]:.6g} m, outside {ext} a side"
            raise r.err(
                "window" if window else "dem", f"{what} ({ext.why})", f"give {fix} m a side"
            )
        return terrain
    extent = r.vector("extent", 2, what="[width, depth] in metres", names=("width", "depth"))
    cell = r.number("cell", 1.0)
    if max(extent) / cell > 4000:
        raise r.err("cell", f"{cell} m makes a grid over 4000 nodes wide", "give a larger cell")
    if cell > min(extent):
        raise r.err(
            "cell", f"{cell} m is wider than the terrain", "give a cell ≤ its width and depth"
        )
    base = r.number("base", 0.0)
    peaks = []
    for p in r.subs("peaks"):
        c = p.point("center", 2, None, "[x, y] in metres", ("x", "y"))
        h = p.number("height")
        s = p.vector("spread", 2, what="[sx, sy] in metres", names=("sx", "sy"))
        p.done()
        peaks.append(Peak(c, h, s))
    r.done()
    terrain = synthetic_terrain(extent, cell, tuple(peaks), base)
    lo, hi = terrain.elevation_range_m
    if not (GROUND_M.holds(lo) and GROUND_M.holds(hi)):
        raise r.err(
            "peaks" if peaks else "base",
            f"the terrain spans {lo:.0f} to {hi:.0f} m, outside {GROUND_M} ({GROUND_M.why})",
            "lower the peaks or the base",
        )
    return terrain


def _off_terrain(terrain, xy, radius: float) -> bool:
    """Whether a disc of ``radius`` about ``xy`` lies wholly off the terrain (a mistyped
    centre: the restriction meant would be silently gone)."""
    xmin, ymin, xmax, ymax = terrain.bounds
    dx = max(xmin - xy[0], 0.0, xy[0] - xmax)
    dy = max(ymin - xy[1], 0.0, xy[1] - ymax)
    return math.hypot(dx, dy) > radius


def load_scene(spec: str | Path) -> Scene:
    """Load a scene: a built-in name (``paper``, ``real_dem``) or a path to a .toml file;
    SceneError, one line naming the file, the key and the fix, for what it cannot be."""
    spec = str(spec)
    if spec in BUILTIN_SCENES:
        path = builtin_scene_path(spec)
    elif spec.endswith(".toml") or "/" in spec or Path(spec).exists():
        path = Path(spec)
    else:
        raise SceneError(
            f"unknown scene {spec!r}; give a built-in scene ({', '.join(BUILTIN_SCENES)}) or a path to a .toml file"
        )
    file = str(path)
    try:
        raw = path.read_bytes()
    except FileNotFoundError:
        raise SceneError(
            f"scene file not found: {file}; give a built-in scene ({', '.join(BUILTIN_SCENES)}) or an existing .toml file"
        ) from None
    except OSError as exc:
        raise SceneError(
            f"{file}: cannot be read ({exc.strerror}); check the path and its permissions"
        ) from None
    try:
        data = tomllib.loads(raw.decode("utf-8-sig"))  # a byte-order mark is no syntax error
    except UnicodeDecodeError:
        raise SceneError(f"{file}: not a text file; a scene is a UTF-8 TOML file") from None
    except tomllib.TOMLDecodeError as exc:
        raise SceneError(f"{file}: not valid TOML ({exc}); fix the syntax") from None
    require_toml_integers(data, file, SceneError)
    r = _Reader(file, data, "")
    name = r.string("name", path.stem)
    if not name or any(ch in name for ch in "/\\\0") or name.strip() != name:
        raise r.err(
            "name", f"{name!r} cannot name output files", "use letters, digits, '-' and '_'"
        )
    description = r.string("description", "")
    if any(ord(ch) < 32 or 127 <= ord(ch) < 160 for ch in description):
        raise r.err(
            "description",
            "holds a line break or a control character (it is printed as one line)",
            "write it on one line of plain text",
        )
    terrain = _load_terrain(r.sub("terrain", required=True), path.parent)  # type: ignore[arg-type]

    air = Airspace()
    ar = r.sub("airspace")
    if ar is not None:
        air = Airspace(
            ceiling_agl_m=ar.number("ceiling_agl", math.inf),
            min_clearance_m=ar.number("min_clearance", 0.5),
        )
        ar.done()
        if air.ceiling_agl_m <= air.min_clearance_m:
            raise ar.err(
                "ceiling_agl",
                f"{air.ceiling_agl_m} m is not above min_clearance {air.min_clearance_m} m",
                "raise the ceiling",
            )

    buildings, prisms = [], []
    for b in r.subs("buildings"):
        if b.has("file"):  # footprints from a GIS file
            prisms += read_entry(b, path.parent, terrain, "building")
            continue
        c = b.point("center", 2, terrain, XY, ("x", "y"))
        s = b.vector(
            "size", 3, what="[width, depth, height] in metres", names=("width", "depth", "height")
        )
        bname = b.string("name", "")
        b.done()
        ground = (
            float(terrain.height(np.array(c))) if terrain.contains(np.array(c)[None])[0] else None
        )
        if ground is None:
            raise b.err(
                "center", f"{list(c)} is outside the terrain", "move the building onto the terrain"
            )
        buildings.append(Building(c, s, ground + s[2], bname))

    zones = []
    for z in r.subs("no_fly"):
        if z.has("file"):  # restriction areas from a GIS file
            prisms += read_entry(z, path.parent, terrain, "no_fly")
            continue
        c = z.point("center", 2, terrain, XY, ("x", "y"))
        rad = z.number("radius")
        shape = z.string("shape", "cylinder")
        if shape not in ("cylinder", "cone"):
            raise z.err(
                "shape", f"{shape!r} is not a shape of no-fly zone", "give 'cylinder' or 'cone'"
            )
        height = z.number("height", math.inf)
        if shape == "cone" and not math.isfinite(height):
            raise z.err(
                "height", "a cone needs a height", "give the cone's height above ground in metres"
            )
        zname = z.string("name", "")
        z.done()
        if _off_terrain(terrain, c, rad):
            raise z.err("center", f"{list(c)} with its {rad:g} m radius does not reach the terrain",
                        "move the zone onto the terrain")  # fmt: skip
        ground = float(terrain.height(np.array(c)))
        zones.append(NoFlyZone(c, rad, ground, ground + height, shape, zname))  # type: ignore[arg-type]

    threats = []
    for t in r.subs("threats"):
        c = t.point("center", 3, terrain, XYZ, _XYZ)
        rad = t.number("radius")
        factor = t.number("factor", 1.0)
        tname = t.string("name", "")
        t.done()
        if _off_terrain(terrain, c[:2], rad):
            raise t.err("center", f"{list(c)} with its {rad:g} m radius does not reach the terrain",
                        "move the threat onto the terrain")  # fmt: skip
        ground = float(terrain.height(np.array(c[:2])))
        threats.append(Threat((c[0], c[1], ground + c[2]), rad, factor, tname))

    wind = load_wind(r, file)
    wr, weather = r.sub("weather"), Weather()
    if wr is not None:  # the air at the take-off point
        weather = Weather(wr.number("temperature_c", 15.0))
        wr.done()

    vr, vehicle = r.sub("vehicle"), VehicleChoice()
    if vr is not None:
        model = vr.string("model") if vr.has("model") else None  # "" too: refused when flown
        vehicle = VehicleChoice(model, vr.number("payload_kg", 0.0), vr.number("battery_soc", 1.0))
        vr.done()
    sr, sensors = r.sub("sensors"), SensorsChoice()
    if sr is not None:
        sensors = SensorsChoice(sr.string("profile") if sr.has("profile") else None)
        sr.done()
    m = r.sub("mission", required=True)
    assert m is not None
    start = m.point("start", 3, terrain, XYZ, _XYZ)
    goal = m.point("goal", 3, terrain, XYZ, _XYZ)
    cruise = m.number("cruise_speed", 10.0)
    m.done()
    r.done()

    def absolute(p):
        return np.array([p[0], p[1], float(terrain.height(np.array(p[:2]))) + p[2]])

    def raised(p, agl):  # the take-off or landing point: at the minimum clearance at least
        return (float(p[0]), float(p[1]), float(p[2] + max(0.0, air.min_clearance_m - agl)))

    s_abs, g_abs = absolute(start), absolute(goal)
    scene = Scene(
        name=name,
        terrain=terrain,
        mission=Mission(
            tuple(float(v) for v in s_abs),  # type: ignore[arg-type]
            tuple(float(v) for v in g_abs),  # type: ignore[arg-type]
            start[2],
            goal[2],
            raised(s_abs, start[2]),
            raised(g_abs, goal[2]),
            cruise,
        ),
        airspace=air,
        buildings=tuple(buildings),
        no_fly=tuple(zones),
        threats=tuple(threats),
        description=description,
        path=file,
        wind=wind,
        weather=weather,
        prisms=tuple(prisms),
        vehicle=vehicle,
        sensors=sensors,
    )
    check_mission_points(file, scene, s_abs, start[2], g_abs, goal[2])
    if math.hypot(goal[0] - start[0], goal[1] - start[1]) < 1e-6:
        raise SceneError(
            f"{file}: mission.goal: it stands directly above or at the start; move the goal away from the start"
        )
    ms = scene.mission
    direct = (
        ms.takeoff_m[2]
        - ms.start_m[2]
        + math.dist(ms.takeoff_m, ms.landing_m)
        + ms.landing_m[2]
        - ms.goal_m[2]
    )
    if direct / cruise > MAX_FLIGHT_S:
        raise m.err(
            "cruise_speed",
            f"at {cruise:g} m/s the straight line from start to goal alone ({direct:.0f} m) takes "
            f"{direct / cruise:.0f} s, more than the {MAX_FLIGHT_S:.0f} s a flight may last",
            "give a faster cruise speed or a shorter mission",
        )
    return scene
