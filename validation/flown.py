"""Checks of the flown track and the vehicle's state (``validation.checks.flight_checks``).

A flight that ends early (a crash, a loss of control, a divergence: ``ExitStatus.terminated``)
is judged by its cause first: the check ``crash_or_loss_of_control``, first of the flight's
checks, names it in words (``lost control in a 30 m/s wind from the west at t = 0.4 s``). The
other checks then judge a track that stops short of the goal, and whatever went wrong in the run-up
to the end is the cause's doing, not a failure of its own. That run-up is the final excursion:
from the first sample outside a check's limit after which the vehicle was never back within
every limit for ``RECOVERY_S`` (2 s, flightsim's loss-of-control window). A check that fails
only from there on is *cut short*: it still fails (``passed`` false, the measured ``value`` of
the whole track), with ``extra["cut_short_at_s"]`` the excursion's start and a ``detail`` that
says so. A check that also fails before the excursion is an independent failure. The cause is
a loss of control when the attitude (tilt, body rates) left its limits in the run-up, for a
crash only when that came before the ground or an obstacle came too close. Goal reached,
motor saturation and no NaN judge the whole flight and are cut short by an early end unless
their limit was already broken before the excursion.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from flightsim import atmosphere as air
from flightsim.atmosphere import density_altitude_m
from flightsim.footprint import Footprint, footprint_clearance
from flightsim.sim import ExitStatus, FlightLog
from flightsim.trajectory import cross_track
from flightsim.vehicle import Quadcopter
from psoba.scene import Scene, Wind

from .checks import (
    FLOWN_OBSTACLE_CHECKS,
    CheckResult,
    FlyLimits,
    _max_check,
    _obstacle_checks,
    battery_checks,
    check,
)
from .pads import airborne, flown_required_clearance, goal_allowance, goal_allowance_down
from .weather_text import weather_phrase

RECOVERY_S = 2.0
TOL = 1e-6  # the checks' tolerance (checks._max_check)
# a tilt this little over the limit while the controller holds its tilt limit is the limit held
# (its overshoot), not the attitude leaving it
TILT_HELD_DEG = 1.0


def _within(values: np.ndarray, limit: float, kind: str) -> np.ndarray:
    return values <= limit + TOL if kind == "max" else values >= limit - TOL


def _final_excursion(t: np.ndarray, ok: np.ndarray) -> int:
    """Index of the first sample of the final excursion: the last stretch outside a limit that
    runs into the end, the vehicle never back within every limit for RECOVERY_S in between;
    ``len(t)`` when the flight was within its limits up to RECOVERY_S before the end."""
    bad = np.flatnonzero(~ok)
    if len(bad) == 0 or t[-1] - t[bad[-1]] >= RECOVERY_S:
        return len(t)
    gaps = np.flatnonzero(np.diff(t[bad]) >= RECOVERY_S)
    return int(bad[gaps[-1] + 1] if len(gaps) else bad[0])


def flight_cause(
    log: FlightLog, wind: Wind, at_s: float, attitude_lost: bool, over: str = ""
) -> tuple[str, str]:
    """What ended a flight early, in words with the weather (``lost control in a 30 m/s wind
    from the west``), and the whole sentence: that, when, and how the simulation ended
    (``… at t = 0.3 s (diverged: the state became NaN at t = 8.65 s)``). A divergence after the
    vehicle's attitude left its limits is a loss of control; one with the vehicle within them
    is the simulation's. ``over``: what the vehicle met beyond its limits, said after the
    weather (``, beyond the vehicle's 15 m/s limit …``)."""
    status = log.status
    lost = status is ExitStatus.LOST_CONTROL or attitude_lost
    weather = weather_phrase(wind) + over
    if lost:
        what = f"lost control {weather}"
        if status is ExitStatus.LOST_CONTROL:
            ending = f"({log.message})"
        elif status is ExitStatus.DIVERGED:
            ending = f"({status.value}: {log.message})"
        else:
            ending = f"and {status.value} ({log.message})"
    elif status is ExitStatus.DIVERGED:
        what = f"the simulation diverged with the vehicle's attitude within its limits {weather}"
        ending = f"({log.message})"
    else:
        what, ending = f"{status.value} {weather}", f"({log.message})"
    return what, f"{what} at t = {at_s:.1f} s {ending}"


def thrust_phrase(scene: Scene, log: FlightLog, finite: np.ndarray, onset: int) -> str:
    """``, its thrust at its limit (…)`` when the collective was at its thrust cap
    (``FlightLog.thrust_capped``) over most of the run-up to an early end: from ``onset`` (the
    final excursion's first sample), or over the last ``RECOVERY_S`` if that is longer; with the
    air there (its density at the last sample, in the flight's air: the scene's temperature at
    the take-off point, the standard lapse above it) and its density altitude, and the pack's
    charge and voltage at the end (the cap falls with the voltage: "with its pack nearly empty"
    below 10 %); else ""."""
    t, capped = log.t[finite], log.thrust_capped[finite]
    if not len(t):
        return ""
    start = min(onset, int(np.searchsorted(t, t[-1] - RECOVERY_S)))
    share = float(np.mean(capped[start:]))
    if share <= 0.5:
        return ""
    z0, z = float(log.pos[finite][0, 2]), float(log.pos[finite][-1, 2])
    rho = air.density_kg_m3(z, air.temperature_offset_k(scene.weather.temperature_c, z0))
    soc, v = log.battery_soc[finite], log.battery_v[finite]
    pack = low = ""
    if np.isfinite(v[[0, -1]]).all() and v[0] > 0.0:
        pack = f"; the pack at {soc[-1]:.0%} and {v[-1]:.1f} V, {v[-1] / v[0]:.0%} of its take-off voltage"
        low = " with its pack nearly empty" if soc[-1] < 0.1 else ""
    return (
        f", its thrust at its limit{low} (the collective at its cap {share:.0%} of the last "
        f"{t[-1] - t[start]:.1f} s, in air of {rho:.3f} kg/m³: density altitude "
        f"{density_altitude_m(rho):.0f} m{pack})"
    )


HELD_LAG_S = 0.1  # the attitude's lag behind a tilt setpoint released from the limit


def _held(t: np.ndarray, limited: np.ndarray) -> np.ndarray:
    """The samples at the controller's tilt limit or within ``HELD_LAG_S`` after one: the
    attitude follows the setpoint released from the limit some 40–60 ms late."""
    k = np.flatnonzero(limited)
    if not len(k):
        return np.zeros(len(t), bool)
    last = k[np.clip(np.searchsorted(k, np.arange(len(t)), side="right") - 1, 0, None)]
    return (last <= np.arange(len(t))) & (t - t[last] <= HELD_LAG_S + 1e-9)


def flight_checks(
    scene: Scene,
    log: FlightLog,
    lim: FlyLimits,
    wind: Wind | None = None,
    footprint: Footprint | None = None,
) -> list[CheckResult]:
    """Checks of the flown track and the vehicle's state; ``wind``: the weather flown in (the
    scene's by default), named in the cause of an early end; ``footprint``: the vehicle's size
    (default: the F450's, ``flightsim.vehicle.Quadcopter.footprint``). The battery reserve and
    the mean wind (``checks.battery_checks``) come after the motor saturation."""
    wind = scene.wind if wind is None else wind
    fp = footprint or Quadcopter.footprint
    d_min = scene.airspace.min_clearance_m if lim.min_clearance_m is None else lim.min_clearance_m
    ceiling = scene.airspace.ceiling_agl_m if lim.ceiling_agl_m is None else lim.ceiling_agl_m
    p, t = log.pos, log.t
    if len(t) == 0:
        return [check("flight_logged", False, 0.0, 1.0, "samples", "min", detail=log.message)]
    finite = np.isfinite(np.column_stack([log.pos, log.vel, log.att, log.rates])).all(axis=1)
    pf, tf = p[finite], t[finite]
    ended = log.status.terminated
    diverged = log.status is ExitStatus.DIVERGED
    nan = check(
        "flight_finite",
        finite.all() and not diverged,
        float(np.sum(~finite)),
        0.0,
        "samples",
        "max",
        detail=log.message if diverged else "",
    )
    # (check, per-sample values, limit, kind) of every check of the flown samples
    series: list[tuple[CheckResult, np.ndarray, float, str]] = []

    def add(c: CheckResult, values: np.ndarray, limit: float) -> None:
        series.append((c, values, limit, c.kind))

    allowed, nav_3s = goal_allowance(log, lim.goal_tolerance_m)
    if len(pf):
        frac = d_min * lim.flown_clearance_frac
        clear = pf[:, 2] - log.terrain_m[finite]
        low = footprint_clearance(fp, scene.terrain, pf, log.att[finite], log.terrain_m[finite])
        down = goal_allowance_down(log, lim.goal_tolerance_m)
        req = flown_required_clearance(scene, pf, frac, fp, allowed, down)
        margin = low - req + frac  # the margin over the local requirement, shifted to frac
        up = airborne(clear)  # on the pad the footprint is at its requirement by construction
        away = req >= frac  # off the ends' pads and approaches: the full clearance is due
        centre = clear[away] if away.any() else clear[up]
        # the value: the footprint's clearance at the sample of least margin away from the pads
        # (there the vertical take-off's first sample in the air would always be least: the gear's
        # height over a requirement of 0), or anywhere if it is too low anywhere or never away
        # from them; the limit: the requirement there (frac away from the pads and approaches)
        mu, aw = margin[up], away[up]
        k = int(np.argmin(mu))
        if mu[k] >= frac - TOL and aw.any():
            k = int(np.flatnonzero(aw)[np.argmin(mu[aw])])
        v, need = float(low[up][k]), float(req[up][k])
        c = check(
            "flown_terrain_clearance",
            v >= need - TOL,
            v,
            need,
            "m",
            "min",
            tuple(float(x) for x in pf[up][k]),
            float(tf[up][k]),
            "lowest point of the vehicle above the highest terrain within its rotor radius, in "
            "the air"
            + ("" if need >= frac else f"; near a pad, where less than the {frac:g} m is due"),
            {"centre_min_m": float(np.min(centre)), "margin_m": v - need, "limit_away_m": frac},
        )
        add(c, margin, frac)
        add(_max_check("flown_ceiling", clear, ceiling, "m AGL", pf, tf), clear, ceiling)
        if (top := lim.max_altitude_amsl_m) is not None:  # the vehicle's, above sea level
            z = pf[:, 2]
            add(_max_check("flown_service_ceiling", z, top, "m AMSL", pf, tf), z, top)
        obstacles = _obstacle_checks(
            "flown", scene, pf, tf, lim.obstacle_margin_m, True, fp.rotor_radius_m
        )
        for c, values in obstacles:
            add(c, values, lim.obstacle_margin_m)
        tilt = np.degrees(log.tilt[finite])
        # over the limit only where the controller holds its tilt limit, by its overshoot (up to
        # TILT_HELD_DEG: a few hundredths of a degree in a gust at the vehicle's wind limit): the
        # limit held, not broken, and judged so
        top = lim.max_tilt_deg
        over = tilt > top + TOL
        kept = (
            over.any()
            and bool(np.all(_held(tf, log.tilt_limited[finite])[over]))
            and tilt.max() <= top + TILT_HELD_DEG
        )
        note = (
            f"over {top:g}° only while the controller held its tilt limit (its overshoot)"
            if kept
            else ""
        )
        tc = _max_check(
            "flown_tilt", tilt, top, "deg", pf, tf, note, tol=TILT_HELD_DEG if kept else TOL
        )
        add(tc, tilt, top + TILT_HELD_DEG if kept else top)
        # the maker's limits: roll and pitch rates against one, the yaw rate against its own
        rates = np.degrees(np.abs(log.rates[finite, :2]).max(axis=1))
        lim_rate = lim.max_rate_deg_s
        add(_max_check("body_rates", rates, lim_rate, "deg/s", pf, tf), rates, lim_rate)
        yaw = np.degrees(np.abs(log.rates[finite, 2]))
        lim_yaw = lim.max_yaw_rate_deg_s
        add(_max_check("yaw_rate", yaw, lim_yaw, "deg/s", pf, tf), yaw, lim_yaw)
        vz = log.vel[finite, 2]
        add(_max_check("climb_rate", vz, lim.max_climb_mps, "m/s", pf, tf), vz, lim.max_climb_mps)
        add(
            _max_check("descent_rate", -vz, lim.max_descent_mps, "m/s", pf, tf),
            -vz,
            lim.max_descent_mps,
        )
        xt = cross_track(log.reference, pf)
        rms = math.sqrt(float(np.mean(xt**2)))
        xc = _max_check(
            "cross_track", xt, lim.max_cross_track_m, "m", pf, tf, f"RMS {rms:.3f} m", {"rms": rms}
        )
        add(xc, xt, lim.max_cross_track_m)
    saturation = check(
        "motor_saturation",
        log.motor_saturation_frac <= lim.max_motor_saturation_frac,
        float(log.motor_saturation_frac),
        lim.max_motor_saturation_frac,
        "fraction",
        "max",
    )
    goal = np.asarray(scene.mission.goal_m)
    last = pf[-1] if len(pf) else p[-1]
    dist = float(np.linalg.norm(last - goal))
    end = tuple(float(v) for v in last)
    t_end = float(tf[-1]) if len(tf) else float(t[-1])
    reached = check(
        "goal_reached",
        log.status is ExitStatus.COMPLETED and dist <= allowed,
        dist,
        allowed,
        "m",
        "max",
        end,
        t_end,
        log.status.value
        + (
            f"; within {lim.goal_tolerance_m:g} m by its estimate, {nav_3s:.2f} m its 3σ"
            if nav_3s
            else ""
        ),
        {"tolerance_m": lim.goal_tolerance_m, "navigation_3sigma_m": nav_3s},
    )
    energy = [_energy_detail(c, log) for c in battery_checks(log, lim)]
    held = np.zeros(len(tf), dtype=bool)  # the controller holding its tilt limit
    if len(pf):
        held = log.tilt_limited[finite] & (tilt <= lim.max_tilt_deg + TILT_HELD_DEG)
    others = [nan] + [s[0] for s in series] + [saturation, *energy, reached]
    if not ended:
        cause = check("crash_or_loss_of_control", True, 0.0, 0.0, "", "max")
        return [cause, *others]

    # ------------------------------------------------ an early end: its cause, then the rest
    ok = np.ones(len(tf), dtype=bool)
    for _, values, limit, kind in series:
        ok &= _within(values, limit, kind)
    onset = _final_excursion(tf, ok)
    onset_s = float(tf[onset]) if onset < len(tf) else None

    def first_broken(ids) -> float:
        """Index of the first sample of the run-up outside the limit of a check in ``ids``."""
        k = []
        for c, values, limit, kind in series:
            ok = _within(values[onset:], limit, kind)
            if c.id == "flown_tilt":
                ok |= held[onset:]
            if c.id in ids and not ok.all():
                k.append(np.argmin(ok))
        return float(min(k)) if k else math.inf

    # control was lost when the attitude left its limits in the run-up; for a crash, only
    # when that came before the ground or an obstacle came too close (a vehicle that flies into
    # the terrain tumbles there, which is no loss of control)
    tipped = first_broken({"flown_tilt", "body_rates"})
    attitude_lost = math.isfinite(tipped) and (
        log.status not in (ExitStatus.CRASHED_TERRAIN, ExitStatus.CRASHED_OBSTACLE)
        or tipped < first_broken({"flown_terrain_clearance", *FLOWN_OBSTACLE_CHECKS})
    )
    cut_at = onset_s if onset_s is not None else t_end
    # a loss of control dates from the run-up's start, anything else from the end itself
    over, mean_wind = "", next(c for c in energy if c.id == "mean_wind")
    if not mean_wind.passed:
        over = f", beyond the vehicle's {lim.max_wind_mps:g} m/s limit (it met {mean_wind.value:.1f} m/s"
        frac = log.tilt_limit_frac
        over += f", at its tilt limit {frac:.0%} of the time)" if frac >= 0.01 else ")"
    over += thrust_phrase(scene, log, finite, onset)
    at = cut_at if attitude_lost else t_end
    what, words = flight_cause(log, wind, at, attitude_lost, over)
    cause = check(
        "crash_or_loss_of_control",
        False,
        1.0,
        0.0,
        "",
        "max",
        end,
        t_end,
        words,
        {"cut_short_at_s": cut_at},
    )

    def cut(c: CheckResult) -> CheckResult:
        note = f"cut short from t = {cut_at:.1f} s: {what}"
        return replace(
            c,
            detail=f"{c.detail}; {note}" if c.detail else note,
            extra={**c.extra, "cut_short_at_s": cut_at},
        )

    # NaN from a divergence is the end itself; NaN samples logged before it would not be
    out = [cause, cut(nan) if not nan.passed and finite.all() else nan]
    for c, values, limit, kind in series:
        before = values[:onset]
        if c.passed or (len(before) and not _within(before, limit, kind).all()):
            out.append(c)  # held, or broken before the run-up to the end: a failure of its own
        else:
            out.append(cut(c))
    sat_before = float(np.mean(log.motor_saturated[finite][:onset])) if onset else 0.0
    independent = sat_before > lim.max_motor_saturation_frac
    out.append(saturation if saturation.passed or independent else cut(saturation))
    out += energy  # the pack and the weather: judged on the flight as it was
    out.append(cut(reached))
    return out


def energy_limit(log: FlightLog, reserve: float) -> str:
    """The energy limit a flight met, in words: the energy it drew against what the pack held
    above the landing reserve at take-off (that energy estimated at the flight's own Wh per
    fraction of charge), and whether it ran the pack empty; "" without a pack."""
    soc = log.battery_soc[np.isfinite(log.battery_soc)] if len(log.t) else np.empty(0)
    used, end = float(log.energy_used_wh), float(log.battery_remaining_frac)
    if not len(soc) or not (math.isfinite(used) and math.isfinite(end)):
        return ""
    start = float(soc[0])
    drawn = start - end
    above = max(start - reserve, 0.0)
    have = f"≈ {used * above / drawn:.1f} Wh" if drawn > 1e-9 else "no energy"
    empty = (
        "ran the pack empty in the air after" if log.status is ExitStatus.BATTERY_EMPTY else "used"
    )
    return (
        f"the flight {empty} {used:.1f} Wh ({drawn:.0%} of the pack's charge), against {have} above the "
        f"{reserve:.0%} landing reserve at its take-off charge of {start:.0%}"
    )


def _energy_detail(c: CheckResult, log: FlightLog) -> CheckResult:
    """A failed battery reserve, with the energy limit in words (:func:`energy_limit`)."""
    if c.id != "battery_reserve" or c.passed:
        return c
    words = energy_limit(log, c.limit)
    return replace(c, detail=f"{c.detail}; {words}" if c.detail else words) if words else c


def cut_short(c: CheckResult) -> bool:
    """Whether a check was cut short by an early end of the flight (see the module docstring)."""
    return "cut_short_at_s" in c.extra and c.id != "crash_or_loss_of_control"
