"""The vehicle's pads: where the flown track may come nearer the terrain than the clearance (at
a ground start and goal, and under a goal in the air within the navigation's allowance), a
start that is neither on the ground nor clear of it, and the samples in the air."""

from __future__ import annotations

import numpy as np

from flightsim.exits import TAKEN_OFF_M
from flightsim.footprint import Footprint, highest_terrain
from flightsim.sim import START_ON_GROUND_M, FlightLog
from psoba import geometry
from psoba.errors import InputError
from psoba.scene import Scene

# how far a vehicle started hovering in the air may sink as its motors take its weight in the
# first steps (about 1 mm on real_dem's start) and still be at its start
START_SETTLE_M = 0.05


def flown_required_clearance(
    scene: Scene,
    pts: np.ndarray,
    d: float,
    fp: Footprint,
    goal_allowance_m: float = 0.0,
    goal_down_m: float | None = None,
) -> np.ndarray:
    """min(d, c_S + (|p − S|_h − r)⁺, c_E − a_v + (|p − E|_h − max(r, a))⁺) for points (K, 3),
    where r is the rotor radius (the start's pad: the vehicle's own place there, less
    ``START_SETTLE_M`` below a start in the air), a the goal's
    allowance (``goal_allowance_m``: how far from the goal the vehicle may truly end, the goal's
    tolerance plus the navigation's 3σ, :func:`goal_allowance`; the goal's pad is the wider of r
    and a), a_v the allowance downwards for a goal in the air (``goal_down_m``: the tolerance
    plus the navigation's vertical 3σ, :func:`goal_allowance`; default a; 0 for a landing), c_S,
    c_E the footprint's clearance at that end: for an end less than ``START_ON_GROUND_M`` above
    the terrain (on the ground, as ``fly`` places it) the clearance of the vehicle standing level
    on its gear at p itself (the terrain under p less the highest within r of it), else that of
    the vehicle hovering level at the end. A vehicle that ends anywhere the goal check accepts,
    having come down to it along the plan's approach within that allowance, is not too low."""
    m, t = scene.mission, scene.terrain
    r = fp.rotor_radius_m
    a = max(float(goal_allowance_m), 0.0)
    a_v = a if goal_down_m is None else max(float(goal_down_m), 0.0)
    rise = highest_terrain(t, pts[:, :2], r) - t.height(pts[:, :2])
    req = np.full(len(pts), float(d))
    for end, agl, pad, down in ((m.start_m, m.start_agl_m, r, START_SETTLE_M),
                                (m.goal_m, m.goal_agl_m, max(r, a), a_v)):  # fmt: skip
        if agl < START_ON_GROUND_M:
            c_end = -rise
        else:
            xy = np.array([end[:2]])
            c_end = agl - fp.gear_drop_m - float(highest_terrain(t, xy, r)[0] - t.height(xy)[0])
            c_end -= down
        off_pad = np.maximum(geometry.horizontal_distance(pts, end) - pad, 0.0)
        req = np.minimum(req, c_end + off_pad)
    return req


def check_ends_clear(scene: Scene, fp: Footprint) -> None:
    """InputError when the mission starts or ends in the air (``START_ON_GROUND_M`` or more
    above the terrain, so the flight begins or ends hovering there) but so low over a slope that
    the vehicle's gear or rotors, level, reach the terrain within the rotor radius: an end that
    is neither on the ground nor clear of it."""
    m, t = scene.mission, scene.terrain
    for what, end, agl, verb in (("start", m.start_m, m.start_agl_m, "start"),
                                 ("goal", m.goal_m, m.goal_agl_m, "end")):  # fmt: skip
        if agl < START_ON_GROUND_M:
            continue
        xy = np.array([end[:2]])
        rise = float(highest_terrain(t, xy, fp.rotor_radius_m)[0] - t.height(xy)[0])
        below = fp.gear_drop_m  # level, the gear is the lowest point (flown_required_clearance)
        if agl - below < rise:
            raise InputError(
                f"the {what} is {agl:g} m above the ground, but the ground rises {rise:.2f} m "
                f"within the vehicle's {fp.rotor_radius_m:.2f} m rotor radius: its gear or rotors "
                f"would touch it; {verb} on the ground (0 m, on ground less steep than 30°) or "
                f"more than {rise + below:.2f} m above it"
            )


def airborne(clearance_m: np.ndarray) -> slice:
    """The samples of a flight in the air: from the first whose centre is more than
    ``flightsim.exits.TAKEN_OFF_M`` above the terrain to the last (all of them when none is).
    Before and after, the vehicle stands on its gear on a pad, where the terrain check's
    requirement is its own clearance there by construction; the take-off and the landing are
    judged by the crash rules (docs/design.md, "fly")."""
    up = np.flatnonzero(np.asarray(clearance_m) > TAKEN_OFF_M)
    return slice(int(up[0]), int(up[-1]) + 1) if len(up) else slice(0, len(clearance_m))


def goal_allowance(log: FlightLog, tolerance_m: float) -> tuple[float, float]:
    """How far from the goal the vehicle may truly end: the goal's tolerance, which the autopilot
    judges on its estimate, plus the navigation's own 3σ of the distance at the end (the
    horizontal and vertical 1σ of the last logged estimate; 0 on the true state). A vehicle that
    ends further away either did not reach the goal or is not where its filter says within the
    filter's stated uncertainty; a landing zone must be sized for the miss the navigation allows
    (the check's value is the true miss)."""
    sig = _last_sigma(log)
    if sig is None:
        return tolerance_m, 0.0
    nav_3s = 3.0 * float(np.linalg.norm(sig))
    return tolerance_m + nav_3s, nav_3s


def goal_allowance_down(log: FlightLog, tolerance_m: float) -> float:
    """How far below a goal in the air the vehicle may truly end: the tolerance plus the
    navigation's vertical 3σ at the end (the horizontal error, a GNSS's larger one, does not
    put it lower)."""
    sig = _last_sigma(log)
    return tolerance_m + (0.0 if sig is None else 3.0 * float(sig[2]))


def _last_sigma(log: FlightLog) -> np.ndarray | None:
    """The last logged estimate's 1σ (east, north, up), or None on the true state."""
    sig = log.est_sigma_pos
    ok = np.isfinite(sig).all(axis=1) if sig is not None and len(sig) else np.zeros(0, bool)
    return sig[ok][-1] if ok.any() else None
