"""Replanning from the flight's verdict: ``validate --replan K`` (docs/model.md, "Replanning").

    outcome = replanned(scene, algorithm, seed, params, wind, limits, replan=3, …)
    outcome.attempts          # one Attempt per plan flown; report.json's "attempts"

Attempt 0 is the run without replanning (the same plan, flight and report as
``validation.pipeline.run``). When its flight, nominal or (with ``disperse``) dispersed, fails a
check the plan can act on (``replan_changes.ACTIONABLE``), each such failure becomes a change
with a reason (``replan_changes.change``), and the planner starts again from the previous best
(``psoba.planner.plan(warm_start=…)``) with the seed :func:`attempt_seed` derives from the run's
seed and the attempt's index; the flight keeps the run's seed (the same weather), while the
dispersed flights of attempt k > 0 are fresh draws (:func:`dispersion_seed`): a replanned plan
is judged on conditions it was not changed for (the chosen attempt is still the first whose
flights all pass, so its k of N is conditional on that stop). This goes on
for up to ``replan`` more attempts; a change of the speed alone flies the same path again, slower
(the dispersed flights too). The outcome is the first flyable attempt's, or, when none is, that
of the flown attempt that failed the fewest checks (the earliest of equals), with every
attempt's reason. A failure the plan cannot act on (the navigation, a goal not reached without a
failed limit), a limit no path can meet, or a plan the planner could not keep inside the
tightened limits ends it; so does a plan that is an earlier attempt's path node for node, to be
flown at the same speed. The new seed's draws are made, but when none of them beats the warm
start (as on a scene no path can cross) the planner returns that path again, and flying it would
repeat that attempt: the attempt is recorded, not flown, with ``same_as`` that attempt's index.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from psoba.planner import Plan, PlanParams, plan
from psoba.scene import Scene

from .replan_changes import Setup, _lift, change, failures_of

DEFAULT_REPLAN = 3
FLIGHT_ONLY = ("cruise_speed",)  # changes of how a path is flown, not of the path


def attempt_seed(seed: int, k: int) -> int:
    """The planner's seed of attempt ``k``: the run's seed for 0, else one drawn from both."""
    if k == 0:
        return int(seed)
    return int(np.random.SeedSequence([int(seed), int(k)]).generate_state(1)[0])


def dispersion_seed(seed: int, k: int) -> int:
    """The seed of attempt ``k``'s dispersed flights: the flight's seed for 0, else fresh draws
    (from the seed, the attempt and a stream of their own, apart from the planner's), so that a
    replanned plan is judged on conditions it was not changed for."""
    if k == 0:
        return int(seed)
    return int(np.random.SeedSequence([int(seed), int(k), 1]).generate_state(1)[0])


@dataclass(frozen=True, eq=False)
class Attempt:
    """One plan flown: its Plan (for the recording) and its report entry (``entry``)."""

    plan: Plan
    entry: dict[str, Any]


def flyable(o) -> bool:
    """Flyable nominally, and no dispersed flight failed a check the plan can act on."""
    return o.verdict == "flyable" and not failures_of(o)


def _entry(k, seed, o, setup, changes, failures) -> dict:
    p = o.plan
    rb = o.robustness.block if o.robustness is not None else None
    return {
        "index": k,
        "seed": seed,
        "flight_seed": o.seed,
        "changes": changes,
        "setup": setup.metrics(),
        "plan": {
            "cost": p.cost,
            "length_m": p.length_m,
            "feasible": p.feasible,
            "manoeuvre_ok": p.manoeuvre_ok,
            "max_pitch_deg": p.max_pitch_deg,
            "max_turn_deg": p.max_turn_deg,
            "violation": p.violation,
        },
        "verdict": o.verdict,
        "robustness": None
        if rb is None
        else {"n": rb["n"], "flyable": rb["flyable"], "failures": rb["failures"]},
        "failed": [c.id for c in o.checks if not c.passed],
        "actionable": [_record(f, o) for f in failures],
        "flyable": flyable(o),
        "outcome": "",
        "limit": None,
        "chosen": False,
        "same_as": None,
    }


def _record(f, o) -> dict:
    """A failure's ``actionable`` record; one that only dispersed flights failed gives the
    value, limit, time and place of the worst of them (the least margin; ``flight`` its index)."""
    from .replan_changes import along_track

    d = f.as_dict()
    if f.source != "dispersions" or o.robustness is None:
        return d
    rows = [
        (r["failed_checks"][f.check], r["index"])
        for r in o.robustness.block["flights"]
        if f.check in (r.get("failed_checks") or {})
    ]
    if not rows:
        return d
    worst, k = min(rows, key=lambda w: (np.inf if w[0]["margin"] is None else w[0]["margin"], w[1]))
    where = worst["where_m"]
    d.update({key: worst[key] for key in ("value", "limit", "t_s", "where_m")}, flight=k)
    d["along_track_m"] = along_track(o.plan.curve, where) if where is not None else None
    return d


def _same_path(attempts: list[Attempt], p: Plan, setup) -> int | None:
    """The index of an earlier attempt that planned the same nodes as ``p`` and flew them at
    the same cruise speed (None when there is none): flying ``p`` would repeat that attempt."""
    for a in attempts:
        e = a.entry
        if e["setup"]["cruise_speed_mps"] == setup.cruise_mps and np.array_equal(
            a.plan.nodes, p.nodes
        ):
            return e["index"]
    return None


def planned_with(scene: Scene, params: PlanParams, lim) -> tuple[Scene, PlanParams]:
    """The scene and parameters a first plan is made with: the scene's and the planner's own
    limits, tightened to the checks' (``FlyLimits``, a gates file's ``[limits]``) where those
    are stricter (a lower ceiling, a larger clearance or obstacle margin, a tighter turn or
    pitch, a longer minimum segment), so that the plan is made to the limits it is judged by;
    and under the vehicle's service ceiling (``max_altitude_amsl_m``), where it has one."""
    air, cp = scene.airspace, params.cost
    if lim.ceiling_agl_m is not None and lim.ceiling_agl_m < air.ceiling_agl_m:
        scene = replace(scene, airspace=replace(air, ceiling_agl_m=lim.ceiling_agl_m))
    top = lim.max_altitude_amsl_m
    if top is not None and top < scene.airspace.ceiling_amsl_m:
        scene = replace(scene, airspace=replace(scene.airspace, ceiling_amsl_m=top))
    if lim.min_clearance_m is not None and lim.min_clearance_m > air.min_clearance_m:
        scene = _lift(scene, lim.min_clearance_m)
    keys = ("max_turn_deg", "max_pitch_deg")
    tight = {k: getattr(lim, k) for k in keys if getattr(lim, k) < getattr(cp, k)}
    if lim.min_segment_m > cp.min_segment_m:
        tight["min_segment_m"] = lim.min_segment_m
    if tight:
        params = replace(params, cost=replace(cp, **tight))
    if lim.obstacle_margin_m > params.margin_m:
        params = replace(params, obstacle_margin_m=lim.obstacle_margin_m)
    return scene, params


def replanned(
    scene,
    algorithm,
    seed,
    params: PlanParams | None,
    wind=None,
    limits=None,
    *,
    replan: int = DEFAULT_REPLAN,
    vehicle=None,
    sensors=None,
    disperse=None,
    plan_progress=None,
    flight_progress=None,
):
    """Plan, fly and judge with up to ``replan`` replans (module docstring); ``disperse``: a
    function of an Outcome giving it with its dispersed flights' robustness (or None)."""
    from flightsim.parts import scene_loadout
    from flightsim.trajectory import SpeedLimits

    from .checks import FlyLimits
    from .pipeline import judge
    from .preflight import require_flight

    vehicle = vehicle or scene_loadout(scene)
    lim = limits or FlyLimits.for_vehicle(vehicle.spec)
    require_flight(scene, vehicle, lim)  # before planning
    # the first plan to the limits it is judged by (a gates file's, where they are stricter)
    setup = Setup(*planned_with(scene, params or PlanParams(), lim), scene.mission.cruise_speed_mps)
    attempts: list[Attempt] = []
    outcomes = []
    history: list[dict] = []
    changes: list[dict] = []
    prev = None
    for k in range(replan + 1):
        s = attempt_seed(seed, k)
        t = time.perf_counter()
        if prev is not None and changes and all(c["kind"] in FLIGHT_ONLY for c in changes):
            p = prev.plan  # only how it is flown changed: the same path, flown so
        else:
            warm = None if prev is None else prev.plan.nodes
            p = plan(
                setup.scene,
                algorithm,
                setup.params,
                rng=s,
                callback=plan_progress if k == 0 else None,
                warm_start=warm,
            )
        plan_s = time.perf_counter() - t
        same = None if k == 0 or p is prev.plan else _same_path(attempts, p, setup)
        if same is not None:  # nothing new to fly: say so and stop
            o = replace(outcomes[same], plan=p, timings_s={"plan": plan_s})
            e = _entry(k, s, o, setup, changes, failures_of(o))
            e["same_as"] = same
            e["outcome"] = (
                f"not flown, not replanned: the planner (seed {s}) found attempt {same}'s path "
                "again, node for node (nothing it drew beat that path, from which it started); "
                "flying it again would repeat that attempt"
            )
            attempts.append(Attempt(p, e))
            outcomes.append(o)
            break
        speed = None if k == 0 else SpeedLimits(cruise_mps=setup.cruise_mps)
        o = judge(
            scene,
            p,
            seed,
            wind,
            limits,
            speed,
            flight_progress=flight_progress,
            vehicle=vehicle,
            sensors=sensors,
        )
        o.timings_s["plan"] = plan_s
        ds = None if disperse is None else dispersion_seed(o.seed, k)
        if ds is not None:
            o = disperse(o, ds)
        fails = failures_of(o)
        e = _entry(k, s, o, setup, changes, fails)
        e["dispersion_seed"] = ds
        attempts.append(Attempt(p, e))
        outcomes.append(o)
        if e["flyable"]:
            e["outcome"] = "flyable"
            break
        if changes and not p.feasible and any(c["kind"] != "reseed" for c in changes):
            e["limit"] = (
                "no path the planner found keeps the tightened limits: "
                + "; ".join(str(b) for b in p.breaches or p.violations)
                + " (after "
                + ", ".join(f"{c['kind']} {c['old']} → {c['new']}" for c in changes)
                + ")"
            )
            e["outcome"] = f"not replanned: {e['limit']}"
            break
        if not fails:
            failed = ", ".join(e["failed"])
            e["outcome"] = f"not replanned: {failed} failed, which the plan cannot act on"
            break
        if k == replan:
            still = ", ".join(f.check for f in fails)
            e["outcome"] = (
                f"not replanned (--replan 0): {still} failed"
                if replan == 0
                else f"out of attempts: {still} still failed"
            )
            break
        history += changes
        setup = replace(setup, params=p.params)  # its number of nodes: the warm start's
        setup, changes, limit = change(setup, fails, history, o)
        limit = limit or _impossible(setup)
        if limit is not None:
            e["limit"] = limit
            e["outcome"] = f"not replanned: a limit no path can meet: {limit}"
            break
        e["outcome"] = "replanned: " + "; ".join(c["reason"] for c in changes)
        prev = Attempt(p, e)
    chosen = next((i for i, a in enumerate(attempts) if a.entry["flyable"]), None)
    if chosen is None:  # none flyable: the flown attempt that failed the fewest checks
        own = [i for i, a in enumerate(attempts) if a.entry["same_as"] is None]
        flown = [i for i in own if outcomes[i].log is not None] or [own[-1]]
        chosen = min(flown, key=lambda i: (len(attempts[i].entry["failed"]), i))
    attempts[chosen].entry["chosen"] = True
    o = outcomes[chosen]
    if o.robustness is not None and o.robustness.block["worst"].get("replay"):
        # the replay plans as this run did: the first plan alone, or the same attempts
        w = o.robustness.block["worst"]
        flags = f" --constraints {params.constraints} --replan {replan if chosen else 0}"
        w["replay"] = w["replay"].replace(" --replay-dispersion", flags + " --replay-dispersion")
    return replace(o, attempts=tuple(attempts))


def _impossible(setup: Setup) -> str | None:
    """Why no path can keep the next attempt's limits, when that can be said before planning
    (``psoba.repair.impossible``: a ceiling at the clearance, an end point that breaks a limit,
    a climb steeper than the pitch limit allows); None otherwise."""
    from psoba.constraints import Limits
    from psoba.encoding import Encoding
    from psoba.manoeuvre import plane_spacing_m
    from psoba.repair import impossible

    pp, sc = setup.params, setup.scene
    enc = Encoding(sc, pp.n_nodes, corridor=pp.corridor)
    lim = Limits.of(sc, pp.cost, pp.margin_m, plane_spacing_m(sc, pp.n_nodes))
    return impossible(sc, enc, lim) or None


def replay_chosen(args, scene, o, limits):
    """``--replay-dispersion K`` of a replanned run: flight K of the plan ``o`` chose, under
    the same draws as the run's (``validation.dispersions_cli.runner`` for the first plan)."""
    from .dispersions import Dispersion
    from .dispersions_run import fly_conditions, nominal_sensors, nominal_speed

    k = args.replay_dispersion
    chosen = next((a.entry for a in o.attempts if a.entry.get("chosen")), {})
    ds = chosen.get("dispersion_seed")
    ds = o.seed if ds is None else ds  # the draws of the attempt chosen
    reserve = o.limits.min_battery_reserve_frac
    d = Dispersion.around(o.wind, o.vehicle, nominal_sensors(scene, o.sensors), ds, reserve)
    c = d.draw(k)
    r = fly_conditions(scene, o.plan, c, d, limits, speed=nominal_speed(o))
    r.timings_s["plan"] = o.timings_s.get("plan", 0.0)
    which = {"index": k, "of": args.dispersions, "seed": c.seed, "conditions": c.as_dict()}
    return replace(r, seed=o.seed, dispersion=which, attempts=o.attempts)


def dispersed_note(o) -> str:
    """Why the outcome is not flyable with its dispersed flights although its nominal flight
    is, for the verdict line: ``1 of 6 dispersed flights failed mean_wind; out of attempts``
    ("" when there is nothing to say). It does not set the exit status (docs/design.md,
    "Dispersions"): the nominal verdict and the gates do."""
    chosen = next((a.entry for a in o.attempts if a.entry["chosen"]), None)
    if chosen is None or chosen["flyable"] or chosen["verdict"] != "flyable":
        return ""
    rob = chosen["robustness"] or {}
    n, failures = rob.get("n"), dict(rob.get("failures") or {})  # every failed check, by count
    if not failures:  # an entry of an older report: the failures replanning could act on
        failures = {
            f["check"]: f["count"] for f in chosen["actionable"] if f["source"] == "dispersions"
        }
    crash = failures.pop("crash_or_loss_of_control", 0)  # the headline: named first
    parts = [f"{crash} of {n} dispersed flight{'s' * (n != 1)} crashed or lost control"] * bool(
        crash
    )
    parts += [
        f"{count} of {n} dispersed flight{'s' * (n != 1)} failed {check}"
        for check, count in failures.items()
    ]
    if not parts:
        return ""
    last = o.attempts[-1].entry["outcome"].split(":")[0]
    return "; ".join(parts) + (f"; {last}" if last else "")


def words(o) -> str:
    """Each attempt in a line, for people (nothing for a run of one flyable attempt)."""
    if len(o.attempts) <= 1 and (not o.attempts or o.attempts[0].entry["flyable"]):
        return ""
    lines = []
    for a in o.attempts:
        e = a.entry
        mark = " (the outcome)" if e["chosen"] else ""
        lines.append(
            f"attempt {e['index']}  seed {e['seed']}: {e['verdict']}{mark}; {e['outcome']}"
        )
    return "\n".join(lines)
