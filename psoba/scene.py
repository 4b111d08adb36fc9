"""Scenes: terrain, mission, airspace and obstacles, loaded from TOML into frozen dataclasses.

A scene is data (``../shared/DESIGN.md``, "Scenes"). Every coordinate is local ENU metres with
the origin at the south-west corner of the scene's terrain; every height given in a scene file is
above the ground under it (``agl``), and is turned into an absolute altitude here, once.

Obstacles and their geometry (all vectorised over points of shape (N, 3)):
    - a building is a box standing on the ground: footprint ``center ± size/2`` (axis-aligned),
      roof at the terrain height under its centre plus its height;
    - a no-fly zone is a vertical cylinder from the ground up to ``height`` above the ground at
      its centre (unbounded by default), or a cone (the paper's "spikes") whose radius shrinks
      linearly from ``radius`` on the ground to 0 at ``height``;
    - a threat source (paper Eq. 4) is a point ``center`` (its third coordinate above the ground)
      with a radius inside which the vehicle must not go and a threat factor ``T`` that weighs
      the ``T/d`` cost the planner pays at distance d.

``depth`` functions return how far inside an obstacle each point is (metres, 0 outside): a
graded measure the planner's penalties are proportional to.
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any, Literal

import numpy as np

from .dem import load_dem
from .errors import InputError, SceneError
from .terrain import Peak, Terrain, synthetic_terrain


# ------------------------------------------------------------------ obstacles
@dataclass(frozen=True)
class Building:
    """A box standing on the ground. ``size_m`` = (width east, depth north, height)."""

    center_m: tuple[float, float]
    size_m: tuple[float, float, float]
    roof_m: float  # absolute altitude of the roof
    name: str = ""


@dataclass(frozen=True)
class NoFlyZone:
    """A vertical cylinder or cone standing on the ground (``top_m`` absolute, inf = unbounded)."""

    center_m: tuple[float, float]
    radius_m: float
    base_m: float
    top_m: float
    shape: Literal["cylinder", "cone"] = "cylinder"
    name: str = ""


@dataclass(frozen=True)
class Threat:
    """A point threat source at ``center_m`` (absolute), no-go ``radius_m``, factor ``factor``."""

    center_m: tuple[float, float, float]
    radius_m: float
    factor: float
    name: str = ""


@dataclass(frozen=True)
class Gust:
    """A (1 − cos) gust: rises over ``rise_s`` from ``start_s``, holds ``hold_s``, falls over ``rise_s``."""

    start_s: float
    rise_s: float
    hold_s: float
    magnitude_mps: float
    direction: tuple[float, float, float] = (1.0, 0.0, 0.0)  # ENU, normalised when used


@dataclass(frozen=True)
class Wind:
    """Weather for the flight: steady wind (ENU, m/s), Milspec turbulence, gusts."""

    steady_mps: tuple[float, float, float] = (0.0, 0.0, 0.0)
    turbulence: int = 0  # Milspec severity 0 (none) … 7
    turbulence_wind_mps: float = 0.0  # wind speed at 20 ft above ground that scales it
    gusts: tuple[Gust, ...] = ()

    def __post_init__(self) -> None:
        if (
            isinstance(self.turbulence, bool)
            or not isinstance(self.turbulence, int)
            or not 0 <= self.turbulence <= 7
        ):
            raise InputError(
                f"turbulence severity {self.turbulence!r} is not a Milspec severity; give a whole number 0–7"
            )
        if not (math.isfinite(self.turbulence_wind_mps) and 0 <= self.turbulence_wind_mps <= 60):
            raise InputError(
                f"turbulence wind {self.turbulence_wind_mps!r} m/s must be within 0–60 m/s"
            )
        if not all(math.isfinite(v) and abs(v) <= 60 for v in self.steady_mps):
            raise InputError(
                f"steady wind {list(self.steady_mps)} m/s must be finite and within ±60 m/s per axis"
            )
        for g in self.gusts:
            if not (
                g.start_s >= 0 and g.rise_s > 0 and g.hold_s >= 0 and 0 <= g.magnitude_mps <= 60
            ):
                raise InputError(
                    f"gust {g} needs start ≥ 0 s, rise > 0 s, hold ≥ 0 s and a magnitude within 0–60 m/s"
                )
            if math.hypot(*g.direction) == 0:
                raise InputError("a gust's direction must not be the zero vector")

    @property
    def calm(self) -> bool:
        return not any(self.steady_mps) and self.turbulence == 0 and not self.gusts


@dataclass(frozen=True)
class Mission:
    """Start and goal as absolute ENU points, with the heights above ground they were given as.

    ``takeoff_m`` and ``landing_m`` are where the planned path begins and ends: directly above the
    start and the goal, at the minimum clearance when they are lower than that (a drone on the
    ground takes off vertically to a safe height before it flies the plan, and descends
    vertically at the end), otherwise the start and goal themselves.
    """

    start_m: tuple[float, float, float]
    goal_m: tuple[float, float, float]
    start_agl_m: float
    goal_agl_m: float
    takeoff_m: tuple[float, float, float] = (0.0, 0.0, 0.0)
    landing_m: tuple[float, float, float] = (0.0, 0.0, 0.0)
    cruise_speed_mps: float = 10.0


@dataclass(frozen=True)
class Airspace:
    """Where the vehicle may fly: between ``min_clearance_m`` and ``ceiling_agl_m`` above ground.

    ``min_clearance_m`` is the paper's minimum safe distance from the surface (d_min, 0.5 in the
    paper's scene); ``ceiling_agl_m`` its maximum altitude (inf when the scene sets none).
    """

    ceiling_agl_m: float = math.inf
    min_clearance_m: float = 0.5


@dataclass(frozen=True, eq=False)
class Scene:
    """A planning and flight scene. Build it with :func:`load_scene`."""

    name: str
    terrain: Terrain
    mission: Mission
    airspace: Airspace
    buildings: tuple[Building, ...] = ()
    no_fly: tuple[NoFlyZone, ...] = ()
    threats: tuple[Threat, ...] = ()
    description: str = ""
    path: str = ""
    wind: Wind = Wind()

    def __post_init__(self) -> None:
        radii = np.array([t.radius_m for t in self.threats], dtype=float)
        factors = np.array([t.factor for t in self.threats], dtype=float)
        radii.setflags(write=False)
        factors.setflags(write=False)
        object.__setattr__(self, "_threat_radii", radii)
        object.__setattr__(self, "_threat_factors", factors)

    # -------------------------------------------------------------- geometry
    def building_depth(self, xyz: np.ndarray) -> np.ndarray:
        """(...) metres inside the deepest building (distance to leave it by a wall or the roof)."""
        p = np.asarray(xyz, dtype=np.float64)
        x, y, z = p[..., 0], p[..., 1], p[..., 2]
        out = np.zeros(p.shape[:-1])
        # One obstacle at a time (scenes have few), and the depth only where the cheap footprint
        # test says a point can be inside: the cost function's hot path.
        for b in self.buildings:
            (cx, cy), (w, d, _) = b.center_m, b.size_m
            ax = 0.5 * w - np.abs(x - cx)
            inside = ax > 0
            inside &= z < b.roof_m
            if not inside.any():
                continue
            ay = 0.5 * d - np.abs(y[inside] - cy)
            depth = np.minimum(np.minimum(ax[inside], ay), b.roof_m - z[inside])
            out[inside] = np.maximum(out[inside], depth)
        return out

    def no_fly_depth(self, xyz: np.ndarray) -> np.ndarray:
        """(...) metres inside the deepest no-fly zone (horizontally, or below its top)."""
        p = np.asarray(xyz, dtype=np.float64)
        x, y, z = p[..., 0], p[..., 1], p[..., 2]
        out = np.zeros(p.shape[:-1])
        for zone in self.no_fly:
            cx, cy = zone.center_m
            r = zone.radius_m
            near = np.abs(x - cx) < r
            near &= np.abs(y - cy) < r
            near &= z < zone.top_m
            if not near.any():
                continue
            xn, yn, zn = x[near], y[near], z[near]
            dh = np.hypot(xn - cx, yn - cy)
            if zone.shape == "cone":
                frac = np.clip((zn - zone.base_m) / (zone.top_m - zone.base_m), 0.0, 1.0)
                depth = r * (1.0 - frac) - dh
            else:
                depth = r - dh
            if math.isfinite(zone.top_m):
                np.minimum(depth, zone.top_m - zn, out=depth)
            out[near] = np.maximum(out[near], depth)
        return out

    def threat_distances(self, xyz: np.ndarray) -> list[np.ndarray]:
        """Distance in metres from points (..., 3) to each threat source: K arrays (...)."""
        p = np.asarray(xyz, dtype=np.float64)
        out = []
        for t in self.threats:
            cx, cy, cz = t.center_m
            out.append(
                np.sqrt((p[..., 0] - cx) ** 2 + (p[..., 1] - cy) ** 2 + (p[..., 2] - cz) ** 2)
            )
        return out

    def threat_distance(self, xyz: np.ndarray) -> np.ndarray:
        """(..., K) distance in metres from each point to each of the K threat sources."""
        p = np.asarray(xyz, dtype=np.float64)
        d = self.threat_distances(p)
        return np.stack(d, axis=-1) if d else np.empty((*p.shape[:-1], 0))

    def threat_depth(self, xyz: np.ndarray, distance: list[np.ndarray] | None = None) -> np.ndarray:
        """(...) metres inside the deepest threat radius (``distance``: precomputed threat_distances)."""
        p = np.asarray(xyz, dtype=np.float64)
        if not self.threats:
            return np.zeros(p.shape[:-1])
        dist = self.threat_distances(p) if distance is None else distance
        # an elementwise maximum over the few threats: a reduction along a short trailing axis
        # is the slowest way NumPy has to do it (same result)
        out = np.zeros(p.shape[:-1])
        for d, r in zip(dist, self.threat_radii, strict=True):
            np.maximum(out, r - d, out=out)
        return out

    @property
    def threat_factors(self) -> np.ndarray:
        """(K,) threat factors T_k."""
        return self._threat_factors  # type: ignore[attr-defined]

    @property
    def threat_radii(self) -> np.ndarray:
        """(K,) threat radii R_k, metres."""
        return self._threat_radii  # type: ignore[attr-defined]


# ------------------------------------------------------------------ loading
BUILTIN_SCENES = ("paper", "real_dem")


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
        return key in self.table

    def get(self, key: str, default: Any = ...) -> Any:
        self.used.add(key)
        if key not in self.table:
            if default is ...:
                raise self.err(key, "missing", f"add the key '{key}'")
            return default
        return self.table[key]

    def number(self, key: str, default: Any = ..., *, positive=False, nonneg=False) -> float:
        v = self.get(key, default)
        if v is default and default is not ...:
            return v
        if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
            raise self.err(key, f"{v!r} is not a finite number", "give a number")
        if positive and v <= 0:
            raise self.err(key, f"{v} must be greater than 0", "give a positive number")
        if nonneg and v < 0:
            raise self.err(key, f"{v} must not be negative", "give 0 or more")
        return float(v)

    def vector(self, key: str, n: int, default: Any = ..., *, what: str = "") -> tuple[float, ...]:
        v = self.get(key, default)
        if v is default and default is not ...:
            return v
        ok = (
            isinstance(v, list)
            and len(v) == n
            and all(
                isinstance(e, int | float) and not isinstance(e, bool) and math.isfinite(e)
                for e in v
            )
        )
        if not ok:
            raise self.err(
                key, f"{v!r} is not a list of {n} finite numbers", f"give {what or f'{n} numbers'}"
            )
        return tuple(float(e) for e in v)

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
        return terrain
    extent = r.vector("extent", 2, what="[width, depth] in metres")
    if min(extent) <= 0:
        raise r.err(
            "extent", f"{list(extent)} must be positive", "give [width, depth] > 0 in metres"
        )
    cell = r.number("cell", 1.0, positive=True)
    if max(extent) / cell > 4000:
        raise r.err("cell", f"{cell} m makes a grid over 4000 nodes wide", "give a larger cell")
    base = r.number("base", 0.0)
    peaks = []
    for p in r.subs("peaks"):
        c = p.vector("center", 2, what="[x, y] in metres")
        h = p.number("height")
        s = p.vector("spread", 2, what="[sx, sy] in metres")
        if min(s) <= 0:
            raise p.err("spread", f"{list(s)} must be positive", "give [sx, sy] > 0 in metres")
        p.done()
        peaks.append(Peak(c, h, s))
    r.done()
    return synthetic_terrain(extent, cell, tuple(peaks), base)


def _check_point(file: str, where: str, xyz: np.ndarray, agl: float, scene: Scene) -> None:
    t = scene.terrain
    if not t.contains(xyz[None, :2])[0]:
        xmin, ymin, xmax, ymax = t.bounds
        raise SceneError(
            f"{file}: {where}: ({xyz[0]:.1f}, {xyz[1]:.1f}) is outside the terrain "
            f"[{xmin:.0f}, {xmax:.0f}] × [{ymin:.0f}, {ymax:.0f}] m; move it inside"
        )
    if agl < 0:
        raise SceneError(
            f"{file}: {where}: {agl} m is below the ground; give a height above ground ≥ 0"
        )
    if agl > scene.airspace.ceiling_agl_m:
        raise SceneError(
            f"{file}: {where}: {agl} m above ground is over the ceiling of "
            f"{scene.airspace.ceiling_agl_m:g} m; lower it or raise airspace.ceiling_agl"
        )
    p = xyz[None, :]
    for test, what in (
        (scene.building_depth, "inside a building"),
        (scene.no_fly_depth, "inside a no-fly zone"),
        (scene.threat_depth, "inside a threat radius"),
    ):
        if test(p)[0] > 0:
            raise SceneError(
                f"{file}: {where}: ({xyz[0]:.1f}, {xyz[1]:.1f}, {agl:g} m above ground) is {what}; move it out"
            )


def load_scene(spec: str | Path) -> Scene:
    """Load a scene: a built-in name (``paper``, ``real_dem``) or a path to a .toml file.

    Raises:
        SceneError: with a one-line message naming the file, the key and the fix.
    """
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
        data = tomllib.loads(raw.decode("utf-8"))
    except UnicodeDecodeError:
        raise SceneError(f"{file}: not a text file; a scene is a UTF-8 TOML file") from None
    except tomllib.TOMLDecodeError as exc:
        raise SceneError(f"{file}: not valid TOML ({exc}); fix the syntax") from None

    r = _Reader(file, data, "")
    name = r.string("name", path.stem)
    if not name or any(ch in name for ch in "/\\\0") or name.strip() != name:
        raise r.err(
            "name", f"{name!r} cannot name output files", "use letters, digits, '-' and '_'"
        )
    description = r.string("description", "")
    terrain = _load_terrain(r.sub("terrain", required=True), path.parent)  # type: ignore[arg-type]

    air = Airspace()
    ar = r.sub("airspace")
    if ar is not None:
        air = Airspace(
            ceiling_agl_m=ar.number("ceiling_agl", math.inf, positive=True),
            min_clearance_m=ar.number("min_clearance", 0.5, nonneg=True),
        )
        ar.done()
        if air.ceiling_agl_m <= air.min_clearance_m:
            raise ar.err(
                "ceiling_agl",
                f"{air.ceiling_agl_m} m is not above min_clearance {air.min_clearance_m} m",
                "raise the ceiling",
            )

    buildings = []
    for b in r.subs("buildings"):
        c = b.vector("center", 2, what="[x, y] in metres")
        s = b.vector("size", 3, what="[width, depth, height] in metres")
        if min(s) <= 0:
            raise b.err(
                "size",
                f"{list(s)} has a size that is not positive",
                "give width, depth and height > 0 in metres",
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
        c = z.vector("center", 2, what="[x, y] in metres")
        rad = z.number("radius", positive=True)
        shape = z.string("shape", "cylinder")
        if shape not in ("cylinder", "cone"):
            raise z.err(
                "shape", f"{shape!r} is not a shape of no-fly zone", "give 'cylinder' or 'cone'"
            )
        height = z.number("height", math.inf, positive=True)
        if shape == "cone" and not math.isfinite(height):
            raise z.err(
                "height", "a cone needs a height", "give the cone's height above ground in metres"
            )
        zname = z.string("name", "")
        z.done()
        ground = float(terrain.height(np.array(c)))
        zones.append(NoFlyZone(c, rad, ground, ground + height, shape, zname))  # type: ignore[arg-type]

    threats = []
    for t in r.subs("threats"):
        c = t.vector("center", 3, what="[x, y, height above ground] in metres")
        rad = t.number("radius", nonneg=True)
        factor = t.number("factor", 1.0, nonneg=True)
        tname = t.string("name", "")
        t.done()
        ground = float(terrain.height(np.array(c[:2])))
        threats.append(Threat((c[0], c[1], ground + c[2]), rad, factor, tname))

    wind = Wind()
    wr = r.sub("wind")
    if wr is not None:
        gusts = []
        for gr in wr.subs("gusts"):
            gusts.append(
                Gust(
                    start_s=gr.number("start", nonneg=True),
                    rise_s=gr.number("rise", 1.0, positive=True),
                    hold_s=gr.number("hold", 2.0, nonneg=True),
                    magnitude_mps=gr.number("magnitude", nonneg=True),
                    direction=gr.vector("direction", 3, (1.0, 0.0, 0.0), what="[east, north, up]"),
                )
            )
            gr.done()
        sev = wr.get("turbulence", 0)
        if isinstance(sev, bool) or not isinstance(sev, int) or not 0 <= sev <= 7:
            raise wr.err(
                "turbulence",
                f"{sev!r} is not a Milspec severity",
                "give a whole number from 0 (none) to 7",
            )
        try:
            wind = Wind(
                steady_mps=wr.vector("steady", 3, (0.0, 0.0, 0.0), what="[east, north, up] in m/s"),
                turbulence=sev,
                turbulence_wind_mps=wr.number("turbulence_wind", 10.0 if sev else 0.0, nonneg=True),
                gusts=tuple(gusts),
            )
        except InputError as exc:
            raise SceneError(f"{file}: wind: {exc}") from None
        wr.done()

    m = r.sub("mission", required=True)
    assert m is not None
    start = m.vector("start", 3, what="[x, y, height above ground] in metres")
    goal = m.vector("goal", 3, what="[x, y, height above ground] in metres")
    cruise = m.number("cruise_speed", 10.0, positive=True)
    if cruise > 30:
        raise m.err(
            "cruise_speed",
            f"{cruise} m/s is beyond a small multicopter",
            "give a speed up to 30 m/s",
        )
    m.done()
    r.done()

    def absolute(p):
        return np.array([p[0], p[1], float(terrain.height(np.array(p[:2]))) + p[2]])

    s_abs, g_abs = absolute(start), absolute(goal)
    scene = Scene(
        name=name,
        terrain=terrain,
        mission=Mission(
            tuple(float(v) for v in s_abs),  # type: ignore[arg-type]
            tuple(float(v) for v in g_abs),  # type: ignore[arg-type]
            start[2],
            goal[2],
            (
                float(s_abs[0]),
                float(s_abs[1]),
                float(s_abs[2] + max(0.0, air.min_clearance_m - start[2])),
            ),
            (
                float(g_abs[0]),
                float(g_abs[1]),
                float(g_abs[2] + max(0.0, air.min_clearance_m - goal[2])),
            ),
            cruise,
        ),
        airspace=air,
        buildings=tuple(buildings),
        no_fly=tuple(zones),
        threats=tuple(threats),
        description=description,
        path=file,
        wind=wind,
    )
    _check_point(file, "mission.start", s_abs, start[2], scene)
    _check_point(file, "mission.goal", g_abs, goal[2], scene)
    for where, p, agl in (
        ("mission.start", scene.mission.takeoff_m, start[2]),
        ("mission.goal", scene.mission.landing_m, goal[2]),
    ):
        if agl < air.min_clearance_m:
            _check_point(
                file,
                f"{where} (its take-off or landing point at the minimum clearance)",
                np.array(p),
                air.min_clearance_m,
                scene,
            )
    if math.hypot(goal[0] - start[0], goal[1] - start[1]) < 1e-6:
        raise SceneError(
            f"{file}: mission.goal: it stands directly above or at the start; move the goal away from the start"
        )
    return scene


@dataclass(frozen=True)
class LineSurvey:
    """What stands in the way of the straight line from start to goal."""

    length_m: float
    horizontal_m: float
    climb_m: float
    under_terrain_frac: float
    max_depth_m: float  # deepest point of the line under the terrain
    in_buildings_m: float
    in_no_fly_m: float
    in_threats_m: float
    above_ceiling_frac: float


def survey_straight_line(scene: Scene, samples: int = 4001) -> LineSurvey:
    """Sample the straight start→goal line and measure how much of it is blocked."""
    s = np.asarray(scene.mission.start_m)
    g = np.asarray(scene.mission.goal_m)
    t = np.linspace(0.0, 1.0, samples)[:, None]
    p = s + (g - s) * t
    length = float(np.linalg.norm(g - s))
    step = length / (samples - 1)
    clear = scene.terrain.clearance(p)
    return LineSurvey(
        length_m=length,
        horizontal_m=float(np.linalg.norm((g - s)[:2])),
        climb_m=float(g[2] - s[2]),
        under_terrain_frac=float(np.mean(clear < 0)),
        max_depth_m=float(max(0.0, -clear.min())),
        in_buildings_m=float(np.sum(scene.building_depth(p) > 0) * step),
        in_no_fly_m=float(np.sum(scene.no_fly_depth(p) > 0) * step),
        in_threats_m=float(np.sum(scene.threat_depth(p) > 0) * step),
        above_ceiling_frac=float(np.mean(clear > scene.airspace.ceiling_agl_m)),
    )
