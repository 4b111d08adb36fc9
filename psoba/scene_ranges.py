"""The ranges every number of a scene must lie in (``RANGES``, by scene key), with the reasons
for their bounds; checked where a scene is read and where its dataclasses are made
(:mod:`psoba.scene`, which re-exports these names)."""

from __future__ import annotations

from dataclasses import dataclass

from .errors import is_number, require_in


@dataclass(frozen=True)
class Range:
    """The interval a number of a scene must lie in: ``low`` to ``high`` in ``unit`` (``low``
    excluded when ``open_low``); ``why`` says where the bounds come from."""

    low: float
    high: float
    unit: str = "m"
    why: str = ""
    open_low: bool = False

    def holds(self, v: object) -> bool:
        return (
            is_number(v)
            and (v > self.low if self.open_low else v >= self.low)  # type: ignore[operator]
            and v <= self.high  # type: ignore[operator]
        )

    def __str__(self) -> str:
        unit = f" {self.unit}" if self.unit else ""
        return f"{'(' if self.open_low else '['}{self.low:g}, {self.high:g}]{unit}"

    def require(self, v: object, name: str) -> None:
        """Raise InputError unless ``v`` lies in the range; the message states it and why."""
        hint = "; ".join(h for h in (self.unit, self.why) if h)
        require_in(v, name, self.low, self.high, open_low=self.open_low, hint=hint)


# The longest flight: an hour of simulated time, longer than any small multicopter's endurance
# (20–45 min). A mission whose straight line alone takes longer at its cruise speed is refused
# when read; a reference that takes longer is refused before it is flown (validation.pipeline).
MAX_FLIGHT_S = 3600.0

# The ground a vehicle can stand on. A start or goal less than ON_GROUND_M above the ground is on
# it (the flight starts on the gear: flightsim.sim.START_ON_GROUND_M); standing on its gear the
# vehicle leans as the ground slopes, and on the ground a lean past 30° is a tip-over and a
# touchdown leaning more a crash (flightsim.exits.TOUCHDOWN_MAX_LEAN_RAD).
ON_GROUND_M = 0.3
MAX_STANDING_SLOPE_DEG = 30.0

_XY = Range(-100_000.0, 100_000.0, "m", "within 100 km of the origin, twice the largest extent")
_AGL = Range(
    0.0,
    10_000.0,
    "m",
    "above the ground: with the highest ground at most 19 km, inside JSBSim's standard atmosphere",
)
_HEIGHT = Range(0.0, 10_000.0, "m", _AGL.why, open_low=True)
_SPAN = Range(0.1, 5_000.0, "m", "a building's footprint")
_WIND = Range(-60.0, 60.0, "m/s", "60 m/s is a category-4 hurricane")
_GUST_TIME = Range(0.0, MAX_FLIGHT_S, "s", "within the longest flight")
# The ground on Earth: from the Dead Sea's shore (−430 m) to Everest (8849 m).
GROUND_M = Range(
    -500.0,
    9_000.0,
    "m",
    "the ground on Earth lies between the Dead Sea (-430 m) and Everest (8849 m)",
)

# Every number a scene file holds (docs/design.md, "Scene files"), by its key with the array
# indices left out; a vector has one range for all its components or one per component.
RANGES: dict[str, Range | tuple[Range, ...]] = {
    "terrain.extent": Range(
        1.0,
        50_000.0,
        "m",
        "the local frame is flat: 50 km out the Earth's surface has dropped 196 m",
    ),
    "terrain.cell": Range(0.1, 1_000.0, "m", "at most 4000 nodes a side"),
    "terrain.base": GROUND_M,
    "terrain.peaks.center": _XY,
    "terrain.peaks.height": Range(
        -9_500.0, 9_500.0, "m", "the terrain must stay within the ground on Earth"
    ),
    "terrain.peaks.spread": Range(0.1, 100_000.0, "m"),
    "mission.start": (_XY, _XY, _AGL),
    "mission.goal": (_XY, _XY, _AGL),
    "mission.cruise_speed": Range(
        0.5, 30.0, "m/s", "from a walking pace to a small multicopter's top speed"
    ),
    "airspace.ceiling_agl": _HEIGHT,
    "airspace.min_clearance": Range(0.0, 1_000.0, "m"),
    "buildings.center": _XY,
    "buildings.size": (_SPAN, _SPAN, Range(0.1, 1_000.0, "m", "the tallest building stands 828 m")),
    "no_fly.center": _XY,
    "no_fly.radius": Range(0.1, 50_000.0, "m"),
    "no_fly.height": _HEIGHT,
    "buildings.height": Range(0.1, 1_000.0, "m", "the tallest building stands 828 m"),
    "no_fly.floor": Range(0.0, 10_000.0, "m"),
    "no_fly.ceiling": Range(0.1, 10_000.0, "m"),
    "threats.center": (_XY, _XY, _AGL),
    "threats.radius": Range(0.0, 50_000.0, "m"),
    "threats.factor": Range(0.0, 1_000.0, "", "at most the cost's penalty M of a hard constraint"),
    "wind.steady": _WIND,
    "wind.turbulence_wind": Range(0.0, 60.0, "m/s", _WIND.why),
    "wind.gusts.start": _GUST_TIME,
    "wind.gusts.rise": Range(
        0.01, MAX_FLIGHT_S, "s", "five physics steps at least, within the longest flight"
    ),
    "wind.gusts.hold": _GUST_TIME,
    "wind.gusts.magnitude": Range(0.0, 60.0, "m/s", _WIND.why),
    "wind.gusts.direction": Range(-1_000.0, 1_000.0, "", "a direction, normalised when used"),
    "vehicle.payload_kg": Range(0.0, 100.0, "kg", "at most the vehicle's MTOW less its mass"),
    "vehicle.battery_soc": Range(0.0, 1.0, "", "the pack's charge at take-off", open_low=True),
    "weather.temperature_c": Range(-20.0, 50.0, "°C", "the operating range of DJI's M300"),
}


def scene_range(key: str) -> Range:
    """The range of the scalar scene key ``key`` (``mission.cruise_speed``)."""
    r = RANGES[key]
    assert isinstance(r, Range), f"{key} is a vector"
    return r
