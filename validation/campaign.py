"""Campaigns: many seeded runs per algorithm, plan only or plan and fly, on any Executor.

Seeds: ``SeedSequence(seed).spawn(runs)``; run k of every algorithm gets the same child seed
(so the same initial population: comparisons between algorithms are paired), recorded per row.
Runs execute through a ``concurrent.futures.Executor``: a local process pool by default, or a
Dask cluster (``dask.distributed``'s executor) when a scheduler address is given. A run that
raises in a worker is recorded as failed with its error and the campaign goes on; a worker that
dies fails the runs it held, which are recorded the same way; Ctrl-C cancels what has not
started and keeps the finished rows.
"""

from __future__ import annotations

import itertools
import math
import time
import traceback
from collections.abc import Callable, Iterable
from concurrent.futures import CancelledError, Executor, ProcessPoolExecutor, as_completed
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np

from psoba.errors import InputError
from psoba.optim import ALGORITHMS

CAMPAIGN_FORMAT = 1
PAPER_TABLES = {  # length m, fitness, final iteration, run time s (Tables 3 and 4)
    "paper": {
        "ba": (152.36, 394.472, 87, 4.21),
        "deba": (160.12, 317.612, 84, 3.89),
        "psoba": (175.89, 244.332, 87, 3.35),
    },
    "real_dem": {
        "ba": (163.26, 394.288, 81, 4.04),
        "deba": (157.82, 344.565, 81, 3.42),
        "psoba": (148.39, 205.910, 100, 3.05),
    },
}
ROW_METRICS = (
    "length_m",
    "cost",
    "final_iteration",
    "plan_time_s",
    "nfev",
    "feasible",
    "manoeuvre_ok",
    "flyable",
    "max_cross_track_m",
    "min_terrain_clearance_m",
    "min_obstacle_clearance_m",
    "max_tilt_deg",
    "motor_saturation_frac",
    "flight_time_s",
)


@dataclass(frozen=True)
class CampaignSpec:
    scene: str
    algorithms: tuple[str, ...] = ("ba", "deba", "pso", "psoba")
    runs: int = 100
    seed: int = 2024
    fly: bool = True
    wind: Any = None  # psoba.scene.Wind or None for the scene's
    pop: int = 100
    iterations: int = 50
    nodes: int = 50

    def __post_init__(self) -> None:
        if isinstance(self.runs, bool) or not isinstance(self.runs, int) or self.runs < 1:
            raise InputError(f"--runs {self.runs!r}: give at least one run per algorithm")
        if not self.algorithms:
            raise InputError("no algorithm given; choose from " + ", ".join(ALGORITHMS))
        for a in self.algorithms:
            if a not in ALGORITHMS:
                raise InputError(f"unknown algorithm {a!r}; choose from {', '.join(ALGORITHMS)}")
        if len(set(self.algorithms)) != len(self.algorithms):
            raise InputError("an algorithm is named twice; name each once")
        if isinstance(self.seed, bool) or not isinstance(self.seed, int) or self.seed < 0:
            raise InputError(f"seed {self.seed!r} must be a whole number ≥ 0")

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
                "nodes": self.nodes,
            }
            for k in range(self.runs)
            for a in self.algorithms
        ]


_SCENES: dict[str, Any] = {}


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
        params = PlanParams(n_nodes=task["nodes"], pop=task["pop"], iterations=task["iterations"])
        if task["fly"]:
            from .pipeline import judge

            p = plan(sc, task["algorithm"], params, rng=task["seed"])
            o = judge(sc, p, task["seed"], task["wind"])
            rep = o.report
            fl = rep["flight"] or {}
            row.update(
                flyable=o.verdict == "flyable",
                max_cross_track_m=fl.get("max_cross_track_m"),
                min_terrain_clearance_m=fl.get("min_terrain_clearance_m"),
                min_obstacle_clearance_m=fl.get("min_obstacle_clearance_m"),
                max_tilt_deg=fl.get("max_tilt_deg"),
                motor_saturation_frac=fl.get("motor_saturation_frac"),
                flight_time_s=fl.get("duration_s"),
                exit_status=fl.get("exit_status", "not flown"),
                failed_checks=";".join(c.name for c in o.checks if not c.passed),
            )
        else:
            p = plan(sc, task["algorithm"], params, rng=task["seed"])
            from .checks import (
                FlyLimits,
                building_distance,
                no_fly_distance,
                plan_checks,
                threat_distance,
            )

            cs = plan_checks(sc, p, FlyLimits())
            row.update(
                min_terrain_clearance_m=float(np.min(sc.terrain.clearance(p.curve))),
                min_obstacle_clearance_m=float(
                    min(
                        [
                            float(np.min(f(sc, p.curve)))
                            for f, have in (
                                (building_distance, sc.buildings),
                                (no_fly_distance, sc.no_fly),
                                (threat_distance, sc.threats),
                            )
                            if have
                        ]
                        or [math.inf]
                    )
                ),
                failed_checks=";".join(c.name for c in cs if not c.passed),
            )
        row.update(
            status="ok",
            error="",
            length_m=p.length_m,
            cost=p.cost,
            final_iteration=p.final_iteration,
            plan_time_s=p.plan_time_s,
            nfev=p.nfev,
            feasible=p.feasible,
            manoeuvre_ok=p.manoeuvre_ok,
            history=[float(v) for v in p.history],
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
) -> tuple[list[dict], bool]:
    """Run tasks on the executor. Returns (rows, interrupted); failed runs are rows too."""
    futures = {executor.submit(run_one, t): t for t in tasks}
    rows, failures, interrupted = [], 0, False
    try:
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
    except KeyboardInterrupt:
        interrupted = True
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
    rows.sort(key=lambda r: (r["algorithm"], r["run"]))
    return rows, interrupted


_LIMITS = None


def _one_blas_thread() -> None:
    """Worker initializer: one BLAS thread per process (K processes × K threads oversubscribe
    the cores: on 2 cores a planning run took 2.3 times as long). Dask's nanny sets the same
    through OPENBLAS_NUM_THREADS/OMP_NUM_THREADS for its workers."""
    global _LIMITS
    from threadpoolctl import threadpool_limits

    _LIMITS = threadpool_limits(limits=1)


def make_executor(
    workers: int | None = None, scheduler: str | None = None
) -> tuple[Executor, Callable[[], None]]:
    """A process pool, or a Dask cluster's executor; with the function that shuts it down."""
    if scheduler:
        try:
            from distributed import Client
        except ImportError:
            raise InputError("--scheduler needs dask.distributed: pip install '.[dask]'") from None
        try:
            client = Client(scheduler, timeout="7s")
        except (OSError, TimeoutError) as exc:
            raise InputError(
                f"the Dask scheduler at {scheduler} did not answer within 7 s ({type(exc).__name__}); start it or check the address"
            ) from None
        except ValueError as exc:
            raise InputError(
                f"--scheduler {scheduler!r}: {exc}; give an address like tcp://host:8786"
            ) from None
        ex = client.get_executor()
        return ex, client.close
    import os

    n = workers or os.cpu_count() or 1
    if isinstance(n, bool) or not isinstance(n, int) or n < 1:
        raise InputError(f"--workers {workers!r}: give at least 1")
    ex = ProcessPoolExecutor(max_workers=n, initializer=_one_blas_thread)
    return ex, lambda: ex.shutdown(wait=False, cancel_futures=True)


# ------------------------------------------------------------------ statistics
def ci95(x: Iterable[float]) -> tuple[float, float]:
    from scipy import stats

    a = np.asarray([v for v in x if v is not None and np.isfinite(v)], dtype=float)
    if len(a) == 0:
        return math.nan, math.nan
    if len(a) < 2:
        return float(a.mean()), math.nan
    return float(a.mean()), float(
        stats.t.ppf(0.975, len(a) - 1) * a.std(ddof=1) / math.sqrt(len(a))
    )


def summarise(rows: list[dict], algorithms: Iterable[str]) -> dict:
    """Per algorithm means with 95 % intervals and rates; paired rank tests between algorithms."""
    from scipy import stats

    out: dict[str, Any] = {"algorithms": {}, "tests": []}
    ok = [r for r in rows if r["status"] == "ok"]
    for a in algorithms:
        rs = [r for r in ok if r["algorithm"] == a]
        n_all = sum(r["algorithm"] == a for r in rows)
        s: dict[str, Any] = {
            "runs": n_all,
            "ok": len(rs),
            "failure_rate": (n_all - len(rs)) / n_all if n_all else math.nan,
        }
        for m in ROW_METRICS:
            vals = [float(r[m]) for r in rs if r.get(m) is not None]
            if vals:
                mean, half = ci95(vals)
                s[f"mean_{m}"] = mean
                s[f"ci95_{m}"] = half
        s["feasible_rate"] = s.pop("mean_feasible", math.nan)
        s["manoeuvre_ok_rate"] = s.pop("mean_manoeuvre_ok", math.nan)
        if "mean_flyable" in s:
            s["flyable_rate"] = s.pop("mean_flyable")
        for k in ("ci95_feasible", "ci95_manoeuvre_ok", "ci95_flyable"):
            s.pop(k, None)
        out["algorithms"][a] = s
    by_seed = {(r["algorithm"], r["seed"]): r["cost"] for r in ok}
    for a, b in itertools.combinations(list(algorithms), 2):
        seeds = sorted(
            {sd for (al, sd) in by_seed if al == a} & {sd for (al, sd) in by_seed if al == b}
        )
        x = np.array([by_seed[(a, sd)] for sd in seeds])
        y = np.array([by_seed[(b, sd)] for sd in seeds])
        entry = {"a": a, "b": b, "pairs": len(seeds)}
        if len(seeds) >= 2 and not np.allclose(x, y):
            w = stats.wilcoxon(x, y)
            entry.update(
                p_value=float(w.pvalue),
                median_difference=float(np.median(x - y)),
                a_lower_frac=float(np.mean(x < y)),
            )
        out["tests"].append(entry)
    return out


def summary_table(summary: dict, scene_name: str, fly: bool) -> str:
    paper = PAPER_TABLES.get(scene_name, {})
    head = f"{'algorithm':9s} {'runs':>5s} {'track length m':>17s} {'final fitness':>19s} {'final iter':>12s} {'run time s':>14s} {'evals':>6s} {'feasible':>8s}"
    if fly:
        head += f" {'flyable':>8s} {'max xtrack m':>13s} {'min clear m':>12s}"
    head += " | paper: length fitness iter time"
    lines = [head]

    def col(s, m, w, d):
        mean, half = s.get(f"mean_{m}", math.nan), s.get(f"ci95_{m}", math.nan)
        return f"{mean:{w}.{d}f} ± {half:<{d + 3}.{d}f}"

    for a, s in summary["algorithms"].items():
        line = (
            f"{a.upper():9s} {s['ok']:5d} {col(s, 'length_m', 9, 1)} {col(s, 'cost', 8, 4)} {col(s, 'final_iteration', 5, 1)} "
            f"{col(s, 'plan_time_s', 6, 3)} {s.get('mean_nfev', math.nan):6.0f} {100 * s['feasible_rate']:7.0f}%"
        )
        if fly:
            line += f" {100 * s.get('flyable_rate', math.nan):7.0f}% {s.get('mean_max_cross_track_m', math.nan):13.3f} {s.get('mean_min_terrain_clearance_m', math.nan):12.2f}"
        p = paper.get(a)
        line += " | " + (" ".join(f"{v:g}" for v in p) if p else "—")
        lines.append(line)
    algs = summary["algorithms"]
    if "psoba" in algs:
        claims = {"paper": {"deba": 23, "ba": 38}, "real_dem": {"deba": 40, "ba": 48}}.get(
            scene_name, {}
        )
        for other in ("deba", "ba"):
            if other in algs and "mean_cost" in algs[other] and "mean_cost" in algs["psoba"]:
                d = 100 * (1 - algs["psoba"]["mean_cost"] / algs[other]["mean_cost"])
                dt = 100 * (1 - algs["psoba"]["mean_plan_time_s"] / algs[other]["mean_plan_time_s"])
                claim = f" (paper: {claims[other]} % lower)" if other in claims else ""
                lines.append(
                    f"PSOBA vs {other.upper():4s}: final fitness {abs(d):.1f} % {'lower' if d >= 0 else 'higher'}{claim}; "
                    f"run time {abs(dt):.1f} % {'less' if dt >= 0 else 'more'} (paper: 13.9–24.5 % less)"
                )
    lines.append(
        "paired Wilcoxon signed-rank tests on final fitness (same seeds, same initial populations):"
    )
    for t in summary["tests"]:
        if "p_value" in t:
            lower = t["a"] if t["median_difference"] < 0 else t["b"]
            lines.append(
                f"  {t['a'].upper():5s} vs {t['b'].upper():5s}: p = {t['p_value']:.2g}, median difference "
                f"{t['median_difference']:+.4f} (lower: {lower.upper()}; {100 * t['a_lower_frac']:.0f} % of runs {t['a'].upper()} lower)"
            )
        else:
            lines.append(
                f"  {t['a'].upper():5s} vs {t['b'].upper():5s}: no test ({t['pairs']} pairs)"
            )
    return "\n".join(lines)


@dataclass
class CampaignResult:
    spec: CampaignSpec
    rows: list[dict]
    summary: dict
    interrupted: bool
    wall_s: float
    workers: str
    extra: dict = field(default_factory=dict)

    def as_json(self) -> dict:
        from .pipeline import _versions

        spec = asdict(self.spec)
        spec["wind"] = None if self.spec.wind is None else asdict(self.spec.wind)
        return {
            "format": CAMPAIGN_FORMAT,
            "spec": spec,
            "seeds": self.spec.seeds(),
            "executor": self.workers,
            "wall_s": self.wall_s,
            "interrupted": self.interrupted,
            "versions": _versions(),
            "summary": self.summary,
            "rows": self.rows,
        }


def run_campaign(
    spec: CampaignSpec, executor: Executor, describe: str, progress=None
) -> CampaignResult:
    t = time.perf_counter()
    rows, interrupted = execute(spec.tasks(), executor, progress)
    return CampaignResult(
        spec, rows, summarise(rows, spec.algorithms), interrupted, time.perf_counter() - t, describe
    )


# ------------------------------------------------------------------ files
CSV_COLUMNS = (
    "scene",
    "algorithm",
    "run",
    "seed",
    "status",
    *ROW_METRICS,
    "exit_status",
    "failed_checks",
    "wall_s",
    "error",
)


def write_csv(path, rows: list[dict]) -> None:
    import csv

    with open(path, "w", newline="", encoding="utf-8") as f:
        w = csv.DictWriter(f, fieldnames=CSV_COLUMNS, extrasaction="ignore")
        w.writeheader()
        for r in rows:
            w.writerow({k: r.get(k, "") for k in CSV_COLUMNS})


def write_plots(folder, result: CampaignResult) -> list:
    """convergence.png (Figures 6/10 of the paper), fitness.png, clearance.png."""
    import matplotlib

    matplotlib.use("Agg")
    from pathlib import Path

    import matplotlib.pyplot as plt

    folder = Path(folder)
    ok = [r for r in result.rows if r["status"] == "ok"]
    algs = result.spec.algorithms
    colours = dict(zip(algs, plt.rcParams["axes.prop_cycle"].by_key()["color"], strict=False))
    out = []
    fig, ax = plt.subplots(figsize=(7, 4.5))
    for a in algs:
        h = np.array([r["history"] for r in ok if r["algorithm"] == a])
        if h.size == 0:
            continue
        it = np.arange(h.shape[1])
        lo, med, hi = np.percentile(h, [25, 50, 75], axis=0)
        ax.plot(it, med, label=f"{a.upper()} (median of {len(h)})", color=colours[a])
        ax.fill_between(it, lo, hi, alpha=0.2, color=colours[a])
    ax.set_xlabel("iteration")
    ax.set_ylabel("best fitness so far")
    ax.set_yscale("log")
    ax.set_title(f"Convergence on {result.spec.scene} (median, band: interquartile range)")
    ax.legend()
    fig.tight_layout()
    p = folder / "convergence.png"
    fig.savefig(p, dpi=110)
    plt.close(fig)
    out.append(p)
    for name, key, label in (
        ("fitness.png", "cost", "final fitness"),
        ("clearance.png", "min_terrain_clearance_m", "minimum terrain clearance (m)"),
    ):
        fig, ax = plt.subplots(figsize=(7, 4.5))
        data = [
            [r[key] for r in ok if r["algorithm"] == a and r.get(key) is not None] for a in algs
        ]
        keep = [(a, d) for a, d in zip(algs, data, strict=True) if d]
        if keep:
            ax.boxplot(
                [d for _, d in keep], tick_labels=[a.upper() for a, _ in keep], showmeans=True
            )
        ax.set_ylabel(label)
        ax.set_title(
            f"{label} per algorithm on {result.spec.scene} ({'flown' if result.spec.fly and key != 'cost' else 'planned'})"
        )
        fig.tight_layout()
        p = folder / name
        fig.savefig(p, dpi=110)
        plt.close(fig)
        out.append(p)
    return out


def write_paths_recording(path, result: CampaignResult) -> None:
    """One Rerun recording with every planned path of the campaign over the scene."""
    import rerun as rr

    from psoba.scene import load_scene

    from .recording import _terrain_mesh

    sc = load_scene(result.spec.scene)
    rec = rr.RecordingStream("psoba-flight-campaign")
    rec.save(path)
    rec.log("/", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
    v, t, c = _terrain_mesh(sc.terrain)
    rec.log(
        "world/terrain",
        rr.Mesh3D(vertex_positions=v, triangle_indices=t, vertex_colors=c),
        static=True,
    )
    for a in result.spec.algorithms:
        strips = [r["curve"] for r in result.rows if r["status"] == "ok" and r["algorithm"] == a]
        if strips:
            rec.log(f"paths/{a}", rr.LineStrips3D(strips), static=True)
    rec.flush()
    rec.disconnect()


# ------------------------------------------------------------------ campaign gates
def _direction(metric: str) -> str:
    if metric == "failure_rate":
        return "lower"
    if metric.endswith("_rate") or "clearance" in metric:
        return "higher"
    return "lower"


SUMMARY_METRICS = (
    "failure_rate",
    "feasible_rate",
    "manoeuvre_ok_rate",
    "flyable_rate",
    *(f"mean_{m}" for m in ROW_METRICS if m not in ("feasible", "manoeuvre_ok", "flyable")),
)


def load_campaign_gates(path) -> dict:
    """[campaign] bounds and [baseline] tolerances on summary metrics named "<algorithm|*>.<metric>"."""
    from .files import read_toml

    file = str(path)
    data = read_toml(path, "gates file")
    if set(data) - {"campaign", "baseline"}:
        raise InputError(
            f"{file}: unknown table [{sorted(set(data) - {'campaign', 'baseline'})[0]}]; a campaign gates file has [campaign] and [baseline]"
        )
    out: dict = {"campaign": {}, "baseline": {}}
    for table, allowed in (("campaign", {"min", "max"}), ("baseline", {"abs", "rel"})):
        for key, spec in data.get(table, {}).items():
            alg, _, metric = key.partition(".")
            if alg != "*" and alg not in ALGORITHMS:
                raise InputError(
                    f'{file}: {table}."{key}": unknown algorithm {alg!r}; use one of {", ".join(ALGORITHMS)} or *'
                )
            if metric not in SUMMARY_METRICS:
                raise InputError(
                    f'{file}: {table}."{key}": unknown metric {metric!r}; known: {", ".join(SUMMARY_METRICS)}'
                )
            if not isinstance(spec, dict) or not spec or set(spec) - allowed:
                raise InputError(
                    f'{file}: {table}."{key}": give {{ {" and/or ".join(sorted(allowed))} = … }}'
                )
            vals = {}
            for k, v in spec.items():
                if (
                    isinstance(v, bool)
                    or not isinstance(v, int | float)
                    or not math.isfinite(v)
                    or (table == "baseline" and v < 0)
                ):
                    raise InputError(
                        f'{file}: {table}."{key}".{k}: {v!r} is not a {"number ≥ 0" if table == "baseline" else "finite number"}'
                    )
                vals[k] = float(v)
            out[table][(alg, metric)] = vals
    return out


def evaluate_campaign_gates(summary: dict, gates: dict, baseline: dict | None) -> list:
    from .checks import CheckResult

    res = []
    algs = list(summary["algorithms"])
    for (alg, metric), b in gates["campaign"].items():
        for a in algs if alg == "*" else [alg]:
            v = summary["algorithms"].get(a, {}).get(metric)
            if v is None or (isinstance(v, float) and math.isnan(v)):
                res.append(
                    CheckResult(
                        f"gate {a}.{metric}",
                        False,
                        math.nan,
                        b.get("min", b.get("max", math.nan)),
                        "",
                        "max",
                        detail="no value (not in this campaign?)",
                    )
                )
                continue
            if "min" in b:
                res.append(
                    CheckResult(
                        f"gate {a}.{metric} ≥ {b['min']:g}", v >= b["min"], v, b["min"], "", "min"
                    )
                )
            if "max" in b:
                res.append(
                    CheckResult(
                        f"gate {a}.{metric} ≤ {b['max']:g}", v <= b["max"], v, b["max"], "", "max"
                    )
                )
    if baseline is not None:
        for (alg, metric), tol in gates["baseline"].items():
            for a in algs if alg == "*" else [alg]:
                old = baseline["summary"]["algorithms"].get(a, {}).get(metric)
                new = summary["algorithms"].get(a, {}).get(metric)
                if old is None or new is None:
                    continue
                allowed = tol.get("abs", 0.0) + tol.get("rel", 0.0) * abs(old)
                if _direction(metric) == "lower":
                    res.append(
                        CheckResult(
                            f"baseline {a}.{metric}",
                            new <= old + allowed,
                            new,
                            old + allowed,
                            "",
                            "max",
                            detail=f"baseline {old:.6g}",
                        )
                    )
                else:
                    res.append(
                        CheckResult(
                            f"baseline {a}.{metric}",
                            new >= old - allowed,
                            new,
                            old - allowed,
                            "",
                            "min",
                            detail=f"baseline {old:.6g}",
                        )
                    )
    return res


def load_campaign_baseline(path, scene_name: str) -> dict:
    from .files import read_json

    base = read_json(
        path,
        "baseline campaign",
        "validate campaign (its campaign.json)",
        ("format", "spec", "summary"),
        CAMPAIGN_FORMAT,
    )
    if base["spec"].get("scene") != scene_name:
        raise InputError(
            f"{path}: the baseline campaign is of scene {base['spec'].get('scene')!r}, this one of {scene_name!r}"
        )
    return base
