"""The checks of a mission's fixed points where a scene is read (:mod:`psoba.scene_file`).

The start and the goal, and, for an end below the minimum clearance, the vertical leg the flight
takes from it to its take-off or landing point (and that point): inside the terrain, not below
the ground, not on ground too steep to stand on, under the ceiling, and outside every building,
no-fly zone and threat. The legs are flown but not planned (the planner's curve runs between the
take-off and landing points), so an obstacle across one is bad input: no plan can avoid it.
"""

from __future__ import annotations

import math

import numpy as np

from . import geometry
from .errors import SceneError
from .scene_ranges import MAX_STANDING_SLOPE_DEG, ON_GROUND_M

LEG_STEP_M = 0.1  # the spacing of the points a vertical leg is checked at


def check_mission_points(
    file: str, scene, start_m, start_agl: float, goal_m, goal_agl: float
) -> None:
    """SceneError, one line, for the first of the mission's points or legs that cannot be flown;
    ``start_m`` / ``goal_m`` the absolute points, ``*_agl`` their heights above the ground."""
    check_point(file, "mission.start", np.asarray(start_m, float), start_agl, scene)
    check_point(file, "mission.goal", np.asarray(goal_m, float), goal_agl, scene)
    clearance = scene.airspace.min_clearance_m
    for where, end, p, agl, leg in (
        ("mission.start", start_m, scene.mission.takeoff_m, start_agl, "take-off"),
        ("mission.goal", goal_m, scene.mission.landing_m, goal_agl, "landing"),
    ):
        if agl < clearance:
            p = np.asarray(p, float)
            check_point(
                file, f"{where} (its {leg} point at the minimum clearance)", p, clearance, scene
            )
            check_leg(file, f"{where}: its {leg} leg", np.asarray(end, float), p, agl, scene)


def _obstacles(scene):
    return (
        (scene.building_distance, "a building"),
        (scene.no_fly_distance, "a no-fly zone"),
        (lambda q: geometry.threats_signed_distance(scene.threats, q), "a threat radius"),
    )


def check_point(file: str, where: str, xyz: np.ndarray, agl: float, scene) -> None:
    """SceneError unless the point ``xyz`` (absolute; ``agl`` above the ground) can be flown."""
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
    slope = math.degrees(float(t.slope(xyz[None, :2])[0]))
    if agl < ON_GROUND_M and slope > MAX_STANDING_SLOPE_DEG:
        raise SceneError(
            f"{file}: {where}: the ground at ({xyz[0]:.1f}, {xyz[1]:.1f}) slopes {slope:.1f}°, "
            f"steeper than the {MAX_STANDING_SLOPE_DEG:g}° a vehicle standing on its gear may "
            "lean (past it, it tips over); move it to flatter ground or raise it off the ground"
        )
    if agl > scene.airspace.ceiling_agl_m:
        raise SceneError(
            f"{file}: {where}: {agl} m above ground is over the ceiling of "
            f"{scene.airspace.ceiling_agl_m:g} m; lower it or raise airspace.ceiling_agl"
        )
    p = xyz[None, :]
    for distance, what in _obstacles(scene):
        if distance(p)[0] < 0:
            raise SceneError(
                f"{file}: {where}: ({xyz[0]:.1f}, {xyz[1]:.1f}, {agl:g} m above ground) is "
                f"inside {what}; move it out"
            )


def check_leg(file: str, where: str, end: np.ndarray, top: np.ndarray, agl: float, scene) -> None:
    """SceneError if the vertical leg from the mission's ``end`` (``agl`` above the ground) to
    its point ``top`` at the minimum clearance passes through an obstacle, naming the heights."""
    rise = float(top[2] - end[2])
    n = max(2, math.ceil(rise / LEG_STEP_M) + 1)
    f = np.linspace(0.0, 1.0, n)[:, None]
    pts = end[None, :] + f * (top - end)[None, :]
    for distance, what in _obstacles(scene):
        inside = np.flatnonzero(np.asarray(distance(pts)) < 0)
        if inside.size:
            lo, hi = agl + f[inside[0], 0] * rise, agl + f[inside[-1], 0] * rise
            raise SceneError(
                f"{file}: {where}, flown straight between {agl:g} and "
                f"{scene.airspace.min_clearance_m:g} m above the ground, passes through {what} "
                f"from {lo:.1f} to {hi:.1f} m, which no plan can avoid; move that end away from "
                "it, or give an airspace.min_clearance below it"
            )
