"""``validate --dispersions N`` and ``--replay-dispersion K``: the flags, the run, the words.

    outcome = runner(args, run)(scene, algorithm, seed, …)   # run, or the replay of flight K
    outcome = disperse(args, scene, outcome)                  # + N dispersed flights' robustness

After the nominal flight, the plan is flown N more times, flight k under the conditions
``validation.dispersions.Dispersion.draw(k)`` draws around the nominal's weather, vehicle and
sensors (``validation.dispersions_run`` flies them), on the campaign executor
(``validation.campaign.executors.make_executor``: a local process pool of ``--workers`` processes, one
per core by default and never more than N, or a Dask cluster with ``--scheduler``), with a
progress bar on a terminal (none with ``--quiet`` or when standard error is not one). A flight that raises in its worker, or
whose worker dies, is a row with its ``error`` that counts as not flyable (check id
``flight_error``) and makes the command exit 1. A plan that is not feasible is not flown: each of
its N flights counts as not flyable (``plan_feasible``). Ctrl-C (SIGTERM, SIGHUP) cancels the
flights not started, stops the workers and is raised on: the run writes nothing.

``--replay-dispersion K`` plans as the run did (the same seed: the same plan) and flies only
flight K, under the same draws, as the run's flight: its report (with ``dispersion``: the
flight's index, seed and conditions) and its recording are those of that flight.
"""

from __future__ import annotations

import math
import shlex
import sys
import time
from dataclasses import replace
from pathlib import Path

from psoba.scene import BUILTIN_SCENES

from .dispersions import Dispersion, robustness
from .dispersions_run import Robustness, fly_all, fly_conditions, nominal_sensors, nominal_speed


# ------------------------------------------------------------------ the command's flags
def add_arguments(p) -> None:
    """``--dispersions``, ``--replay-dispersion``, ``--workers``, ``--scheduler``."""
    from .cli import whole_arg

    p.add_argument(
        "--dispersions",
        type=whole_arg("--dispersions"),
        metavar="N",
        help="after the flight, fly the plan N more times under drawn weather, payload, charge "
        "and sensors; report.json gains robustness (the flyable probability and its interval)",
    )
    p.add_argument(
        "--replay-dispersion",
        type=whole_arg("--replay-dispersion"),
        metavar="K",
        help="with --dispersions N: fly only dispersed flight K (0 to N-1) of the run, exactly, "
        "as the run's flight",
    )
    where = p.add_mutually_exclusive_group()
    where.add_argument(
        "--workers",
        type=int,
        metavar="K",
        help="with --dispersions: local worker processes (default one per core, at most N)",
    )
    where.add_argument(
        "--scheduler",
        metavar="ADDRESS",
        help="with --dispersions: a Dask scheduler, e.g. tcp://host:8786 (needs the dask extra)",
    )


def check_arguments(args) -> None:
    """The flags together: UsageError (one line, exit 2) before anything is planned."""
    from .campaign.run import worker_count
    from .cli import UsageError

    n, k = args.dispersions, args.replay_dispersion
    if k is not None and n is None:
        raise UsageError(
            f"--replay-dispersion {k} needs the run's --dispersions N (flight K of 0 to N-1)"
        )
    if k is not None and k >= n:
        raise UsageError(
            f"--replay-dispersion {k} is not a flight of this run: --dispersions {n} flies "
            f"flights 0 to {n - 1}; give one of them"
        )
    if (args.workers is not None or args.scheduler) and (n is None or k is not None):
        raise UsageError(
            "--workers and --scheduler are for the flights of --dispersions N"
            + (": --replay-dispersion flies one flight, here; drop them" if k is not None else "")
        )
    if args.workers is not None:
        worker_count(args.workers)  # below 1: refused


def default_out(args, scene_name: str) -> Path:
    """The default output folder ``runs/<scene>-<algorithm>-<seed>``; a replay writes beside
    the run, not over it: ``…-dispersion-K``."""
    k = args.replay_dispersion
    name = f"{scene_name}-{args.algorithm}-{args.seed}"
    return Path("runs") / (name if k is None else f"{name}-dispersion-{k}")


def replay_command(args) -> str:
    """The command that reruns flight ``{k}`` of this run (``{k}`` left to fill in)."""
    cmd = ["validate", "--scene", args.scene, "--algorithm", args.algorithm]
    cmd += ["--seed", str(args.seed)]
    for spec in args.wind or []:
        cmd += ["--wind", spec]
    for flag in ("vehicle", "sensors", "pop", "iterations", "evaluations", "nodes"):
        v = getattr(args, flag, None)
        if v is not None:
            cmd += [f"--{flag}", str(v)]
    if args.gates:  # the same limits, so the same checks (its robustness bounds do not apply)
        cmd += ["--gates", args.gates]
    cmd += ["--dispersions", str(args.dispersions)]
    return shlex.join(cmd).replace("{", "{{").replace("}", "}}") + " --replay-dispersion {k}"


# ------------------------------------------------------------------ the command's run
def runner(args, run):
    """``run`` (validation.pipeline), or with ``--replay-dispersion K`` a function of the same
    signature that plans as the run did and flies only flight K of its dispersions."""
    k = args.replay_dispersion
    if k is None:
        return run

    def replay(scene, algorithm, seed, params=None, wind=None, limits=None, speed=None,
               flight=None, plan_progress=None, flight_progress=None, vehicle=None,
               sensors=None):  # fmt: skip
        from flightsim.parts import scene_loadout
        from psoba.planner import PlanParams, plan

        from .checks import FlyLimits
        from .replan import planned_with

        load = vehicle or scene_loadout(scene)
        lim = limits or FlyLimits.for_vehicle(load.spec)
        t = time.perf_counter()  # the run's plan: made to the limits it is judged by
        ps, pp = planned_with(scene, params or PlanParams(), lim)
        p = plan(ps, algorithm, pp, rng=seed, callback=plan_progress)
        plan_s = time.perf_counter() - t
        nominal = nominal_sensors(scene, sensors)
        wind = scene.wind if wind is None else wind
        d = Dispersion.around(wind, load, nominal, seed, lim.min_battery_reserve_frac)
        c = d.draw(k)
        if not p.feasible:  # not flown, as in the run: judged (plan checks) without a flight
            from .pipeline import judge

            o = judge(scene, p, seed, c.wind, limits, vehicle=c.loadout(load))
        else:
            o = fly_conditions(scene, p, c, d, limits, flight_progress, speed)
        o.timings_s["plan"] = plan_s
        which = {"index": k, "of": args.dispersions, "seed": c.seed, "conditions": c.as_dict()}
        return replace(o, seed=seed, dispersion=which)

    return replay


def _scene_spec(args, scene) -> str:
    """What a worker loads: a built-in name, or the scene file's absolute path."""
    return args.scene if args.scene in BUILTIN_SCENES else str(scene.path)


def _bar(total: int, quiet: bool):
    if quiet or not sys.stderr.isatty():
        return None
    from tqdm import tqdm

    return tqdm(total=total, desc="dispersions", unit="flight", file=sys.stderr)


def _workers(args, n: int) -> int:
    from .campaign.run import core_count, worker_count

    k = worker_count(args.workers, n)
    cores = core_count()
    if args.workers is not None and args.workers > cores:
        print(
            f"validate: warning: --workers {args.workers} is more than the {cores} core(s) "
            f"here; using {k} process(es), which share them",
            file=sys.stderr,
        )
    return k


def disperse(args, scene, o, seed: int | None = None):
    """With ``--dispersions N`` (and no replay): ``o`` with the Robustness of N dispersed flights
    of its plan, drawn from ``seed`` (default: the flight's, ``o.seed``); otherwise ``o``."""
    n = args.dispersions
    if n is None or args.replay_dispersion is not None:
        return o
    from .campaign.run import make_executor

    seed = o.seed if seed is None else seed
    reserve = o.limits.min_battery_reserve_frac
    d = Dispersion.around(o.wind, o.vehicle, nominal_sensors(scene, o.sensors), seed, reserve)
    spec = _scene_spec(args, scene)
    tasks = [
        {"scene": spec, "plan": o.plan, "limits": o.limits, "dispersion": d, "index": k,
         "track": True, "speed": nominal_speed(o)}
        for k in range(n)
    ]  # fmt: skip
    t = time.perf_counter()
    if args.scheduler:
        describe, workers = f"dask {args.scheduler}", None
    else:
        workers = _workers(args, n)
        describe = f"{workers} local process(es)"
    executor, close = make_executor(workers, args.scheduler, n)
    bar = _bar(n, args.quiet)
    try:
        rows = fly_all(tasks, executor, bar.update if bar is not None else None)
    finally:
        if bar is not None:
            bar.close()
        close()
    tracks = {r["index"]: r.pop("track") for r in rows if "track" in r}
    block = robustness(d, rows, replay_command(args))
    wall = time.perf_counter() - t
    o.timings_s["dispersions"] = wall
    ref = o.log.reference if o.log is not None else None
    return replace(o, robustness=Robustness(block, tracks, ref, describe, wall))


def replay_line(which: dict) -> str:
    """The summary's line of a replayed dispersed flight: which one, under what it flew (the
    weather, vehicle and sensors lines above it are the run's nominal ones)."""
    from .dispersions import conditions_words

    return (
        f"replay     dispersed flight {which['index']} of {which['of']} (seed {which['seed']}), "
        f"flown under {conditions_words(which['conditions'])}; the weather, vehicle and sensors "
        "above are the run's nominal ones"
    )


def gate_notes(results) -> str:
    """Below the gates table: what each failed robustness gate says of the worst flight, and
    why a gate failed for want of a value."""
    notes = [
        f"       {c.name}: {c.detail}"
        for c in results
        if not c.passed
        and c.detail
        and (c.name.startswith("gate robustness.") or not math.isfinite(c.value))
    ]
    return "".join("\n" + n for n in notes)


def dispersions_ok(o) -> bool:
    """False when a dispersed flight raised (the command then exits 1, as a campaign does)."""
    return o.robustness is None or o.robustness.errors == 0


def errors_note(o) -> str:
    """The verdict line's note of dispersed flights that raised in their worker, or ""."""
    n = 0 if o.robustness is None else o.robustness.errors
    return f"{n} dispersed flight(s) raised in their worker, which fails the run" if n else ""


__all__ = [
    "add_arguments",
    "check_arguments",
    "default_out",
    "disperse",
    "dispersions_ok",
    "errors_note",
    "gate_notes",
    "replay_command",
    "runner",
]
