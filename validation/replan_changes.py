"""What a failed check of a flight asks of the next plan: a change with a reason.

    failures = failures_of(outcome)            # the failed checks the plan can act on, and where
    setup, changes, limit = change(setup, failures, history)

A :class:`Setup` is what an attempt plans and flies with: the scene the planner sees (its
clearance and ceiling), the plan's parameters (obstacle margin, turn and pitch limits, cost
weights) and the cruise speed. Every change is computed from the failure's own numbers (how far
the check was outside its limit) and applied to the whole path: the planner has one limit of
each kind for the path, so the stretch a change names is where the worst point was, and it is
reported with the change (docs/design.md, "report.json": ``attempts``). ``limit`` is a sentence when a change would
cross a bound no path can meet (a clearance that reaches the ceiling, a steady wind above the
vehicle's limit at every altitude, a limit tightened below its floor), else ``None``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from flightsim.turbulence import wind_factor
from psoba.cost import CostParams, CostWeights
from psoba.planner import PlanParams
from psoba.scene import Scene

# check id → what answers it (docs/model.md, "Replanning")
ACTIONABLE: dict[str, str] = {
    "flown_terrain_clearance": "clearance",
    "flown_ceiling": "ceiling",
    "flown_service_ceiling": "service_ceiling",
    "flown_building_distance": "obstacle_margin",
    "flown_no_fly_distance": "obstacle_margin",
    "flown_threat_distance": "obstacle_margin",
    "planned_terrain_clearance": "plan",
    "planned_ceiling": "plan",
    "planned_service_ceiling": "plan",
    "planned_building_distance": "plan",
    "planned_no_fly_distance": "plan",
    "planned_threat_distance": "plan",
    "path_pitch": "plan",
    "path_turn": "plan",
    "plan_feasible": "plan",
    "cross_track": "cross_track",
    "flown_tilt": "manoeuvre",
    "body_rates": "manoeuvre",
    "yaw_rate": "manoeuvre",
    "motor_saturation": "manoeuvre",
    "climb_rate": "pitch_limit",
    "descent_rate": "pitch_limit",
    "battery_reserve": "energy",
    "mean_wind": "wind",
}
TIGHTEN = 0.75  # a turn or pitch limit is multiplied by this
SLOWER = 0.8  # the cruise speed is multiplied by this
HEAVIER = 1.5  # a cost weight is multiplied by this
FLOORS = {"turn_limit": 10.0, "pitch_limit": 5.0, "cruise_speed": 2.0}  # deg, deg, m/s
BESIDE_M = 10.0  # a cross-track error this close (plus the margin) to an obstacle is beside it


@dataclass(frozen=True, eq=False)
class Setup:
    scene: Scene  # the scene the planner sees
    params: PlanParams
    cruise_mps: float

    def metrics(self) -> dict:
        cp = self.params.cost
        return {
            "constraints": self.params.constraints,
            "min_clearance_m": self.scene.airspace.min_clearance_m,
            "ceiling_agl_m": self.scene.airspace.ceiling_agl_m,
            "ceiling_amsl_m": _fin(self.scene.airspace.ceiling_amsl_m),
            "obstacle_margin_m": self.params.margin_m,
            "max_turn_deg": cp.max_turn_deg,
            "max_pitch_deg": cp.max_pitch_deg,
            "cruise_speed_mps": self.cruise_mps,
            "weights": {"fuel": self.params.weights.fuel, "altitude": self.params.weights.altitude},
            "climb_factor": cp.climb_factor,
        }


@dataclass(frozen=True)
class Failure:
    check: str
    source: str  # "nominal" or "dispersions"
    value: float | None
    limit: float | None
    t_s: float | None
    where_m: tuple[float, float, float] | None
    along_track_m: float | None
    count: int = 1  # dispersed flights that failed it

    def as_dict(self) -> dict:
        return {
            "check": self.check,
            "source": self.source,
            "count": self.count,
            "value": self.value,
            "limit": self.limit,
            "t_s": self.t_s,
            "where_m": None if self.where_m is None else list(self.where_m),
            "along_track_m": self.along_track_m,
        }

    @property
    def shortfall(self) -> float | None:
        """How far outside its limit (in the check's unit), when the flight measured it."""
        if self.value is None or self.limit is None or self.source != "nominal":
            return None
        return abs(self.value - self.limit)


def along_track(curve: np.ndarray, where) -> float | None:
    """The distance along ``curve`` (m) of its point nearest ``where``."""
    if where is None or not len(curve):
        return None
    s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(curve, axis=0), axis=1))])
    return float(s[int(np.argmin(np.linalg.norm(curve - np.asarray(where, float), axis=1)))])


def _fin(v):
    return float(v) if v is not None and math.isfinite(v) else None


def failures_of(o) -> list[Failure]:
    """The failed checks of ``o`` (nominal, then those only its dispersed flights failed) that
    the plan can act on, each with its worst point along the plan."""
    by = {c.id: c for c in o.checks}
    out = []

    def one(cid, source, count=1):
        c = by.get(cid)
        where = None if c is None or c.where is None else tuple(float(v) for v in c.where)
        return Failure(
            cid,
            source,
            _fin(c.value) if c else None,
            _fin(c.limit) if c else None,
            _fin(c.when) if c else None,
            where,
            along_track(o.plan.curve, where),
            count,
        )

    for c in o.checks:
        if not c.passed and c.id in ACTIONABLE:
            out.append(one(c.id, "nominal"))
    if o.robustness is not None:
        seen = {f.check for f in out}
        for cid, n in o.robustness.block["failures"].items():
            if cid in ACTIONABLE and cid not in seen:
                out.append(one(cid, "dispersions", n))
    return out


def _change(kind, f: Failure, old, new, unit, reason, curve_len) -> dict:
    s = f.along_track_m
    return {
        "kind": kind,
        "check": f.check,
        "old": old,
        "new": new,
        "unit": unit,
        "reason": reason,
        "stretch": {"scope": "whole path", "from_m": 0.0, "to_m": curve_len, "worst_at_m": s},
    }


def _lift(scene: Scene, d: float) -> Scene:
    """``scene`` with the clearance ``d``, the take-off and landing raised to it if lower."""
    m = scene.mission

    def up(p):
        h = float(scene.terrain.clearance(np.array([p], float))[0])
        return (p[0], p[1], p[2] + max(0.0, d - h))

    mission = replace(m, takeoff_m=up(m.takeoff_m), landing_m=up(m.landing_m))
    return replace(scene, airspace=replace(scene.airspace, min_clearance_m=d), mission=mission)


def _held_gust(wind, clearance_m: float, end_s: float = math.inf) -> float:
    """The largest ``checks.SUSTAINED_S`` mean of the horizontal wind with a gust, the steady
    wind taken at ``clearance_m`` above the ground (0 without a gust): what the mean-wind check
    meets at any height, since a gust blows the same at every height. A (1 − cos) gust ramps
    over ``rise_s`` each way: its minute's mean is less than its magnitude. A gust starting at
    or after ``end_s`` (the flight's end) was not met."""
    from .checks import SUSTAINED_S, sustained_wind

    steady = np.array([v * wind_factor(clearance_m) for v in wind.steady_mps[:2]] + [0.0])
    out, dt = 0.0, 0.1
    for g in getattr(wind, "gusts", ()):
        d = np.asarray(g.direction, float)
        if (size := np.linalg.norm(d)) == 0 or g.start_s >= end_s:
            continue
        ramp = 0.5 * (1.0 - np.cos(np.pi * np.arange(0.0, g.rise_s, dt) / max(g.rise_s, dt)))
        shape = np.concatenate([ramp, np.ones(round(g.hold_s / dt)), ramp[::-1]])
        shape = np.pad(shape, (0, max(0, round(SUSTAINED_S / dt) - len(shape))))  # a minute
        blow = steady + shape[:, None] * (d / size * g.magnitude_mps)  # as the check meets it
        out = max(out, sustained_wind(np.arange(len(shape)) * dt, blow)[0])
    return out


def _end(o) -> float:
    """When the outcome's flight ended (inf without a logged flight)."""
    log = getattr(o, "log", None)
    return float(log.t[-1]) if log is not None and len(log.t) else math.inf


def _where(f: Failure) -> str:
    at = f"at {f.along_track_m:.0f} m along the path" if f.along_track_m is not None else ""
    at += f", t = {f.t_s:.1f} s" if f.t_s is not None and f.source == "nominal" else ""
    if f.source == "dispersions":
        return f"{f.count} dispersed flight(s) failed it" + (f" (nominal worst {at})" if at else "")
    return at


def change(setup: Setup, failures: list[Failure], history: list[dict], o) -> tuple:
    """The next attempt's Setup, the changes made (dicts) and a limit no path can meet (or None).
    ``history``: the changes of earlier attempts (a check answered before gets the speed next)."""
    sc, pp, v = setup.scene, setup.params, setup.cruise_mps
    cp, w = pp.cost, pp.weights
    length = float(o.plan.length_m)
    changes: list[dict] = []
    done: set[str] = set()
    before = {}
    for ch in history:
        before[ch["check"]] = before.get(ch["check"], 0) + 1

    def slower(f, why):
        nonlocal v
        if "cruise_speed" in done:
            return None
        new = round(max(FLOORS["cruise_speed"], v * SLOWER), 2)
        if new >= v:
            return f"{why}, and the cruise speed is already at its floor of {v:g} m/s"
        changes.append(_change("cruise_speed", f, v, new, "m/s", f"{why}: fly slower", length))
        v = new
        done.add("cruise_speed")
        return None

    def tighten(kind, f, why):
        nonlocal cp
        key = "max_turn_deg" if kind == "turn_limit" else "max_pitch_deg"
        old = getattr(cp, key)
        new = round(max(FLOORS[kind], old * TIGHTEN), 2)
        if kind in done:
            return None
        if new >= old:
            return f"{why}, and the {kind.replace('_', ' ')} is already at its floor of {old:g}°"
        cp = replace(cp, **{key: new})
        changes.append(_change(kind, f, old, new, "deg", f"{why}: a tighter limit", length))
        done.add(kind)
        return None

    for f in failures:
        kind, limit = ACTIONABLE[f.check], None
        where = _where(f)
        what = (
            f"{f.check} failed"
            + (f" by {f.shortfall:.3g}" if f.shortfall else "")
            + (f" {where}" if where else "")
        )
        # how far the next plan keeps from a limit: twice the shortfall and 0.5 m, doubled for
        # every earlier change that answered the same check
        grow = (2.0 * (f.shortfall or 0.5) + 0.5) * 2.0 ** (before.get(f.check, 0) // 2)
        flown = not f.check.startswith(("planned_", "path_", "plan_"))
        if flown and before.get(f.check, 0) % 2 == 1 and kind not in ("energy", "wind"):
            limit = slower(f, what + " again")  # a geometry change was tried: now the speed
        elif kind == "clearance":
            old = sc.airspace.min_clearance_m
            new = round(old + grow, 2)
            room = sc.airspace.ceiling_agl_m - new
            if room < 1.0:
                limit = (
                    f"terrain clearance: {what}; a clearance of {new:g} m leaves {max(room, 0):.2g} m "
                    f"under the {sc.airspace.ceiling_agl_m:g} m ceiling, no room for any path"
                )
            else:
                sc = _lift(sc, new)
                why = f"{what}: a larger clearance above the terrain"
                changes.append(_change("clearance", f, old, new, "m", why, length))
                limit = None
        elif kind in ("ceiling", "service_ceiling"):  # above ground; above sea level
            agl = kind == "ceiling"
            key = "ceiling_agl_m" if agl else "ceiling_amsl_m"
            old = getattr(sc.airspace, key)
            if not math.isfinite(old):  # no such ceiling planned with: nothing to lower
                continue
            new = round(old - grow, 2)
            m = sc.mission
            low = (
                sc.airspace.min_clearance_m
                if agl
                else max(p[2] for p in (m.takeoff_m, m.landing_m))
            )
            if new - low < 1.0:
                below = "clearance" if agl else "take-off or landing point (m above sea level)"
                limit = (
                    f"{kind.replace('_', ' ')}: {what}; a ceiling of {new:g} m is less than 1 m "
                    f"above the {low:g} m {below}, no room for any path"
                )
            else:
                sc = replace(sc, airspace=replace(sc.airspace, **{key: new}))
                why = f"{what}: keep further under the {kind.replace('_', ' ')}"
                changes.append(_change(kind, f, old, new, "m", why, length))
                limit = None
        elif kind == "obstacle_margin" or (kind == "cross_track" and _beside(o, f, pp)):
            if "obstacle_margin" in done:
                continue
            old = pp.margin_m
            new = round(old + ((f.value or 1.0) if kind == "cross_track" else grow), 2)
            pp = replace(pp, obstacle_margin_m=new)
            beside = " beside an obstacle" if kind == "cross_track" else ""
            why = f"{what}{beside}: a larger margin from the obstacles"
            changes.append(_change("obstacle_margin", f, old, new, "m", why, length))
            done.add("obstacle_margin")
            limit = None
        elif kind == "cross_track":
            limit = slower(f, what)
        elif kind == "manoeuvre":
            climbing = _pitch_at(o.plan, f) > 0.5 * cp.max_pitch_deg
            limit = tighten(
                "pitch_limit" if climbing else "turn_limit",
                f,
                what + (" in a climb" if climbing else " in a turn"),
            )
        elif kind in ("pitch_limit", "turn_limit"):
            limit = tighten(kind, f, what)
        elif kind == "energy":
            if "energy" in done:
                continue
            old = {"fuel": w.fuel, "climb_factor": cp.climb_factor}
            w = replace(w, fuel=round(w.fuel * HEAVIER, 4))
            cp = replace(cp, climb_factor=round(cp.climb_factor * HEAVIER, 4))
            new = {"fuel": w.fuel, "climb_factor": cp.climb_factor}
            why = f"{what}{_energy(o, f)}: more weight on length and climb, for less energy"
            changes.append(_change("energy_weights", f, old, new, "", why, length))
            done.add("energy")
            limit = None
        elif kind == "wind":
            steady = math.hypot(*o.wind.steady_mps[:2])
            lim = o.limits.max_wind_mps
            if f.source == "dispersions":
                limit = (
                    f"mean wind: {f.count} dispersed flight(s) met a mean wind above the "
                    f"vehicle's {lim:g} m/s limit; the steady winds drawn for them blow at every "
                    "altitude, no path can meet it"
                )
            elif (held := _held_gust(o.wind, sc.airspace.min_clearance_m, _end(o))) > lim:
                limit = (
                    f"mean wind: a gust held a minute or more blows {held:.3g} m/s with the steady "
                    f"wind at the lowest height any path may fly (gusts are not weaker lower "
                    f"down), above the vehicle's {lim:g} m/s limit; no path can meet it"
                )
            elif (low := steady * wind_factor(sc.airspace.min_clearance_m)) > lim:
                limit = (
                    f"mean wind: the steady wind of {steady:.3g} m/s (at 10 m) blows at "
                    f"{low:.3g} m/s at the {sc.airspace.min_clearance_m:g} m clearance, the lowest "
                    f"any path may fly, above the vehicle's {lim:g} m/s limit; no path can meet it"
                )
            else:
                old = w.altitude
                w = replace(w, altitude=round(w.altitude * HEAVIER, 4))
                why = f"{what}: more weight on flying low, where the wind is weaker"
                changes.append(_change("altitude_weight", f, old, w.altitude, "", why, length))
                limit = None
        elif pp.constraints == "soft":  # the penalties let the plan break a limit
            if "constraints" in done:
                continue
            why = (
                f"{f.check} failed: the soft penalties let the plan break a limit; compare the "
                "candidates by the feasibility rules"
            )
            changes.append(_change("constraints", f, "soft", "hard", "", why, length))
            pp = replace(pp, constraints="hard")
            done.add("constraints")
            limit = None
        elif not changes:  # reseed: the plan broke a limit; search again from it, another seed
            what = f"{f.check} failed"
            why = f"{what}: search again from the previous best with another seed"
            changes.append(_change("reseed", f, None, None, "", why, length))
            limit = None
        if limit is not None:
            return setup, changes, limit
    params = replace(pp, cost=CostParams(**{**cp.__dict__}), weights=CostWeights(**w.__dict__))
    return Setup(sc, params, v), changes, None


def _energy(o, f: Failure) -> str:
    """The energy limit the nominal flight met (``flown.energy_limit``), as ``"; …"``."""
    from .flown import energy_limit

    if f.source != "nominal" or getattr(o, "log", None) is None:
        return ""
    words = energy_limit(o.log, o.limits.min_battery_reserve_frac)
    return f"; {words}" if words else ""


def _beside(o, f: Failure, pp: PlanParams) -> bool:
    """The worst cross-track point is within ``BESIDE_M`` (and the margin) of an obstacle."""
    from .checks import building_distance, no_fly_distance, threat_distance

    if f.where_m is None:
        return False
    pts = np.array([f.where_m], float)
    sc = o.scene
    d = [
        float(fn(sc, pts)[0])
        for fn, have in (
            (building_distance, sc.buildings or len(sc.building_prisms)),
            (no_fly_distance, sc.no_fly or len(sc.no_fly_prisms)),
            (threat_distance, sc.threats),
        )
        if have
    ]
    return bool(d) and min(d) < BESIDE_M + pp.margin_m + (f.value or 0.0)


def _pitch_at(p, f: Failure) -> float:
    """|pitch| (deg) of the planned curve at the failure's worst point (0 if it has none)."""
    if f.where_m is None:
        return 0.0
    c = p.curve
    i = int(np.argmin(np.linalg.norm(c - np.asarray(f.where_m, float), axis=1)))
    i = min(max(i, 1), len(c) - 1)
    d = c[i] - c[i - 1]
    return math.degrees(math.atan2(abs(d[2]), math.hypot(d[0], d[1]) + 1e-12))
