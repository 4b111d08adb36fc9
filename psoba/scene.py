"""Scenes: terrain, mission, airspace and obstacles, as frozen dataclasses.

A scene is data (docs/design.md, "Scene files"), read from TOML by :mod:`psoba.scene_file` (whose
``load_scene`` and ``builtin_scene_path`` are importable from here too). Every coordinate is local
ENU metres with the origin at the south-west corner of the scene's terrain (a scene file may give
a point by latitude and longitude on a georeferenced terrain: it is transformed when read); every
height given in a scene file is above the ground under it (``agl``), and is turned into an
absolute altitude when the file is read, once.

Obstacles (their geometry is :mod:`psoba.geometry`, vectorised over points of shape (..., 3)):
    - a building is a box standing on the ground: footprint ``center ± size/2`` (axis-aligned),
      roof at the terrain height under its centre plus its height;
    - a no-fly zone is a vertical cylinder from the ground up to ``height`` above the ground at
      its centre (unbounded by default), or a cone (the paper's "spikes") whose radius shrinks
      linearly from ``radius`` on the ground to 0 at ``height``;
    - a threat source (paper Eq. 4) is a point ``center`` (its third coordinate above the ground)
      with a radius inside which the vehicle must not go and a threat factor ``T`` that weighs
      the ``T/d`` cost the planner pays at distance d.
    - a prism (``geometry.Prism``) is a polygon footprint, holes allowed, from GIS data
      (:mod:`psoba.gis`): a building standing on the ground, or a no-fly zone between an optional
      floor and ceiling. It joins the boxes or the cylinders and cones of its kind in every
      query below.

``depth`` methods return how far inside an obstacle each point is (metres, 0 outside): a graded
measure the planner's penalties are proportional to.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np

from . import geometry
from .errors import InputError, is_number, is_whole
from .scene_ranges import (
    GROUND_M,
    MAX_FLIGHT_S,
    RANGES,
    Range,
    scene_range,
)
from .terrain import Terrain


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


_GUST_FIELDS = (
    ("start", "start_s"),
    ("rise", "rise_s"),
    ("hold", "hold_s"),
    ("magnitude", "magnitude_mps"),
)


@dataclass(frozen=True)
class Wind:
    """Weather for the flight: steady wind (ENU, m/s), Milspec turbulence, gusts."""

    steady_mps: tuple[float, float, float] = (0.0, 0.0, 0.0)
    turbulence: int = 0  # Milspec severity 0 (none) … 7
    turbulence_wind_mps: float = 0.0  # wind speed at 20 ft above ground that scales it
    gusts: tuple[Gust, ...] = ()

    def __post_init__(self) -> None:
        if not (is_whole(self.turbulence) and 0 <= self.turbulence <= 7):
            raise InputError(
                f"turbulence severity {self.turbulence!r} is not a Milspec severity; give a whole number 0–7"
            )
        scene_range("wind.turbulence_wind").require(self.turbulence_wind_mps, "turbulence wind")
        if len(self.steady_mps) != 3:
            raise InputError(
                f"steady wind {self.steady_mps!r} must be three numbers: east, north, up"
            )
        for axis, v in zip(("east", "north", "up"), self.steady_mps, strict=True):
            scene_range("wind.steady").require(v, f"steady wind {axis}")
        east, north, _ = self.steady_mps  # the range bounds the speed, not each axis alone
        speed = round(math.hypot(east, north), 9)  # a drawn 60 m/s is not refused for rounding
        scene_range("wind.steady").require(speed, "steady wind's horizontal speed")
        for k, g in enumerate(self.gusts):
            for key, field_name in _GUST_FIELDS:
                scene_range(f"wind.gusts.{key}").require(
                    getattr(g, field_name), f"gust {k + 1} {key}"
                )
            if len(g.direction) != 3:
                raise InputError(f"gust {k + 1} direction {g.direction!r} must be three numbers")
            for v in g.direction:
                scene_range("wind.gusts.direction").require(v, f"gust {k + 1} direction")
            if math.hypot(*g.direction) == 0:
                raise InputError(
                    f"gust {k + 1} direction is zero; give a direction [east, north, up] not all zero"
                )

    @property
    def calm(self) -> bool:
        return not any(self.steady_mps) and self.turbulence == 0 and not self.gusts


@dataclass(frozen=True)
class VehicleChoice:
    """The scene's ``[vehicle]``: a model of ``flightsim.vehicles`` (None: not given, the
    default; a name given, even "", is checked where it is flown:
    ``flightsim.parts.scene_loadout``), the payload it carries (kg) and its pack's charge at
    take-off (0–1]."""

    model: str | None = None
    payload_kg: float = 0.0
    battery_soc: float = 1.0

    def __post_init__(self) -> None:
        scene_range("vehicle.payload_kg").require(self.payload_kg, "vehicle payload_kg")
        scene_range("vehicle.battery_soc").require(self.battery_soc, "vehicle battery_soc")


@dataclass(frozen=True)
class Weather:
    """The scene's ``[weather]``: the air temperature at the take-off point, °C."""

    temperature_c: float = 15.0

    def __post_init__(self) -> None:
        scene_range("weather.temperature_c").require(self.temperature_c, "weather temperature_c")


@dataclass(frozen=True)
class SensorsChoice:
    """The scene's ``[sensors]``: a profile of ``flightsim.sensors`` (None: not given, the
    default; a name given, even "", is checked where it is flown:
    ``validation.pipeline.scene_sensors``)."""

    profile: str | None = None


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
    """Where the vehicle may fly: between ``min_clearance_m`` and ``ceiling_agl_m`` above ground,
    and under ``ceiling_amsl_m`` above sea level.

    ``min_clearance_m`` is the paper's minimum safe distance from the surface (d_min, 0.5 in the
    paper's scene); ``ceiling_agl_m`` its maximum altitude (inf when the scene sets none);
    ``ceiling_amsl_m`` the highest altitude above sea level the planner may use: the vehicle's
    service ceiling when it has one (``validation.replan.planned_with``), else inf.
    """

    ceiling_agl_m: float = math.inf
    min_clearance_m: float = 0.5
    ceiling_amsl_m: float = math.inf


@dataclass(frozen=True, eq=False)
class Scene:
    """A planning and flight scene. Build it with :func:`load_scene`.

    Its obstacle queries delegate to :mod:`psoba.geometry`. ``prisms`` are the polygon prisms
    of the scene's GIS files, buildings and no-fly zones by their ``kind``.
    """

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
    prisms: tuple[geometry.Prism, ...] = ()
    vehicle: VehicleChoice = VehicleChoice()
    weather: Weather = Weather()
    sensors: SensorsChoice = SensorsChoice()

    def __post_init__(self) -> None:
        for kind in ("building", "no_fly"):
            chosen = geometry.PrismSet([p for p in self.prisms if p.kind == kind])
            object.__setattr__(self, f"_{kind}_prisms", chosen)
        radii = np.array([t.radius_m for t in self.threats], dtype=float)
        factors = np.array([t.factor for t in self.threats], dtype=float)
        radii.setflags(write=False)
        factors.setflags(write=False)
        object.__setattr__(self, "_threat_radii", radii)
        object.__setattr__(self, "_threat_factors", factors)

    # -------------------------------------------------------------- geometry
    @property
    def building_prisms(self) -> geometry.PrismSet:
        """The prisms that are buildings."""
        return self._building_prisms  # type: ignore[attr-defined]

    @property
    def no_fly_prisms(self) -> geometry.PrismSet:
        """The prisms that are no-fly zones."""
        return self._no_fly_prisms  # type: ignore[attr-defined]

    def building_depth(self, xyz: np.ndarray) -> np.ndarray:
        """(...) metres inside the deepest building (distance to leave it by a wall or the roof)."""
        out = geometry.buildings_depth(self.buildings, xyz)
        if len(self.building_prisms):
            np.maximum(out, self.building_prisms.depth(xyz), out=out)
        return out

    def no_fly_depth(self, xyz: np.ndarray) -> np.ndarray:
        """(...) metres inside the deepest no-fly zone (horizontally, or below its top)."""
        out = geometry.no_fly_depth(self.no_fly, xyz)
        if len(self.no_fly_prisms):
            np.maximum(out, self.no_fly_prisms.depth(xyz), out=out)
        return out

    def obstacle_widths(self) -> list[tuple[str, float]]:
        """(name, width m) of every obstacle: a building's shorter side, a footprint prism's
        width, a no-fly zone's and a threat's diameter (a threat of radius 0 has none); an
        obstacle the scene does not name is called by its kind ("a building", …)."""
        out = [(b.name or "a building", min(b.size_m[:2])) for b in self.buildings]
        out += [(p.name or "a footprint", p.width_m) for p in self.prisms]
        out += [(z.name or "a no-fly zone", 2 * z.radius_m) for z in self.no_fly]
        return out + [
            (t.name or "a threat", 2 * t.radius_m) for t in self.threats if t.radius_m > 0
        ]

    def building_distance(self, xyz: np.ndarray) -> np.ndarray:
        """(...) signed distance to the nearest building, box or prism (inf when there is none)."""
        out = geometry.buildings_signed_distance(self.buildings, xyz)
        if len(self.building_prisms):
            np.minimum(out, self.building_prisms.signed_distance(xyz), out=out)
        return out

    def no_fly_distance(self, xyz: np.ndarray) -> np.ndarray:
        """(...) signed distance to the nearest no-fly zone, cylinder, cone or prism."""
        out = geometry.no_fly_signed_distance(self.no_fly, xyz)
        if len(self.no_fly_prisms):
            np.minimum(out, self.no_fly_prisms.signed_distance(xyz), out=out)
        return out

    def threat_distances(self, xyz: np.ndarray) -> list[np.ndarray]:
        """Distance in metres from points (..., 3) to each threat source: K arrays (...)."""
        return geometry.threat_distances(self.threats, xyz)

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
        return geometry.threats_depth(self.threat_radii, dist, p.shape[:-1])

    @property
    def threat_factors(self) -> np.ndarray:
        """(K,) threat factors T_k."""
        return self._threat_factors  # type: ignore[attr-defined]

    @property
    def threat_radii(self) -> np.ndarray:
        """(K,) threat radii R_k, metres."""
        return self._threat_radii  # type: ignore[attr-defined]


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


# The TOML reader builds scenes from the dataclasses above; its entry points stay importable from
# here (psoba/__init__ imports this module first, so the names above exist when it runs).
from .scene_file import BUILTIN_SCENES, builtin_scene_path, load_scene  # noqa: E402

__all__ = [
    "BUILTIN_SCENES", "GROUND_M", "MAX_FLIGHT_S", "RANGES", "Airspace", "Building", "Gust",
    "LineSurvey", "Mission", "NoFlyZone", "Range", "Scene", "SensorsChoice", "Threat",
    "VehicleChoice", "Weather", "Wind", "builtin_scene_path", "is_number", "is_whole",
    "load_scene", "scene_range", "survey_straight_line"
]  # fmt: skip
