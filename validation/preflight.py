"""Preflight: what no flight could meet, refused (InputError: one line, exit 2 at the command
line) before anything is planned: a take-off charge at or below the landing reserve, a cruise the
vehicle cannot keep up, a mission whose ends lie above the vehicle's service ceiling, a start or
goal in the air too low over a slope to hover at."""

from __future__ import annotations

import numpy as np

from flightsim.vehicles import Loadout
from psoba.errors import InputError
from psoba.scene import Scene

from .checks import FlyLimits

CRUISE_SHARE = 0.95  # of the vehicle's top speed, the most a cruise may use


def require_charge(load: Loadout, limits: FlyLimits) -> None:
    """Refuse (InputError) a pack whose charge at take-off is at or below the landing reserve
    (``FlyLimits.min_battery_reserve_frac``): no flight, however short, lands above it."""
    soc, reserve = load.battery_soc, limits.min_battery_reserve_frac
    if soc <= reserve:
        raise InputError(
            f"vehicle battery_soc = {soc:g} is at or below the {reserve:g} landing reserve "
            f"(min_battery_reserve_frac): the {load.spec.name} would land under it however short "
            "the flight; charge the pack above the reserve or lower it in a gates file"
        )


def require_cruise(scene: Scene, load: Loadout) -> None:
    """Refuse (InputError) a cruise above ``CRUISE_SHARE`` of the vehicle's top speed: the
    position loop needs the rest to catch up with the reference (at the top speed it falls
    behind for good and overshoots the goal)."""
    v, top, most = (
        scene.mission.cruise_speed_mps,
        load.spec.max_speed_mps,
        round(load.spec.max_speed_mps * CRUISE_SHARE, 6),  # 21.85, not 21.849999…
    )
    if v > most:
        raise InputError(
            f"mission.cruise_speed = {v:g} m/s is {'above' if v > top else 'too near'} the "
            f"{load.spec.name}'s top speed of {top:g} m/s (max_speed_mps), which leaves its position "
            f"loop no speed to catch up with the reference: give a cruise of at most {most:g} m/s "
            f"({CRUISE_SHARE:.0%} of it) or a faster vehicle"
        )


def require_ceiling(scene: Scene, lim: FlyLimits, vehicle: str) -> None:
    """Refuse (InputError) a mission whose start or goal (or the points its path climbs to
    above them) lies above the service ceiling (``FlyLimits.max_altitude_amsl_m``: the vehicle's,
    or a gates file's), or a goal within the goal tolerance under it: the goal check accepts the
    vehicle anywhere within that tolerance of the goal, so the ceiling must leave it that room.
    The two points are taken as the plan makes them, raised to a gates file's larger clearance."""
    top, m = lim.max_altitude_amsl_m, scene.mission
    d = lim.min_clearance_m  # a gates file's larger clearance raises the two points to it
    lift = d is not None and d > scene.airspace.min_clearance_m
    for what, a, b, room in (("start", m.start_m, m.takeoff_m, 0.0),
                             ("goal", m.goal_m, m.landing_m, lim.goal_tolerance_m)):  # fmt: skip
        z, end = max(a[2], b[2]), float(a[2])
        if lift:  # as validation.replan.planned_with raises them
            z = max(z, float(scene.terrain.height(np.array([b[:2]], dtype=float))[0]) + d)
        if top is not None and z + room > top:
            where = "above" if z > top else f"less than the {room:g} m goal tolerance under"
            # the end itself, or the point the path leaves it from (its minimum clearance above)
            point = (
                what
                if z == end
                else f"{what}'s {'take-off' if what == 'start' else 'landing'} point (the minimum clearance above it)"
            )
            fix = (
                "lower that end"
                if z == end
                else "give that end or the minimum clearance a lower height"
            )
            raise InputError(
                f"the mission's {point} reaches {z:.2f} m above sea level, {where} the service "
                f"ceiling max_altitude_amsl_m = {top:g} m (the {vehicle}'s, unless a gates file "
                f"sets it): no flight to or from it stays under the ceiling; {fix}, "
                "or fly a vehicle rated higher"
            )


def require_ends_clear(scene: Scene, load: Loadout) -> None:
    """Refuse (InputError) a start or goal in the air so low over a slope that the vehicle's gear
    or rotors would touch the ground (``validation.pads.check_ends_clear``, on the footprint
    read from the vehicle's model files)."""
    from flightsim.aircraft import model_footprint

    from .pads import check_ends_clear

    check_ends_clear(scene, model_footprint(load.spec.jsbsim_root, load.spec.model))


def require_flight(scene: Scene, load: Loadout, limits: FlyLimits) -> None:
    """Every preflight refusal for ``scene`` flown by ``load`` under ``limits``."""
    require_charge(load, limits)
    require_cruise(scene, load)
    require_ceiling(scene, limits, load.spec.name)
    require_ends_clear(scene, load)
