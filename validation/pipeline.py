"""One validation run: plan, time-parametrise, fly, judge — and the report of it.

    outcome = run(scene, algorithm="psoba", seed=1)
    report = outcome.report           # the dict written as report.json

Seeds: the planner's ``default_rng(seed)``, the Dryden turbulence (``flightsim.turbulence``) ``seed``
(in a stream of its own),
the sensors' noise ``sensor_seed`` (default ``seed``): the same seeds, the same plan, flight, report.

Sensors: the controller flies on what a sensor profile (``flightsim.sensors``) lets its filter
estimate; the checks judge the true state. The profile is the command line's, else the scene's
``[sensors] profile``, else ``standard`` (:func:`scene_sensors`); ``ideal`` is the true state.

A flight may last ``psoba.scene.MAX_FLIGHT_S`` (an hour): a longer reference is refused before
it is flown (:func:`flight_reference`, an InputError: exit 2). The plan is made to the limits the
checks apply where they are stricter than the scene's (``validation.replan.planned_with``).

The report's fields are described in docs/design.md ("report.json"). Its ``format`` is 2; from 1:
    - every entry of ``checks`` has an ``id``, its stable name (``checks.CHECKS``; the display
      ``name`` may change, the id does not), and ``extra``, the check's further numbers by name
      (``cross_track``: ``rms``, m); the entries of ``gates`` have an ``id`` made from their name;
    - ``flight.crashed`` is true only for a crash (into the terrain or a building); before, it
      was true for any early end. A loss of control has its own ``flight.loss_of_control``;
      ``flight.terminated`` still covers every early end (crash, loss of control, divergence);
    - ``vehicle``: the vehicle flown (``model``, masses, the pack, the maker's limits used);
      ``flight.energy_used_Wh``, ``battery_remaining_frac``, ``min_battery_voltage_V``: its pack;
    - ``flight.mean_wind_mps``: the mean wind (the grid's x, y, z, m/s, turbulence included) the vehicle met;
    - ``weather.temperature_c``: the air at the take-off point; ``flight.battery_temperature_c``
      and ``flight.battery_takeoff_temperature_c``: the pack's cells at landing and take-off;
    - ``scene.path`` of a built-in scene is its place in the package (``psoba/scenes/paper.toml``),
      the same on every machine, not the absolute path of the installed file;
    - ``sensors``: the sensor profile flown (``SensorProfile.report()``, with its datasheets);
      ``flight.navigation``: the filter's errors and consistency (``null`` on ``ideal``);
    - the report is built from the checks' ids and fields (format 1 found checks by their
      display names and read the RMS cross-track back out of a ``detail`` text, rounded to
      1 mm; ``flight.rms_cross_track_m`` now has full precision); every metric key of format 1
      is still there with the same meaning, but for ``flight.crashed``.
"""

from __future__ import annotations

import math
import platform
import time
from dataclasses import asdict, dataclass, field, replace
from importlib import metadata
from pathlib import Path
from typing import Any

import numpy as np

from flightsim.parts import default_controller, make_vehicle, scene_loadout
from flightsim.sensors import SensorProfile, sensor_profile
from flightsim.sim import ExitStatus, FlightConfig, FlightLog, fly
from flightsim.trajectory import LAND_MPS, Reference, SpeedLimits, timed_reference
from flightsim.vehicles import Loadout
from psoba.dem_grid import filled_nodata
from psoba.errors import InputError
from psoba.gis import grid_convergence_deg
from psoba.planner import Plan, PlanParams, plan
from psoba.scene import BUILTIN_SCENES, MAX_FLIGHT_S, Scene, Wind, builtin_scene_path
from psoba.scene_ranges import ON_GROUND_M

from .checks import (
    FLOWN_OBSTACLE_CHECKS,
    CheckResult,
    FlyLimits,
    check,
    flight_checks,
    plan_checks,
    verdict,
)
from .cli_text import flight_height_agl
from .dossier_provenance import provenance
from .flown import cut_short
from .pads import check_ends_clear
from .preflight import require_flight
from .replan import planned_with
from .weather_text import turbulence_figures

REPORT_FORMAT = 2
DEFAULT_SENSORS = "standard"  # the profile of a scene that names none


@dataclass(frozen=True, eq=False)
class Outcome:
    scene: Scene
    algorithm: str
    seed: int
    plan: Plan
    reference: Reference | None
    log: FlightLog | None
    checks: tuple[CheckResult, ...]
    verdict: str
    wind: Wind
    limits: FlyLimits
    timings_s: dict[str, float] = field(default_factory=dict)
    vehicle: Loadout | None = None
    sensors: SensorProfile | None = None
    # dispersed flights' Robustness, or a replayed one's conditions (report.json's "dispersion")
    robustness: Any = None
    dispersion: dict[str, Any] | None = None
    # the plans flown when replanning (validation.replan.Attempt): report.json's "attempts"
    attempts: tuple = ()

    @property
    def report(self) -> dict[str, Any]:
        return build_report(self)


def scene_sensors(scene: Scene, name: str | None = None) -> SensorProfile:
    """The sensor profile flown: ``name`` (the command line's), else the scene's ``[sensors]
    profile``, else ``standard``; an unknown name is an InputError naming the known ones."""
    if name is not None:
        return sensor_profile(name)
    own = scene.sensors.profile
    if own is None:  # not given; a name given, even "", is checked
        return sensor_profile(DEFAULT_SENSORS)
    try:
        return sensor_profile(own)
    except InputError as exc:
        raise InputError(f"{scene.path or scene.name}: sensors.profile: {exc}") from None


def lands_on_ground(scene: Scene) -> bool:
    """Whether the flight ends touching down: a goal on the ground (less than ``ON_GROUND_M``
    above it), whose last metres its reference descends at the landing speed
    (``flightsim.trajectory.LAND_MPS``)."""
    return scene.mission.goal_agl_m < ON_GROUND_M


def flight_path(scene: Scene, p: Plan) -> np.ndarray:
    """The plan's curve with the vertical legs from the start up to it and from it down to the
    goal, where it begins or ends elsewhere (the take-off and landing points above a start or
    goal under the clearance, the plan's own or raised by a larger clearance planned with)."""
    m, c = scene.mission, p.curve
    start = [np.array([m.start_m])] if math.dist(m.start_m, c[0]) > 1e-6 else []
    goal = [np.array([m.goal_m])] if math.dist(m.goal_m, c[-1]) > 1e-6 else []
    return np.vstack([*start, c, *goal])


def flight_reference(path: np.ndarray, speed: SpeedLimits) -> Reference:
    """The timed reference of ``path``, refused (InputError) when it would take longer than
    ``MAX_FLIGHT_S`` to fly: first by the path's length at the cruise speed, a lower bound on
    the duration known before the reference (whose arrays grow with it) is built, then by the
    reference's own duration. The simulated time of a flight is then at most 1.5 × that + 30 s
    (flightsim's timeout)."""
    length = float(np.linalg.norm(np.diff(path, axis=0), axis=1).sum())
    fix = "give a faster mission.cruise_speed or a shorter mission"
    if length / speed.cruise_mps > MAX_FLIGHT_S:
        raise InputError(
            f"the flight would take at least {length / speed.cruise_mps:.0f} s ({length:.0f} m at "
            f"{speed.cruise_mps:g} m/s), more than the {MAX_FLIGHT_S:.0f} s a flight may last; {fix}"
        )
    ref = timed_reference(path, speed)
    if ref.duration_s > MAX_FLIGHT_S:
        raise InputError(
            f"the flight would take {ref.duration_s:.0f} s ({length:.0f} m at up to "
            f"{speed.cruise_mps:g} m/s, slower in climbs and turns), more than the "
            f"{MAX_FLIGHT_S:.0f} s a flight may last; {fix}"
        )
    return ref


def run(
    scene: Scene,
    algorithm: str = "psoba",
    seed: int = 1,
    params: PlanParams | None = None,
    wind: Wind | None = None,
    limits: FlyLimits | None = None,
    speed: SpeedLimits | None = None,
    flight: FlightConfig | None = None,
    plan_progress=None,
    flight_progress=None,
    vehicle: Loadout | None = None,
    sensors: SensorProfile | str | None = None,
    sensor_seed: int | None = None,
) -> Outcome:
    """Plan, fly and judge one mission (see the module docstring for the seeds); ``vehicle``:
    the vehicle flown (default: the scene's, ``flightsim.parts.scene_loadout``); ``sensors``:
    the sensor profile or its name (default: the scene's, :func:`scene_sensors`)."""
    profile = _profile(scene, sensors)  # an unknown name is refused before planning
    load = vehicle or scene_loadout(scene)
    lim = limits or FlyLimits.for_vehicle(load.spec)
    require_flight(scene, load, lim)  # before planning too
    ps, pp = planned_with(scene, params or PlanParams(), lim)  # to the limits it is judged by
    t = time.perf_counter()
    p = plan(ps, algorithm, pp, rng=seed, callback=plan_progress)
    plan_s = time.perf_counter() - t
    o = judge(
        scene, p, seed, wind, limits, speed, flight, flight_progress, load, profile, sensor_seed
    )
    o.timings_s["plan"] = plan_s
    return o


def judge(
    scene: Scene,
    p: Plan,
    seed: int = 1,
    wind: Wind | None = None,
    limits: FlyLimits | None = None,
    speed: SpeedLimits | None = None,
    flight: FlightConfig | None = None,
    flight_progress=None,
    vehicle: Loadout | None = None,
    sensors: SensorProfile | str | None = None,
    sensor_seed: int | None = None,
) -> Outcome:
    """Fly a plan (if it is feasible) with ``vehicle`` (default: the scene's) on ``sensors`` (a
    profile or its name; default: the scene's, :func:`scene_sensors`), their noise seeded with
    ``sensor_seed`` (default ``seed``), and check plan and flight; ``limits`` default to the
    vehicle's (``FlyLimits.for_vehicle``)."""
    profile = _profile(scene, sensors)
    load = vehicle or scene_loadout(scene)
    limits = limits or FlyLimits.for_vehicle(load.spec)
    wind = scene.wind if wind is None else wind
    timings: dict[str, float] = {}
    checks = list(plan_checks(scene, p, limits))
    ref = log = None
    if p.feasible:
        t = time.perf_counter()
        speed = speed or SpeedLimits(cruise_mps=scene.mission.cruise_speed_mps)
        if lands_on_ground(scene) and speed.land_mps is None:  # slowed to its touchdown
            speed = replace(speed, land_mps=LAND_MPS)
        ref = flight_reference(flight_path(scene, p), speed)
        craft = make_vehicle(scene, load=load)
        check_ends_clear(scene, craft.footprint)  # InputError: neither on the ground nor clear
        log = fly(
            craft,
            default_controller(craft),
            ref,
            scene,
            wind=wind,
            seed=seed,
            config=flight,
            progress=flight_progress,
            sensors=profile,
            sensor_seed=sensor_seed,
        )
        timings["flight"] = time.perf_counter() - t
        t = time.perf_counter()
        checks += flight_checks(scene, log, limits, wind, craft.footprint)
        timings["checks"] = time.perf_counter() - t
    else:
        checks.append(check("plan_feasible", False, 0.0, 1.0, "", "min", detail=p.message))
    return Outcome(
        scene, p.algorithm, seed, p, ref, log, tuple(checks), verdict(checks), wind, limits,
        timings, load, profile,
    )  # fmt: skip


def _profile(scene: Scene, sensors: SensorProfile | str | None) -> SensorProfile:
    return sensors if isinstance(sensors, SensorProfile) else scene_sensors(scene, sensors)


def _versions() -> dict[str, str]:
    out = {"python": platform.python_version()}
    for dist in ("psoba-flight", "numpy", "scipy", "jsbsim", "rerun-sdk", "control", "rasterio"):
        try:
            out[dist] = metadata.version(dist)
        except metadata.PackageNotFoundError:
            out[dist] = "not installed"
    return out


def _num(v):
    if isinstance(v, bool | int | str) or v is None:
        return v
    v = float(v)
    return v if math.isfinite(v) else None


def _json(v):
    """Nested dicts, lists and numbers made JSON-ready (not finite: ``None``)."""
    if isinstance(v, dict):
        return {str(k): _json(x) for k, x in v.items()}
    if isinstance(v, list | tuple | np.ndarray):
        return [_json(x) for x in v]
    return _num(v.item() if isinstance(v, np.generic) else v)


def _scene_path(sc: Scene) -> str:
    """A built-in scene's file by its place in the package; any other scene's as loaded."""
    for name in BUILTIN_SCENES:
        if sc.path and Path(sc.path) == builtin_scene_path(name):
            return f"psoba/scenes/{name}.toml"
    return sc.path


def _vehicle(load: Loadout | None) -> dict[str, Any] | None:
    if load is None:
        return None
    r = load.report()
    r["pack"] = {k: _num(v) for k, v in r["pack"].items()}
    return r


def build_report(o: Outcome) -> dict[str, Any]:
    """The report (``docs/design.md``, "report.json"), JSON-ready."""
    sc, p, log = o.scene, o.plan, o.log
    by = {c.id: c for c in o.checks}

    def val(check_id, key=None):
        c = by.get(check_id)
        if c is None:
            return None
        return _num(c.value if key is None else c.extra.get(key))

    flight = None
    if log is not None:
        obstacle = [by[k].value for k in FLOWN_OBSTACLE_CHECKS if k in by]
        goal = by.get("goal_reached")
        end = by.get("crash_or_loss_of_control")
        early = end is not None and not end.passed
        flight = {
            "cause": end.detail if early else None,
            "cut_short_at_s": val("crash_or_loss_of_control", "cut_short_at_s") if early else None,
            "cut_short_checks": [c.id for c in o.checks if cut_short(c)],
            "duration_s": _num(log.duration_s),
            "min_terrain_clearance_m": val("flown_terrain_clearance", "centre_min_m"),
            "min_obstacle_clearance_m": _num(min(obstacle)) if obstacle else None,
            "max_altitude_amsl_m": _num(float(np.nanmax(log.pos[:, 2]))) if len(log.t) else None,
            "max_path_pitch_deg": val("path_pitch"),
            "max_path_turn_deg": val("path_turn"),
            "max_tilt_deg": val("flown_tilt"),
            "max_body_rate_deg_s": val("body_rates"),
            "max_yaw_rate_deg_s": val("yaw_rate"),
            "max_climb_mps": val("climb_rate"),
            "max_descent_mps": val("descent_rate"),
            "max_cross_track_m": val("cross_track"),
            "rms_cross_track_m": val("cross_track", "rms"),
            "navigation": _json(log.nav_summary()),
            "motor_saturation_frac": _num(log.motor_saturation_frac),
            "energy_used_Wh": _num(log.energy_used_wh),
            "battery_remaining_frac": _num(log.battery_remaining_frac),
            "min_battery_voltage_V": _num(log.min_battery_voltage_v),
            "battery_temperature_c": _num(log.battery_temperature_c),
            "battery_takeoff_temperature_c": _num(log.battery_takeoff_temperature_c),
            "tilt_limit_frac": _num(log.tilt_limit_frac),
            "thrust_limit_frac": _num(log.thrust_limit_frac),
            "reached_goal": goal is not None and goal.passed,
            "crashed": log.status.crashed,
            "loss_of_control": log.status is ExitStatus.LOST_CONTROL,
            "exit_status": log.status.value,
            "terminated": bool(log.status.terminated),
            "truncated": bool(log.status.truncated),
            "message": log.message,
            "mean_wind_mps": [_num(v) for v in log.wind.mean(axis=0)] if len(log.t) else None,
            "cruise_speed_mps": _num(log.reference.limits.cruise_mps),
            "wall_time_s": _num(log.wall_time_s),
            "real_time_factor": _num(log.duration_s / log.wall_time_s) if log.wall_time_s else None,
        }
    m = sc.mission
    out = {
        "format": REPORT_FORMAT,
        "scene": {
            "name": sc.name,
            "path": _scene_path(sc),
            "terrain": sc.terrain.source,
            "extent_m": [_num(sc.terrain.width_m), _num(sc.terrain.depth_m)],
            "start_m": list(m.start_m),
            "goal_m": list(m.goal_m),
            "ceiling_agl_m": _num(sc.airspace.ceiling_agl_m),
            "min_clearance_m": _num(sc.airspace.min_clearance_m),
            "grid_convergence_deg": _num(grid_convergence_deg(sc.terrain)),
            "nodata_filled": filled_nodata(sc.terrain, o.plan.curve),
        },
        "vehicle": _vehicle(o.vehicle),
        "sensors": _json(o.sensors.report()) if o.sensors is not None else None,
        "algorithm": o.algorithm,
        "seed": o.seed,
        "versions": _versions(),
        "wind": {
            "steady_mps": list(o.wind.steady_mps),
            "turbulence": o.wind.turbulence,
            "turbulence_wind_mps": o.wind.turbulence_wind_mps,
            "turbulence_flown": turbulence_figures(o.wind, flight_height_agl(log)),
            "gusts": [asdict(g) for g in o.wind.gusts],
        },
        "weather": {"temperature_c": _num(sc.weather.temperature_c)},
        "plan": {
            "cost": _num(p.cost),
            "cost_terms": {
                k: _num(v)
                for k, v in p.terms_smoothed.items()
                if k not in ("feasible", "manoeuvre_ok", "total")
            },
            "cost_terms_raw": {
                k: _num(v)
                for k, v in p.terms_raw.items()
                if k not in ("feasible", "manoeuvre_ok", "total")
            },
            "feasible": p.feasible,
            "manoeuvre_ok": p.manoeuvre_ok,
            "constraints": p.params.constraints,
            "obstacle_margin_m": _num(p.params.margin_m),
            "violation": _num(p.violation),
            "violation_before": _num(p.violation_before),
            "breaches": [str(b) for b in p.breaches],
            "repaired": p.repaired,
            "repair_nfev": p.repair_nfev,
            "repair_time_s": _num(p.repair_time_s),
            "repair_message": p.repair_message or None,
            "length_m": _num(p.length_m),
            "plan_time_s": _num(p.plan_time_s),
            "iterations": p.iterations,
            "final_iteration": p.final_iteration,
            "nfev": p.nfev,
            "population": p.params.pop,
            "nodes": p.params.n_nodes,
            "nodes_note": p.nodes_note or None,
            "message": p.message,
            "violations": [
                {
                    "constraint": v.constraint,
                    "fraction": v.fraction,
                    "worst_m": v.worst_m,
                    "where_m": list(v.where_m),
                }
                for v in p.violations
            ],
        },
        "flight": flight,
        "limits": {k: _num(v) for k, v in asdict(o.limits).items()},
        "checks": [c.as_dict() for c in o.checks],
        "verdict": o.verdict,
        "timings_s": {k: _num(v) for k, v in o.timings_s.items()},
        "provenance": provenance(o),  # hashes, gains, seeds, the command (dossier_provenance)
    }
    out["attempts"] = [_json(a.entry) for a in o.attempts]  # validation.replan
    if o.dispersion is not None:
        out["dispersion"] = o.dispersion
    if o.robustness is not None:
        out["robustness"] = o.robustness.block
    return out
