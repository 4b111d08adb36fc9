"""What the ``validate`` command prints for people: the scene, the plan, the flight, its
weather and its navigation, the table of checks."""

from __future__ import annotations

import math
from collections.abc import Sequence

from .weather_text import _n, describe_wind, w20_warning


def thin_warning(scene) -> str | None:
    """One line naming the obstacles narrower than the planner's sample spacing (the cost's
    samples, 2·|SE| over their number, ``psoba.cost.CostModel.default_samples``), which the planner may
    pass through unseen; the planned and flown checks measure them between samples too. None
    when there are none."""
    from psoba.cost import CostModel

    L0 = math.dist(scene.mission.takeoff_m, scene.mission.landing_m)
    sizes = scene.obstacle_widths()
    if not sizes or L0 <= 0.0:
        return None
    spacing = 2.0 * L0 / CostModel.default_samples(scene)
    thin = sorted((w, name) for name, w in sizes if w < spacing)
    if not thin:
        return None
    named = ", ".join(f"{name} {_n(w)} m" for w, name in thin[:3])
    more = f" and {len(thin) - 3} more" if len(thin) > 3 else ""
    return (
        f"{len(thin)} obstacle(s) narrower than the planner's sample spacing ({_n(spacing)} m): "
        f"{named}{more}; a plan may pass through them unseen (the checks measure between samples)"
    )


def _fmt_km(m: float) -> str:
    return f"{m / 1000:.2f} km" if m >= 1000 else f"{m:.1f} m"


def describe_sensors(scene, profile) -> str:
    """The sensor profile flown, what it is and where it comes from: ``rtk: … (the scene's)``,
    ``standard: … (the default)``, ``ideal: … (from --sensors; the scene's: rtk)``."""
    own = scene.sensors.profile
    if profile.name == own:
        where = "the scene's"
    elif not own and profile.name == "standard":
        where = "the default"
    else:
        where = f"from --sensors; the scene's: {own or 'standard, the default'}"
    return f"{profile.name}: {profile.description} ({where})"


def scene_summary(scene, wind=None, sensors=None, load=None, limits=None) -> str:
    """A short, honest description of a scene, for people; ``wind`` is the weather flown when the
    command line replaces the scene's; ``sensors`` the sensor profile flown; ``load`` the vehicle
    (``flightsim.vehicles.Loadout``); ``limits`` the checks' (``FlyLimits``), whose differences
    from the scene's and the vehicle's (a gates file's ``[limits]``) get a line."""
    import numpy as np

    from psoba.gis import grid_north_text, place_text
    from psoba.scene import survey_straight_line

    t = scene.terrain
    lo, hi = t.elevation_range_m
    ny, nx = t.shape
    xs = np.linspace(t.bounds[0], t.bounds[2], nx)
    ys = np.linspace(t.bounds[1], t.bounds[3], ny)
    grid = np.stack(np.meshgrid(xs, ys), axis=-1).reshape(-1, 2)
    max_slope = math.degrees(float(t.slope(grid).max()))
    line = survey_straight_line(scene)
    m = scene.mission
    air = scene.airspace
    flown = scene.wind if wind is None else wind
    ceiling = "none" if math.isinf(air.ceiling_agl_m) else f"{air.ceiling_agl_m:g} m above ground"
    w20, thin = w20_warning(flown), thin_warning(scene)
    rows = [
        f"scene      {scene.name}  ({scene.path})",
        f"           {scene.description}" if scene.description else None,
        f"terrain    {t.source}: {_fmt_km(t.width_m)} × {_fmt_km(t.depth_m)}, {nx} × {ny} nodes at {t.dx_m:.1f} × {t.dy_m:.1f} m",
        f"elevation  {lo:.1f} to {hi:.1f} m (relief {hi - lo:.1f} m), steepest slope {max_slope:.0f}°",
        f"nodata     {t.filled_cells} nodes filled by interpolation"
        if t.filled_cells
        else "nodata     none",
        f"origin     (0, 0) m, the DEM window's south-west corner, at {place_text(t, (0.0, 0.0))}{grid_north_text(t)}"
        if place_text(t, (0.0, 0.0))
        else None,
        f"start      ({m.start_m[0]:.1f}, {m.start_m[1]:.1f}) m, ground {m.start_m[2] - m.start_agl_m:.1f} m, {m.start_agl_m:g} m above it"
        + _raised(t, m.start_m, m.start_m[2] - m.start_agl_m)
        + (f"; {place_text(t, m.start_m)}" if place_text(t, m.start_m) else ""),
        f"goal       ({m.goal_m[0]:.1f}, {m.goal_m[1]:.1f}) m, ground {m.goal_m[2] - m.goal_agl_m:.1f} m, {m.goal_agl_m:g} m above it"
        + _raised(t, m.goal_m, m.goal_m[2] - m.goal_agl_m)
        + (f"; {place_text(t, m.goal_m)}" if place_text(t, m.goal_m) else ""),
        f"airspace   ceiling {ceiling}, minimum clearance {air.min_clearance_m:g} m, cruise {m.cruise_speed_mps:g} m/s",
        f"vehicle    {describe_vehicle(load)}{_vehicle_from(scene, load)}"
        if load is not None
        else None,
        f"limits     {own}" if (own := limits_set(limits, load)) else None,
        f"obstacles  {len(scene.buildings) + len(scene.building_prisms)} building(s), {len(scene.no_fly) + len(scene.no_fly_prisms)} no-fly zone(s), {len(scene.threats)} threat source(s)",
        f"weather    {describe_wind(scene.wind)}"
        if wind is None
        else f"weather    {describe_wind(wind)} (from --wind; the scene's: {describe_wind(scene.wind)})",
        f"air        {air_text(scene)}",
        f"warning    {hot}" if (hot := air_warning(scene)) else None,
        f"warning    {w20}" if w20 else None,
        f"warning    {thin}" if thin else None,
        f"sensors    {describe_sensors(scene, sensors)}" if sensors is not None else None,
        f"direct     {_fmt_km(line.length_m)} straight line ({_fmt_km(line.horizontal_m)} horizontal, {line.climb_m:+.1f} m): "
        f"{_share(line.under_terrain_frac)} of it under the terrain (up to {line.max_depth_m:.1f} m deep), "
        f"{line.in_buildings_m:.1f} m through buildings, {line.in_no_fly_m:.1f} m through no-fly zones, "
        f"{line.in_threats_m:.1f} m inside threat radii",
    ]
    return "\n".join(r for r in rows if r is not None)


def _vehicle_from(scene, load) -> str:
    """`` (from --vehicle; the scene's: m300class with 2 kg of payload, not carried)`` where the
    vehicle flown is not the scene's own model, else ""."""
    from flightsim.parts import scene_model

    choice, own = getattr(scene, "vehicle", None), scene_model(scene)
    if load.spec.name == own:
        return ""
    payload = choice.payload_kg if choice is not None else 0.0
    left = f" with {payload:g} kg of payload, not carried" if payload else ""
    return f" (from --vehicle; the scene's: {own}{left})"


AIR_WARN_K = 10.0  # an offset from the standard atmosphere worth a warning


def _isa_offset(scene) -> tuple[float, float, float]:
    """(the take-off air °C, the ISA's there °C, the offset K)."""
    from flightsim.atmosphere import temperature_offset_k

    m, t = scene.mission, scene.weather.temperature_c
    d = temperature_offset_k(t, m.start_m[2] - m.start_agl_m)
    return t, t - d, d


def air_text(scene) -> str:
    """``15 °C at the take-off point (ISA there 13.0 °C: ISA+2.0 K)``."""
    t, isa, d = _isa_offset(scene)
    return f"{t:g} °C at the take-off point (the standard atmosphere there {isa:.1f} °C: ISA{d:+.1f} K)"


def air_warning(scene) -> str:
    """A warning where the take-off air is far from the standard atmosphere's (a default 15 °C
    on a high plateau), which drives the barometer's scale error and the pack's temperature."""
    t, _, d = _isa_offset(scene)
    if abs(d) < AIR_WARN_K:
        return ""
    return (
        f"the air at the take-off point, {t:g} °C, is ISA{d:+.0f} K there: the barometer reads "
        f"climbs {100 * abs(d) / (288.15 + d):.0f} % {'short' if d > 0 else 'long'} and the "
        "pack is cooled by that air; if it is not the day's, give the day's in [weather] "
        "temperature_c (15 °C when not given)"
    )


def _raised(t, p, ground: float) -> str:
    """`` (the DEM's own surface 200.0 m: …)`` where the terrain is raised above it there."""
    if t.ground is None:
        return ""
    import numpy as np

    own = float(t.ground_height(np.asarray([p[:2]], dtype=float))[0])
    if ground - own < 0.05:
        return ""
    return (
        f" (the DEM's own surface {own:.1f} m: the terrain lies {ground - own:.1f} m above it "
        "here, never below its cells; mission.plan's home is the DEM's own)"
    )


def describe_vehicle(load) -> str:
    """The vehicle flown in one line: its name, masses, charge and service ceiling."""
    s = load.spec
    top = f"{s.service_ceiling_m:g} m above sea level" if s.has_ceiling else "none published"
    return (
        f"{s.name}, {s.description}; flown at {load.mass_kg:g} kg with {load.payload_kg:g} kg "
        f"of payload, pack at {100 * load.battery_soc:g} %; service ceiling {top}"
    )


def limits_set(limits, load) -> str:
    """The checks' limits that differ from the scene's and the vehicle's (a gates file's), as
    ``name = value``; "" when none does."""
    if limits is None or load is None:
        return ""
    from dataclasses import fields

    from .checks import FlyLimits

    own = FlyLimits.for_vehicle(load.spec)
    diff = [f"{f.name} = {getattr(limits, f.name):g}" for f in fields(limits)
            if getattr(limits, f.name) != getattr(own, f.name) and getattr(limits, f.name) is not None]  # fmt: skip
    return (
        f"from the gates file, checked instead of the scene's and the vehicle's: {', '.join(diff)}"
        if diff
        else ""
    )


def _share(frac: float) -> str:
    """A fraction as a whole percentage, ``< 1 %`` above 0 and below 1 %, ``> 99 %`` above
    99 % and below 100 % (none rounds to a 0 or 100 it is not)."""
    pct = 100.0 * frac
    if 0.0 < pct < 1.0:
        return "< 1 %"
    if 99.0 < pct < 100.0:
        return "> 99 %"
    return f"{pct:.0f} %"


def plan_summary(p) -> str:
    t = p.terms_smoothed
    note = getattr(p, "nodes_note", "")
    rows = [
        f"plan       {p.algorithm.upper()}, seed {p.seed}, population {p.params.pop}, {p.iterations} iterations, "
        f"{p.params.n_nodes} nodes: {p.nfev} evaluations in {p.plan_time_s:.2f} s, best last improved at iteration {p.final_iteration}",
        f"nodes      {note}" if note else None,
        f"cost       {p.cost:.4f} (fuel {t['fuel']:.3f}, altitude {t['altitude']:.3f}, collision {t['collision']:.3f}, manoeuvre {t['manoeuvre']:.3f})",
        f"path       {_fmt_km(p.length_m)} smoothed, max turn {p.max_turn_deg:.1f}°, max pitch {p.max_pitch_deg:.1f}°, "
        f"{'NOT feasible' if not p.feasible else 'feasible' if p.manoeuvre_ok else 'feasible, over its manoeuvre limits'}: {p.message}",
    ]
    return "\n".join(r for r in rows if r is not None)


def _cause(checks) -> str:
    """The cause of an early end of the flight (its check's detail), or ``""``."""
    for c in checks:
        if c.id == "crash_or_loss_of_control" and not c.passed:
            return c.detail
    return ""


def _cut_short(c) -> bool:
    from .flown import cut_short

    return cut_short(c)


def flight_height_agl(log) -> float | None:
    """The flight's mean height above the terrain under it, m (None without a log or samples)."""
    import numpy as np

    if log is None:
        return None
    c = np.asarray(log.clearance, dtype=float)
    c = c[np.isfinite(c)]
    return float(c.mean()) if len(c) else None


def flight_summary(log, wind, checks=()) -> str:
    """The flight in one line: how it ended (the cause first, when it ended early: ``checks``),
    how long, how fast, in what weather; and a line on what it navigated by
    (:func:`navigation_summary`)."""
    factor = log.duration_s / max(log.wall_time_s, 1e-9)
    ending = _cause(checks) or f"{log.status.value}: {log.message}"
    height = flight_height_agl(log)
    return (
        f"flight     {ending}; {log.duration_s:.1f} s flown in "
        f"{log.wall_time_s:.1f} s ({factor:.0f}× real time), "
        f"wind: {describe_wind(wind, height, log.duration_s)}\n"
        + navigation_summary(log.sensors, log.nav_summary())
    )


def _m(v) -> str:
    """A navigation error for people: three significant figures, ``n/a`` when not measured."""
    return "n/a" if v is None or not math.isfinite(v) else f"{v:.3g}"


def _pct(v) -> str:
    return "n/a" if v is None or not math.isfinite(v) else f"{100 * v:.0f} %"


def navigation_summary(profile: str, nav: dict | None) -> str:
    """``navigation rtk sensors: position error 0.0213 m RMS (horizontal up to 0.0412 m, …)``
    and the filter's consistency (its NEES against the 95 % bounds) on a second line; for
    ``ideal`` (``nav`` None), that the controller flew on the true state."""
    if nav is None:
        return f"navigation {profile} sensors: the controller flew on the true state"
    lo, hi = nav["nees_bounds"]
    return (
        f"navigation {profile} sensors: position error {_m(nav['rms_position_error_m'])} m RMS "
        f"(horizontal up to {_m(nav['max_horizontal_error_m'])} m, vertical up to "
        f"{_m(nav['max_vertical_error_m'])} m), velocity {_m(nav['rms_velocity_error_mps'])} m/s "
        f"RMS, attitude up to {_m(nav['max_attitude_error_deg'])}°\n"
        f"           filter NEES {_m(nav['nees_mean'])} on average, "
        f"{_pct(nav['nees_in_bounds_frac'])} of the flight within its 95 % bounds "
        f"[{_m(lo)}, {_m(hi)}]: "
        + ("consistent" if nav["consistent"] else "NOT consistent")
        + _beyond(nav)
    )


def _beyond(nav: dict) -> str:
    """The position axes beyond their 3σ for more than the filter's consistency allows."""
    from flightsim.log import BEYOND_3SIGMA_MAX

    far = [
        f"{a} {_pct(v)}"
        for a, v in zip(("east", "north", "up"), nav.get("beyond_3sigma_frac", ()), strict=False)
        if v > BEYOND_3SIGMA_MAX
    ]
    return f" (beyond its 3σ: {', '.join(far)} of the flight)" if far else ""


def verdict_line(verdict: str, checks, gates_hold: bool = True, notes: Sequence[str] = ()) -> str:
    """``verdict    UNFLYABLE: lost control in … (11 checks cut short by it)``; for a flyable
    verdict, ``but a gate failed`` when one did, and ``notes`` (what its dispersed flights
    say) after it."""
    line = f"verdict    {verdict.upper()}"
    cause = _cause(checks)
    if cause:
        cut = sum(_cut_short(c) for c in checks)
        line += f": {cause}" + (f"; {cut} check(s) cut short by it" if cut else "")
    elif verdict == "flyable":
        line += ", but a gate failed" if not gates_hold else ""
        line += "".join(f"; {n}" for n in notes if n)
    return line


def _digits(v: float, limit: float, passed: bool) -> int:
    """3 decimals, more for a failed value that would print as its limit."""
    d = 3
    while not passed and d < 12 and round(v, d) == round(limit, d):
        d += 1
    return d


def _value(v: float, limit: float = math.nan, passed: bool = True) -> str:
    """The value to 3 decimals, more for a failed one that would print as its limit."""
    if abs(v) >= 1e6 or not math.isfinite(v):
        return f"{v:10.3g}"
    return f"{v:10.{_digits(v, limit, passed)}f}"


def _limit(c) -> str:
    """The limit to 4 significant digits, or to the failed value's decimals when it has more."""
    d = _digits(c.value, c.limit, c.passed) if math.isfinite(c.value) else 3
    return f"{c.limit:<9.4g}" if d == 3 or not math.isfinite(c.limit) else f"{c.limit:<9.{d}f}"


def check_table(results) -> str:
    """One row a check: ``ok``, ``FAIL``, or ``cut`` for a check cut short by an early end of
    the flight (its failure is the cause's doing)."""
    rows = []
    for c in results:
        cut = _cut_short(c) and not c.passed
        mark = "ok  " if c.passed else "cut " if cut else "FAIL"
        op = {"max": "≤", "min": "≥"}.get(c.kind, "=")
        where = (
            f"  at ({c.where[0]:.0f}, {c.where[1]:.0f}, {c.where[2]:.0f})"
            if (c.where and not c.passed and not cut)
            else ""
        )
        when = f" t={c.when:.1f}s" if (c.when is not None and not c.passed and not cut) else ""
        after = f"  (after t={c.extra['cut_short_at_s']:.1f}s)" if cut else ""
        beyond = c.value > c.limit if c.kind == "max" else c.value < c.limit
        if c.passed and beyond and c.detail:  # passed by an allowance: say which
            after = f"  ({c.detail})"
        rows.append(
            f"  {mark} {c.name:38s} {_value(c.value, c.limit, c.passed)} {op} {_limit(c)} {c.unit}{where}{when}{after}"
        )
    return "\n".join(rows)
