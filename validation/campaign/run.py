"""The run of a campaign: its spec, the worker that does one run, the execution of the runs.

Budget: every run gets ``iterations`` (the paper's way: equal iterations, unequal costs, since
PSOBA and DEBA evaluate more paths an iteration than BA and PSO) or, with
``budget="evaluations"``, ``evaluations`` evaluated paths (equal costs; by default what the
iteration budget costs BA and PSO, pop·(iterations + 1)).

Seeds: ``SeedSequence(seed).spawn(runs)``; run k of every algorithm gets the same child seed
(so the same initial population: comparisons between algorithms are paired), recorded per row.
Runs execute through a ``concurrent.futures.Executor`` (``executors.py``): a local process pool by
default, or a Dask cluster (``dask.distributed``'s executor) when a scheduler address is given. A
run that raises in a worker is recorded as failed with its error and the campaign goes on; a worker
that dies fails the runs it held, which are recorded the same way; Ctrl-C (or SIGTERM, SIGHUP)
cancels what has not started, stops the worker processes and keeps the finished rows. The local pool
never has more processes than runs, and its workers die with their parent.
"""

from __future__ import annotations

import math
import signal
import time
import traceback
from collections.abc import Callable
from concurrent.futures import (
    CancelledError,
    Executor,
    as_completed,
)
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from psoba.errors import InputError
from psoba.optim import ALGORITHMS

from .executors import (  # noqa: F401  (re-exported: the campaign's public names)
    WorkerPool,
    _whole,
    core_count,
    local_dask_cluster,
    make_executor,
    worker_count,
)
from .forking import signals_noted
from .stats import summarise

BUDGETS = ("iterations", "evaluations")


@dataclass(frozen=True)
class CampaignSpec:
    scene: str
    algorithms: tuple[str, ...] = tuple(ALGORITHMS)
    runs: int = 100
    seed: int = 2024
    fly: bool = True
    wind: Any = None  # psoba.scene.Wind or None for the scene's
    pop: int = 100
    iterations: int = 50
    nodes: int = 50
    budget: str = "iterations"  # or "evaluations"
    evaluations: int | None = None  # the evaluation budget; default pop·(iterations + 1)
    dispersions: int = 0  # dispersed flights per plan (validation.dispersions), 0: none
    sensors: str | None = None  # a sensor profile (flightsim.sensors) flown, or None: the scene's
    constraints: str = "soft"  # or "hard" (psoba.planner.PlanParams; the command's default)
    replan: int = 0  # replans of a flown plan that fails (validation.replan); the command's: 3

    def __post_init__(self) -> None:
        if not _whole(self.runs, 1):
            raise InputError(f"--runs {self.runs!r}: give at least one run per algorithm")
        if not self.algorithms:
            raise InputError("no algorithm given; choose from " + ", ".join(ALGORITHMS))
        for a in self.algorithms:
            if a not in ALGORITHMS:
                raise InputError(f"unknown algorithm {a!r}; choose from {', '.join(ALGORITHMS)}")
        if len(set(self.algorithms)) != len(self.algorithms):
            raise InputError("an algorithm is named twice; name each once")
        if not _whole(self.seed, 0):
            raise InputError(f"seed {self.seed!r} must be a whole number ≥ 0")
        if self.constraints not in ("soft", "hard"):
            raise InputError(f"--constraints {self.constraints!r}: choose soft or hard")
        if not _whole(self.replan, 0) or self.replan > 20:
            raise InputError(f"--replan {self.replan!r}: give 0 (no replanning) to 20 replans")
        if self.budget not in BUDGETS:
            raise InputError(f"--budget {self.budget!r}: choose {' or '.join(BUDGETS)}")
        if self.evaluations is not None:
            if self.budget != "evaluations":
                raise InputError("--evaluations needs --budget evaluations")
            if not _whole(self.evaluations, 1):
                raise InputError(f"--evaluations {self.evaluations!r}: give a whole number ≥ 1")
        elif self.budget == "evaluations" and _whole(self.pop, 1) and _whole(self.iterations, 1):
            object.__setattr__(self, "evaluations", self.pop * (self.iterations + 1))
        if not _whole(self.dispersions, 0) or (self.dispersions and not self.fly):
            raise InputError(
                f"--dispersions {self.dispersions!r}: a whole number ≥ 1 of flights of every plan (drop --no-fly)"
            )

    def describe_budget(self) -> str:
        """The budget in words: "50 iterations" or "5100 evaluations"."""
        if self.budget == "evaluations":
            return f"{self.evaluations} evaluations (equal cost)"
        return f"{self.iterations} iterations"

    def seeds(self) -> list[int]:
        return [
            int(c.generate_state(1)[0]) for c in np.random.SeedSequence(self.seed).spawn(self.runs)
        ]

    def tasks(self) -> list[dict]:
        seeds = self.seeds()
        return [
            {
                "scene": self.scene,
                "algorithm": a,
                "run": k,
                "seed": seeds[k],
                "fly": self.fly,
                "wind": self.wind,
                "pop": self.pop,
                "iterations": self.iterations,
                "max_evaluations": self.evaluations if self.budget == "evaluations" else None,
                "nodes": self.nodes,
                "dispersions": self.dispersions,
                "sensors": self.sensors,
                "constraints": self.constraints,
                "replan": self.replan,
            }
            for k in range(self.runs)
            for a in self.algorithms
        ]


_SCENES: dict[str, Any] = {}


def _flown(sc, params, task: dict):
    """The row's fields of a judged plan (flown if it is feasible, replanned up to
    ``task["replan"]`` times when it fails: validation.replan) and the first plan: the one the
    algorithm made on the run's problem and budget, what its plan figures and the paired tests
    are of. A replan is planned on a changed problem (tightened limits, heavier weights) from
    the last best with a budget of its own, so its cost is not comparable; the chosen plan's
    cost and length are ``chosen_cost`` and ``chosen_length_m``, the flight's figures its own."""
    from ..dispersions_run import campaign_fields
    from ..replan import replanned

    o = replanned(sc, task["algorithm"], task["seed"], params, task["wind"],
                  replan=task.get("replan", 0), sensors=task.get("sensors"))  # fmt: skip
    fl = o.report["flight"] or {}
    n = task.get("dispersions")  # the plan flown N more times under drawn conditions
    extra = campaign_fields(sc, o, n, task["seed"]) if n else {}
    planned = {id(a.plan): a.plan for a in o.attempts}.values()  # a slower attempt reuses its plan
    return o.attempts[0].plan, dict(
        **extra,
        chosen_cost=o.plan.cost,
        chosen_length_m=o.plan.length_m,
        plan_time_total_s=sum(q.plan_time_s for q in planned),
        nfev_total=sum(q.nfev for q in planned),
        flyable=o.verdict == "flyable",
        flyable_first=o.attempts[0].entry["verdict"] == "flyable",
        attempts=len(o.attempts),
        replan_outcome=" | ".join(a.entry["outcome"] for a in o.attempts),
        max_cross_track_m=fl.get("max_cross_track_m"),
        min_terrain_clearance_m=fl.get("min_terrain_clearance_m"),
        min_obstacle_clearance_m=fl.get("min_obstacle_clearance_m"),
        max_tilt_deg=fl.get("max_tilt_deg"),
        motor_saturation_frac=fl.get("motor_saturation_frac"),
        flight_time_s=fl.get("duration_s"),
        exit_status=fl.get("exit_status", "not flown"),
        failed_checks=";".join(c.name for c in o.checks if not c.passed),
    )


def _planned(sc, p) -> dict:
    """The row's fields of a plan that is not flown: the planned curve's clearances, and the
    plan's checks against the scene's vehicle's limits (its service ceiling among them)."""
    from flightsim.parts import scene_loadout

    from ..checks import FlyLimits, building_distance, no_fly_distance, plan_checks, threat_distance

    cs = plan_checks(sc, p, FlyLimits.for_vehicle(scene_loadout(sc).spec))
    obstacle = [
        float(np.min(f(sc, p.curve)))
        for f, have in (
            (building_distance, sc.buildings or len(sc.building_prisms)),
            (no_fly_distance, sc.no_fly or len(sc.no_fly_prisms)),
            (threat_distance, sc.threats),
        )
        if have
    ]
    return dict(
        min_terrain_clearance_m=float(np.min(sc.terrain.clearance(p.curve))),
        min_obstacle_clearance_m=min(obstacle, default=math.inf),
        failed_checks=";".join(c.name for c in cs if not c.passed),
    )


def run_one(task: dict) -> dict:
    """One run (in a worker). Returns a flat row; never raises for a failing run."""
    row = {k: task[k] for k in ("scene", "algorithm", "run", "seed")}
    t0 = time.perf_counter()
    try:
        from psoba.planner import PlanParams, plan
        from psoba.scene import load_scene

        sc = _SCENES.get(task["scene"])
        if sc is None:
            sc = _SCENES[task["scene"]] = load_scene(task["scene"])
        params = PlanParams(
            n_nodes=task["nodes"],
            pop=task["pop"],
            iterations=task["iterations"],
            max_evaluations=task.get("max_evaluations"),
            constraints=task.get("constraints", "soft"),
        )
        if task["fly"]:
            p, fields = _flown(sc, params, task)
        else:
            p = plan(sc, task["algorithm"], params, rng=task["seed"])
            fields = _planned(sc, p)
        row.update(fields)
        row.update(
            status="ok",
            error="",
            length_m=p.length_m,
            cost=p.cost,
            final_iteration=p.final_iteration,
            iterations=p.iterations,
            plan_time_s=p.plan_time_s,
            nfev=p.nfev,
            repaired=p.repaired,
            repair_nfev=p.repair_nfev,
            repair_time_s=p.repair_time_s,
            feasible_before_repair=p.violation_before == 0.0,
            feasible=p.feasible,
            manoeuvre_ok=p.manoeuvre_ok,
            plan_message=p.message,
            history=[float(v) for v in p.history],
            nfev_history=[int(v) for v in p.nfev_history],
            curve=p.curve[:: max(1, len(p.curve) // 200)].tolist(),
        )
    except Exception as exc:  # a failing run is data, not the end of the campaign
        row.update(
            status="failed",
            error=f"{type(exc).__name__}: {exc}".splitlines()[0],
            traceback=traceback.format_exc(limit=3),
        )
    row["wall_s"] = time.perf_counter() - t0
    return row


def execute(
    tasks: list[dict], executor: Executor, progress: Callable[[int, int, int], None] | None = None
) -> tuple[list[dict], int]:
    """Run tasks on the executor. Returns (rows, interrupted); failed runs are rows too.

    ``interrupted`` is 0, or the signal that stopped the campaign (a ``KeyboardInterrupt``:
    SIGINT, or SIGTERM/SIGHUP as validation.process raises them): the runs not started are
    cancelled, a process pool's workers are stopped, and every finished run is kept."""
    futures: dict = {}
    rows, failures, interrupted = [], 0, 0
    try:
        with signals_noted():  # the pool forks its workers on the first submit
            for t in tasks:
                futures[executor.submit(run_one, t)] = t
        for fut in as_completed(futures):
            t = futures[fut]
            try:
                row = fut.result()
            except (CancelledError, KeyboardInterrupt):
                raise
            except BaseException as exc:  # the worker died or the cluster lost it
                row = {k: t[k] for k in ("scene", "algorithm", "run", "seed")}
                row.update(
                    status="failed",
                    error=f"worker lost: {type(exc).__name__}: {exc}".splitlines()[0],
                )
            rows.append(row)
            failures += row["status"] != "ok"
            if progress is not None:
                progress(len(rows), len(tasks), failures)
    except KeyboardInterrupt as exc:
        interrupted = int(getattr(exc, "signum", signal.SIGINT))
        for f in futures:
            f.cancel()
        # keep every run that had finished, collected or not
        seen = {(r["algorithm"], r["run"]) for r in rows}
        for f, t in futures.items():
            if (
                f.done()
                and not f.cancelled()
                and f.exception() is None
                and (t["algorithm"], t["run"]) not in seen
            ):
                rows.append(f.result())
        if isinstance(executor, WorkerPool):
            executor.abort()
    rows.sort(key=lambda r: (r["algorithm"], r["run"]))
    return rows, interrupted


@dataclass
class CampaignResult:
    spec: CampaignSpec
    rows: list[dict]
    summary: dict
    interrupted: bool
    wall_s: float
    workers: str
    extra: dict = field(default_factory=dict)
    signum: int = 0  # the signal that interrupted the campaign, 0 if none

    def as_json(self) -> dict:
        """campaign.json's content (see validation.campaign.outputs)."""
        from .outputs import campaign_json

        return campaign_json(self)


def run_campaign(
    spec: CampaignSpec, executor: Executor, describe: str, progress=None
) -> CampaignResult:
    t = time.perf_counter()
    rows, interrupted = execute(spec.tasks(), executor, progress)
    return CampaignResult(
        spec,
        rows,
        summarise(rows, spec.algorithms),
        bool(interrupted),
        time.perf_counter() - t,
        describe,
        signum=interrupted,
    )
