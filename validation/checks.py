"""Flyability checks: pure functions of (scene, plan, flight log) returning typed results.

Each check gives its value, its limit, the unit, and where and when the worst case happened. A
verdict is flyable only if every check passes. Limits come from the scene (clearance, ceiling)
and the vehicle (tilt, rates, climb, descent, wind: ``FlyLimits.for_vehicle``), and every one can
be overridden by a gates file. The battery reserve at landing must be at least
``min_battery_reserve_frac`` (0.25) of the pack, and the sustained wind met along the route
(its largest 60 s mean, ``sustained_wind``) at most the vehicle's maximum wind.

Clearance: the planned curve runs between the take-off and landing points (scene.Mission), so
all of it must clear the terrain by d_min. The flown track is measured on the vehicle's
footprint (``flightsim.footprint``): the height of its lowest point (gear or rotor tip, at its
lean) above the highest terrain within its rotor radius. It includes the vertical take-off and
landing legs of a start or goal lower than that (the paper's start on the ground): there the
requirement is min(d, c_end + the horizontal distance from that end's pad), and elsewhere d,
where c_end is the footprint's clearance at that end (for an end on the ground: standing level on
its gear where it is), the start's pad is the circle of the rotor radius around it, the goal's
the circle of the goal's allowance (the goal tolerance plus the navigation's 3σ, what
``goal_reached`` accepts; at least the rotor radius), a goal in the air has its requirement
lowered by that allowance too (``validation.flown.flown_required_clearance``), and
d = ``flown_clearance_frac`` (0.5) × d_min: the flown track may use up half of the margin, a
tracking allowance. The flown distances to obstacles are the centre's less the rotor radius.

Every check has a stable ``id`` (``CHECKS``: id → display name, in the order a report lists
them); the report and the recording find checks by id, and numbers beyond value and limit travel
in ``extra`` (the RMS of the cross-track error), never in the prose of ``detail``.
"""

from __future__ import annotations

import math
import re
from collections.abc import Mapping
from dataclasses import dataclass, field, fields
from typing import Literal

import numpy as np

from psoba import geometry
from psoba.dense import checked_points
from psoba.errors import require_in
from psoba.manoeuvre import (
    node_points,
    pitch_angles,
    plane_spacing_m,
    segment_lengths,
    windowed_turns,
)
from psoba.planner import Plan
from psoba.scene import Scene

from .polyline import polyline_minimum

CheckKind = Literal["min", "max"]

# id → display name of every check this module and the pipeline make, in report order
CHECKS: dict[str, str] = {
    "plan_feasible": "plan feasible",
    "planned_terrain_clearance": "planned terrain clearance",
    "planned_ceiling": "planned altitude under the ceiling",
    "planned_service_ceiling": "planned altitude under service ceiling",
    "planned_building_distance": "planned distance to buildings",
    "planned_no_fly_distance": "planned distance to no-fly zones",
    "planned_threat_distance": "planned distance to threats",
    "path_pitch": "path pitch (Eq. 6)",
    "path_turn": "path turn angle (Eq. 5)",
    "min_segment_length": "minimum segment length (Eq. 7)",
    "flight_logged": "flight logged",
    "crash_or_loss_of_control": "no crash or loss of control",
    "flight_finite": "no NaN in the flight",
    "flown_terrain_clearance": "flown terrain clearance",
    "flown_ceiling": "flown altitude under the ceiling",
    "flown_service_ceiling": "flown altitude under service ceiling",
    "flown_building_distance": "flown distance to buildings",
    "flown_no_fly_distance": "flown distance to no-fly zones",
    "flown_threat_distance": "flown distance to threats",
    "flown_tilt": "flown tilt",
    "body_rates": "body rates (roll, pitch)",
    "yaw_rate": "yaw rate",
    "climb_rate": "climb rate",
    "descent_rate": "descent rate",
    "cross_track": "cross-track error",
    "motor_saturation": "motor saturation time",
    "battery_reserve": "battery reserve at landing",
    "mean_wind": "mean wind within the vehicle's limit",
    "goal_reached": "goal reached",
}
assert len(set(CHECKS.values())) == len(CHECKS), "two checks share a display name"
# the checks of the flown distance to each kind of obstacle
FLOWN_OBSTACLE_CHECKS = (
    "flown_building_distance",
    "flown_no_fly_distance",
    "flown_threat_distance",
)


def _slug(name: str) -> str:
    """An id from a name: "gate plan.length_m ≥ -1.5" → "gate_plan_length_m_ge_minus_1_5" (the
    bound's side and sign kept, so that a min and a max gate of one value differ)."""
    words = name.lower().replace("≥", " ge ").replace("≤", " le ")
    words = re.sub(r"(?<![0-9a-z])[-−](?=[0-9.])", " minus ", words)
    return re.sub(r"[^0-9a-z]+", "_", words).strip("_")


@dataclass(frozen=True)
class CheckResult:
    """One check. ``value`` compared with ``limit`` (``kind``: value must be ≤ limit for "max",
    ≥ for "min"); ``where`` (x, y, z) and ``when`` (s) of the worst case; ``extra``: further
    numbers of the check by name (e.g. ``rms`` of the cross-track error, in ``unit``);
    ``detail``: text for people only.

    ``id`` is the check's stable name (``CHECKS``); results made elsewhere (gates, baseline
    comparisons) may leave it out, and it is then made from ``name``.
    """

    name: str
    passed: bool
    value: float
    limit: float
    unit: str
    kind: CheckKind
    where: tuple[float, float, float] | None = None
    when: float | None = None
    detail: str = ""
    id: str = field(default="", kw_only=True)
    extra: Mapping[str, float] = field(default_factory=dict, kw_only=True, hash=False)

    def __post_init__(self) -> None:
        if self.kind not in ("min", "max"):
            raise ValueError(f"check {self.name!r}: kind {self.kind!r} is not 'min' or 'max'")
        if not self.id:
            object.__setattr__(self, "id", _slug(self.name))

    def as_dict(self) -> dict:
        d = {"id": self.id}
        d |= {f.name: getattr(self, f.name) for f in fields(self) if f.name != "id"}
        for k in ("value", "limit"):
            d[k] = _finite_or_none(d[k])
        d["where"] = list(self.where) if self.where is not None else None
        d["extra"] = {k: _finite_or_none(v) for k, v in self.extra.items()}
        return d


def _finite_or_none(v):
    return None if (isinstance(v, float) and not math.isfinite(v)) else v


def check(
    check_id: str,
    passed: bool,
    value: float,
    limit: float,
    unit: str,
    kind: CheckKind,
    where: tuple[float, float, float] | None = None,
    when: float | None = None,
    detail: str = "",
    extra: Mapping[str, float] | None = None,
) -> CheckResult:
    """The result of check ``check_id`` (a key of ``CHECKS``), named from the table."""
    return CheckResult(
        CHECKS[check_id],
        bool(passed),
        value,
        float(limit),
        unit,
        kind,
        where,
        when,
        detail,
        id=check_id,
        extra=dict(extra or {}),
    )


# the maker's maximum wind is a sustained wind: the check takes its largest mean over this long
# (the US National Weather Service's sustained wind is a 1-minute mean)
SUSTAINED_S = 60.0

# What each limit can sensibly be (a gates file's [limits] is checked against it when read).
LIMIT_RANGES: dict[str, tuple[float, float]] = {
    "min_clearance_m": (0.0, 1000.0),
    "ceiling_agl_m": (0.0, 10000.0),
    "flown_clearance_frac": (0.0, 1.0),
    "obstacle_margin_m": (0.0, 1000.0),
    "max_pitch_deg": (0.0, 90.0),
    "max_turn_deg": (0.0, 180.0),
    "min_segment_m": (0.0, 1000.0),
    "max_tilt_deg": (0.0, 90.0),
    "max_rate_deg_s": (0.0, 2000.0),
    "max_yaw_rate_deg_s": (0.0, 2000.0),
    "max_climb_mps": (0.0, 60.0),
    "max_descent_mps": (0.0, 60.0),
    "max_cross_track_m": (0.0, 1000.0),
    "max_motor_saturation_frac": (0.0, 1.0),
    "goal_tolerance_m": (0.0, 1000.0),
    "min_battery_reserve_frac": (0.0, 1.0),
    "max_wind_mps": (0.0, 100.0),
    "max_altitude_amsl_m": (0.0, 10000.0),
}
# the limits that are the vehicle's (flightsim.vehicles.VehicleSpec): FlyLimits.for_vehicle
VEHICLE_LIMITS = {
    "max_tilt_deg": "max_tilt_deg",
    "max_rate_deg_s": "max_rate_deg_s",
    "max_yaw_rate_deg_s": "max_yaw_rate_deg_s",
    "max_climb_mps": "max_climb_mps",
    "max_descent_mps": "max_descent_mps",
    "max_wind_mps": "max_wind_mps",
    "max_altitude_amsl_m": "service_ceiling_m",  # inf (none published): None
}


@dataclass(frozen=True)
class FlyLimits:
    """The limits the checks apply. ``None`` takes the scene's value (clearance, ceiling);
    ``max_altitude_amsl_m``, the vehicle's service ceiling above sea level, is None without one
    (no check)."""

    min_clearance_m: float | None = None
    ceiling_agl_m: float | None = None
    flown_clearance_frac: float = 0.5
    obstacle_margin_m: float = 0.0
    max_pitch_deg: float = 30.0
    max_turn_deg: float = 60.0
    min_segment_m: float = 1.0
    max_tilt_deg: float = 35.0
    max_rate_deg_s: float = 220.0
    max_yaw_rate_deg_s: float = 120.0
    max_climb_mps: float = 4.0
    max_descent_mps: float = 3.0
    max_cross_track_m: float = 5.0
    max_motor_saturation_frac: float = 0.05
    goal_tolerance_m: float = 2.0
    min_battery_reserve_frac: float = 0.25
    max_wind_mps: float = 10.0
    max_altitude_amsl_m: float | None = None

    @classmethod
    def for_vehicle(cls, spec, **overrides) -> FlyLimits:
        """The limits with the vehicle's own (``VEHICLE_LIMITS``) from its spec, then
        ``overrides``."""
        own = {k: getattr(spec, v) for k, v in VEHICLE_LIMITS.items()}
        own = {k: v if math.isfinite(v) else None for k, v in own.items()}
        return cls(**(own | overrides))

    def __post_init__(self) -> None:
        for f in fields(self):
            v = getattr(self, f.name)
            if v is None and f.name in ("min_clearance_m", "ceiling_agl_m", "max_altitude_amsl_m"):
                continue
            low, high = LIMIT_RANGES[f.name]
            require_in(v, f"limit {f.name}", low, high)

    @staticmethod
    def names() -> list[str]:
        return [f.name for f in fields(FlyLimits)]


def _worst(values: np.ndarray, pts: np.ndarray, times: np.ndarray | None, largest: bool):
    k = int(np.argmax(values) if largest else np.argmin(values))
    where = tuple(float(v) for v in pts[k])
    when = float(times[k]) if times is not None else None
    return float(values[k]), where, when


# the planner's tolerance (psoba.cost): a depth of 1 µm is not a violation
def _max_check(
    key, values, limit, unit, pts, times=None, detail="", extra=None, tol=1e-6
) -> CheckResult:
    v, where, when = _worst(values, pts, times, largest=True)
    return check(key, v <= limit + tol, v, limit, unit, "max", where, when, detail, extra)


def _min_check(key, values, limit, unit, pts, times=None, detail="", extra=None) -> CheckResult:
    v, where, when = _worst(values, pts, times, largest=False)
    return check(key, v >= limit - 1e-6, v, limit, unit, "min", where, when, detail, extra)


# ------------------------------------------------------------------ geometry
def required_clearance(scene: Scene, pts: np.ndarray, d_min: float) -> np.ndarray:
    """min(d_min, agl_S + |p − S|_h, agl_E + |p − E|_h) for points (K, 3)."""
    m = scene.mission
    ds = geometry.horizontal_distance(pts, m.start_m) + m.start_agl_m
    dg = geometry.horizontal_distance(pts, m.goal_m) + m.goal_agl_m
    return np.minimum(np.minimum(ds, dg), d_min)


def building_distance(scene: Scene, pts: np.ndarray) -> np.ndarray:
    """Signed distance (m) from points (K, 3) to the nearest building (box or footprint prism):
    negative inside."""
    return scene.building_distance(pts)


def no_fly_distance(scene: Scene, pts: np.ndarray) -> np.ndarray:
    """Signed distance (m) to the nearest no-fly zone (cylinder, cone or prism; horizontal for
    a cone's side)."""
    return scene.no_fly_distance(pts)


def threat_distance(scene: Scene, pts: np.ndarray) -> np.ndarray:
    """Distance (m) to the nearest threat radius (negative inside)."""
    return geometry.threats_signed_distance(scene.threats, pts)


# ------------------------------------------------------------------ checks
def plan_checks(scene: Scene, plan: Plan, lim: FlyLimits) -> list[CheckResult]:
    """Checks of the planned (smoothed) curve: clearance, obstacles, ceiling, Eqs. 5–7."""
    d_min = scene.airspace.min_clearance_m if lim.min_clearance_m is None else lim.min_clearance_m
    ceiling = scene.airspace.ceiling_agl_m if lim.ceiling_agl_m is None else lim.ceiling_agl_m
    c = plan.curve
    dense = checked_points(c, scene)  # the terrain between samples too (psoba.dense)
    clear = scene.terrain.clearance(dense)
    out = [
        _min_check(
            "planned_terrain_clearance",
            clear,
            d_min,
            "m",
            dense,
            detail="the plan runs between the take-off and landing points, at d_min or more",
        ),
        _max_check("planned_ceiling", clear, ceiling, "m AGL", dense),
    ]
    if lim.max_altitude_amsl_m is not None:
        out.append(
            _max_check("planned_service_ceiling", c[:, 2], lim.max_altitude_amsl_m, "m AMSL", c)
        )
    out += _obstacle_checks("planned", scene, c, None, lim.obstacle_margin_m, between=True)
    out += manoeuvre_checks(scene, plan, lim)
    return out


def manoeuvre_checks(scene: Scene, plan: Plan, lim: FlyLimits) -> list[CheckResult]:
    """Eqs. 5–7 on the flown curve (psoba/manoeuvre.py): the pitch of every chord and the turn
    over one segment's length Δ of the dense polyline the plan carries (whose steepest chord is
    its curve's steepest tangent), and the distance between the curve's points of consecutive
    nodes."""
    mp = plan.manoeuvre_polyline
    spacing = plane_spacing_m(scene, plan.params.n_nodes)
    nps = node_points(plan.nodes, plan.params.degree)
    mid = 0.5 * (mp[1:] + mp[:-1])
    return [
        _max_check("path_pitch", np.degrees(pitch_angles(mp)), lim.max_pitch_deg, "deg", mid),
        _max_check(
            "path_turn",
            np.degrees(windowed_turns(mp, spacing)),
            lim.max_turn_deg,
            "deg",
            mp[1:],
            detail=f"over {spacing:.2f} m of track",
        ),
        _min_check("min_segment_length", segment_lengths(nps), lim.min_segment_m, "m", nps[1:]),
    ]


def _obstacle_checks(
    prefix, scene, pts, times, margin, with_values=False, reach_m=0.0, between=False
) -> list:
    """The distance checks of every kind of obstacle the scene has, less ``reach_m`` (the flown
    track: the rotor radius); with ``with_values``, each as (check, per-point signed distances);
    with ``between``, the least distance along the polyline ``pts``, between its samples too
    (``validation.polyline``: a wall thinner than the samples' spacing, a corner cut between
    two of them)."""
    out = []
    for kind, fn, present, lipschitz in (
        ("building_distance", building_distance, scene.buildings or len(scene.building_prisms), 1.0),
        ("no_fly_distance", no_fly_distance, scene.no_fly or len(scene.no_fly_prisms), _cone_slope(scene)),
        ("threat_distance", threat_distance, scene.threats, 1.0),
    ):  # fmt: skip
        if present:
            d = fn(scene, pts) - reach_m
            at, values = pts, d
            if between:
                m = polyline_minimum(lambda q, fn=fn: fn(scene, q) - reach_m, pts, d, lipschitz)
                if m.value < np.nanmin(d):  # the least lies between two samples
                    at, values = np.vstack([pts, m.point]), np.append(d, m.value)
            c = _min_check(f"{prefix}_{kind}", values, margin, "m", at, times)
            out.append((c, d) if with_values else c)
    return out


def _cone_slope(scene: Scene) -> float:
    """How fast the no-fly distance can change a metre moved: 1, or more beside a cone's
    slanted side, whose horizontal distance also changes with the height."""
    k = [
        z.radius_m / (z.top_m - z.base_m)
        for z in scene.no_fly
        if z.shape == "cone" and math.isfinite(z.top_m)
    ]
    return math.sqrt(1.0 + max(k) ** 2) if k else 1.0


def verdict(checks: list[CheckResult]) -> str:
    return "flyable" if all(c.passed for c in checks) else "unflyable"


def battery_checks(log, lim: FlyLimits) -> list[CheckResult]:
    """The pack's charge left at the end against the reserve, and the mean horizontal wind met
    (|mean of the wind|, turbulence included) against the vehicle's maximum wind."""
    out = []
    if len(log.t) and math.isfinite(log.battery_remaining_frac):
        left = float(log.battery_remaining_frac)
        out.append(
            check(
                "battery_reserve",
                left >= lim.min_battery_reserve_frac - 1e-9,
                left,
                lim.min_battery_reserve_frac,
                "fraction",
                "min",
                tuple(float(v) for v in log.pos[-1]),
                float(log.t[-1]),
                extra={
                    "energy_used_wh": float(log.energy_used_wh),
                    "min_voltage_v": float(log.min_battery_voltage_v),
                },
            )
        )
    if len(log.t):
        v, k, whole = sustained_wind(log.t, log.wind)
        detail = f"the largest {SUSTAINED_S:g} s mean; the whole flight's {whole:.2f} m/s"
        where = tuple(float(x) for x in log.pos[k])
        c = check("mean_wind", v <= lim.max_wind_mps + 1e-9, v, lim.max_wind_mps, "m/s", "max",
                  where, float(log.t[k]), detail, {"flight_mean_mps": whole})  # fmt: skip
        out.append(c)
    return out


def sustained_wind(t: np.ndarray, wind: np.ndarray) -> tuple[float, int, float]:
    """(the largest horizontal mean of the wind over ``SUSTAINED_S`` of flight, the sample that
    window ends at, the whole flight's mean) from the logged samples: a wind of the vehicle's
    limit held for minutes must not pass because the rest of the flight was calm."""
    w = np.asarray(wind, dtype=float)[:, :2]
    whole = float(np.hypot(*w.mean(axis=0)))
    n = len(t)
    dt = float(np.median(np.diff(t))) if n > 1 else 0.0
    win = n if dt <= 0.0 else min(n, max(1, round(SUSTAINED_S / dt)))
    c = np.vstack([np.zeros((1, 2)), np.cumsum(w, axis=0)])
    speeds = np.hypot(*((c[win:] - c[:-win]) / win).T)
    k = int(np.argmax(speeds))
    return float(speeds[k]), k + win - 1, whole


def flight_checks(
    scene: Scene, log, lim: FlyLimits, wind=None, footprint=None
) -> list[CheckResult]:
    """Checks of the flown track and the vehicle's state: :func:`validation.flown.flight_checks`."""
    from .flown import flight_checks as flown_checks

    return flown_checks(scene, log, lim, wind, footprint)
