"""Flying a run's dispersed flights (``validation.dispersions`` draws their conditions): one
flight in a worker, all of them on an executor, or one after another in a campaign's worker.

    rows = fly_all(tasks, executor, progress)     # {"index", "seed", "conditions", "flyable", …}
    fields = campaign_fields(scene, outcome, n, seed)

A flight that raises in its worker, or whose worker dies, is a row with its ``error`` that counts
as not flyable (check id ``flight_error``). A plan that is not feasible is not flown: each of its
flights counts as not flyable (``plan_feasible``). Ctrl-C (SIGTERM, SIGHUP) cancels the flights
not started, stops a process pool's workers and is raised on.
"""

from __future__ import annotations

from concurrent.futures import CancelledError, as_completed
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .dispersions import Conditions, Dispersion, worst_words
from .dispersions_stats import check_margins


@dataclass(frozen=True, eq=False)
class Robustness:
    """The dispersed flights of a run: report.json's ``block``, every flight's track (``t``,
    ``pos``, ``att``, ``clearance`` at the log's rate, by index) and the nominal reference."""

    block: dict[str, Any]
    tracks: dict[int, dict[str, np.ndarray]] = field(default_factory=dict)
    reference: Any = None
    executor: str = ""
    wall_s: float = 0.0

    @property
    def errors(self) -> int:
        return sum(bool(f.get("error")) for f in self.block["flights"])

    def words(self) -> str:
        """The robustness for people: a few lines."""
        b = self.block
        lo, hi = b["ci95"]
        lines = [
            f"dispersed  {b['n']} flight(s), {b['flyable']} flyable: P(flyable) = "
            f"{b['flyable_probability']:.3f} (95 % CI {lo:.3f}–{hi:.3f}, Clopper–Pearson); "
            f"{self.executor}, {self.wall_s:.1f} s"
            + (f", {self.errors} flight(s) raised" if self.errors else "")
        ]
        if b["failures"]:
            fails = ", ".join(f"{k} {v}" for k, v in b["failures"].items())
            lines.append(f"  failures {fails}")
        shown = [
            (m, label)
            for m, label in (
                ("min_terrain_clearance_m", "terrain clearance m"),
                ("max_cross_track_m", "cross-track m"),
                ("battery_remaining_frac", "charge left"),
            )
            if m in b["p50"]
        ]
        if shown:
            lines.append(
                "  p50/p95/p99 "
                + "; ".join(
                    f"{label} {b['p50'][m]:.3g}/{b['p95'][m]:.3g}/{b['p99'][m]:.3g}"
                    for m, label in shown
                )
            )
        lines.append("  " + worst_words(b))
        return "\n".join(lines)


def nominal_sensors(scene, sensors=None) -> str:
    """The name of the sensor profile a nominal flight flies: ``sensors`` (a profile or its
    name), else the scene's, else standard (``validation.pipeline.scene_sensors``)."""
    from .pipeline import scene_sensors

    return getattr(sensors, "name", None) or scene_sensors(scene, sensors).name


def nominal_speed(o):
    """The SpeedLimits the nominal flight of ``o`` flew (its reference's), or None when it was
    not flown: the dispersed flights fly the same speeds."""
    return o.reference.limits if o.reference is not None else None


# ------------------------------------------------------------------ one flight
_SCENES: dict[str, Any] = {}


def _scene(spec: str):
    sc = _SCENES.get(spec)
    if sc is None:
        from psoba.scene import load_scene

        sc = _SCENES[spec] = load_scene(spec)
    return sc


def fly_conditions(scene, plan, c: Conditions, d: Dispersion, limits, progress=None, speed=None):
    """Judge ``plan`` flown under the conditions ``c`` of the Dispersion ``d``: an Outcome.
    ``speed``: the nominal flight's SpeedLimits (a replanned attempt may fly slower than the
    scene's cruise speed); None: the scene's."""
    from .pipeline import judge

    return judge(
        scene,
        plan,
        c.turbulence_seed,
        c.wind,
        limits,
        speed,
        flight_progress=progress,
        vehicle=c.loadout(d.load),
        sensors=c.sensors,
        sensor_seed=c.sensor_seed,
    )


def judged(o) -> dict[str, Any]:
    """A flight's row fields from its Outcome: flyable, failed check ids, metrics, margin."""
    fl = o.report["flight"] or {}
    margins = check_margins(o.checks)
    check_id = min(margins, key=lambda k: (margins[k], k)) if margins else None
    metrics = {
        k: v for k, v in fl.items() if isinstance(v, int | float) and not isinstance(v, bool)
    }
    return {
        "flyable": o.verdict == "flyable",
        "failed": [c.id for c in o.checks if not c.passed],
        "failed_checks": {c.id: failed_check(c, margins) for c in o.checks if not c.passed},
        "metrics": metrics,
        "margin": margins.get(check_id),
        "margins": sorted(margins.values()),
        "critical_check": check_id,
        "terminated": bool(fl.get("terminated")),
        "error": None,
    }


def _finite(v) -> float | None:
    return float(v) if v is not None and np.isfinite(v) else None


def failed_check(c, margins: dict) -> dict[str, Any]:
    """A failed check of a dispersed flight as its row keeps it: value, limit, when, where
    (ENU, m) and margin (``check_margins``; None for a check that says only yes or no)."""
    where = None if c.where is None else [float(v) for v in c.where]
    return {
        "value": _finite(c.value),
        "limit": _finite(c.limit),
        "t_s": _finite(c.when),
        "where_m": where,
        "margin": margins.get(c.id),
    }


def fly_one(task: dict) -> dict:
    """Flight ``task["index"]`` (in a worker): its row, and its track when ``task["track"]``.
    Never raises for a failing flight: an exception is the row's ``error``."""
    d, k = task["dispersion"], task["index"]
    c = d.draw(k)
    row: dict[str, Any] = {"index": k, "seed": c.seed, "conditions": c.as_dict()}
    try:
        p = task["plan"]
        if not p.feasible:
            row.update(flyable=False, failed=["plan_feasible"], metrics={}, error=None)
            return row
        o = fly_conditions(_scene(task["scene"]), p, c, d, task["limits"], speed=task.get("speed"))
        row.update(judged(o))
        if task.get("track") and o.log is not None:
            log = o.log
            row["track"] = {"t": log.t, "pos": log.pos, "att": log.att, "clearance": log.clearance}
    except Exception as exc:  # a failing flight is data, not the end of the run
        row.update(_failed(f"{type(exc).__name__}: {exc}"))
    return row


def _failed(error: str) -> dict[str, Any]:
    return {
        "flyable": False,
        "failed": ["flight_error"],
        "metrics": {},
        "margin": None,
        "critical_check": None,
        "terminated": True,
        "error": error.splitlines()[0] if error else "error",
    }


def fly_all(tasks: list[dict], executor, progress=None) -> list[dict]:
    """Every task on the executor; the rows by index. A lost worker fails its flight's row.
    Ctrl-C (or SIGTERM, SIGHUP) cancels what has not started, stops a process pool's workers
    and is raised on."""
    from .campaign.forking import signals_noted
    from .campaign.run import WorkerPool

    futures = {}
    rows = []
    try:
        with signals_noted():  # the pool forks its workers on the first submit
            futures = {executor.submit(fly_one, t): t for t in tasks}
        for fut in as_completed(futures):
            try:
                row = fut.result()
            except (CancelledError, KeyboardInterrupt):
                raise
            except BaseException as exc:  # the worker died or the cluster lost it
                t = futures[fut]
                c = t["dispersion"].draw(t["index"])
                row = {"index": c.index, "seed": c.seed, "conditions": c.as_dict()}
                row.update(_failed(f"worker lost: {type(exc).__name__}: {exc}"))
            rows.append(row)
            if progress is not None:
                progress()
    except KeyboardInterrupt:
        for f in futures:
            f.cancel()
        if isinstance(executor, WorkerPool):
            executor.abort()
        raise
    return sorted(rows, key=lambda r: r["index"])


def fly_here(scene, plan, d: Dispersion, n: int, limits, speed=None) -> list[dict]:
    """The N flights in this process, one after another (a campaign's worker): rows only."""
    rows = []
    for k in range(n):
        c = d.draw(k)
        row: dict[str, Any] = {"index": k, "seed": c.seed, "conditions": c.as_dict()}
        if not plan.feasible:
            row.update(flyable=False, failed=["plan_feasible"], metrics={}, error=None)
        else:
            try:
                row.update(judged(fly_conditions(scene, plan, c, d, limits, speed=speed)))
            except Exception as exc:
                row.update(_failed(f"{type(exc).__name__}: {exc}"))
        rows.append(row)
    return rows


def campaign_fields(scene, o, n: int, seed: int) -> dict[str, Any]:
    """A campaign row's dispersion fields: its plan (of the judged Outcome ``o``) flown N more
    times here, around ``o``'s conditions, with the run's seed."""
    reserve = o.limits.min_battery_reserve_frac
    d = Dispersion.around(o.wind, o.vehicle, nominal_sensors(scene, o.sensors), seed, reserve)
    rows = fly_here(scene, o.plan, d, n, o.limits, nominal_speed(o))
    k = sum(r["flyable"] for r in rows)
    return {
        "dispersion_flights": n,
        "dispersion_flyable": k,
        "flyable_probability": k / n,
        "dispersion_failures": ";".join(sorted({cid for r in rows for cid in r["failed"]})),
    }


__all__ = [
    "Robustness",
    "campaign_fields",
    "fly_all",
    "fly_conditions",
    "fly_here",
    "fly_one",
    "judged",
    "nominal_sensors",
    "nominal_speed",
]
