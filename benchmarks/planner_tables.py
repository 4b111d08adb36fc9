"""Planner-only reproduction of the paper's Tables 3 and 4.

Runs BA, DEBA, PSO and PSOBA with the paper's parameters (population 100, 50 iterations, 50
nodes) on the ``paper`` scene (Table 3) and the ``real_dem`` scene (Table 4, the paper's own real
terrain being unavailable), ``--runs`` seeded runs each. The seeds come from one
``SeedSequence(--seed)``, the same seeds for every algorithm, so run k of every algorithm starts
from the same initial population: the comparisons are paired (Wilcoxon signed-rank test).

Prints the paper's columns (mean track length, mean final fitness, mean final iteration, mean run
time) with 95 % intervals, the evaluations per run, the share of feasible smoothed paths, the
paper's own numbers beside them, the percentage differences the paper claims, and a rank test for
each pair of algorithms. Fitness values cannot match the paper's (its cost's scale is lost); the
ordering and the ratios can be compared.

    python benchmarks/planner_tables.py --runs 100 --workers 2
"""

from __future__ import annotations

import argparse
import itertools
import os
import sys
import time
from concurrent.futures import ProcessPoolExecutor

import numpy as np

PAPER = {  # Table 3 (synthetic) and Table 4 (real DEM): length m, fitness, final iteration, time s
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
ALGOS = ("ba", "deba", "pso", "psoba")


def one_run(job):
    scene_name, algorithm, seed_seq = job
    from psoba.planner import plan
    from psoba.scene import load_scene

    scene = _scene_cache.get(scene_name) or _scene_cache.setdefault(
        scene_name, load_scene(scene_name)
    )
    p = plan(scene, algorithm, rng=np.random.default_rng(seed_seq))
    return (
        scene_name,
        algorithm,
        p.length_m,
        p.cost,
        p.final_iteration,
        p.plan_time_s,
        p.feasible,
        p.nfev,
    )


_scene_cache: dict = {}


def ci95(x):
    from scipy import stats

    x = np.asarray(x, float)
    if len(x) < 2:
        return float(x.mean()), 0.0
    return float(x.mean()), float(stats.t.ppf(0.975, len(x) - 1) * x.std(ddof=1) / np.sqrt(len(x)))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=100)
    ap.add_argument("--seed", type=int, default=2024)
    ap.add_argument("--workers", type=int, default=os.cpu_count() or 1)
    ap.add_argument("--scenes", default="paper,real_dem")
    args = ap.parse_args()
    if args.runs < 2:
        sys.exit("planner_tables: error: --runs must be at least 2 for intervals and tests")
    from scipy import stats

    scenes = args.scenes.split(",")
    seeds = np.random.SeedSequence(args.seed).spawn(args.runs)
    jobs = [(s, a, seeds[k]) for s in scenes for a in ALGOS for k in range(args.runs)]
    t0 = time.perf_counter()
    results: dict = {}
    with ProcessPoolExecutor(max_workers=args.workers) as ex:
        for i, (s, a, *vals) in enumerate(ex.map(one_run, jobs, chunksize=4), 1):
            results.setdefault((s, a), []).append(vals)
            if sys.stderr.isatty():
                print(f"\r{i}/{len(jobs)} runs", end="", file=sys.stderr)
    if sys.stderr.isatty():
        print(file=sys.stderr)
    wall = time.perf_counter() - t0
    print(
        f"{args.runs} runs per algorithm and scene, seeds SeedSequence({args.seed}).spawn({args.runs}), "
        f"{args.workers} worker(s), {wall:.0f} s wall; run times are per run in a worker"
    )
    for s in scenes:
        table = (
            "Table 3 (synthetic scene)"
            if s == "paper"
            else "Table 4 (real DEM: ours is Jacksboro, the paper's a survey of its own)"
        )
        print(f"\n== {s}: {table}")
        print(
            f"{'algorithm':9s} {'track length m':>17s} {'final fitness':>17s} {'final iter':>12s} "
            f"{'run time s':>14s} {'evals':>6s} {'feasible':>8s} | paper: length fitness iter time"
        )
        arr = {a: np.array(results[(s, a)], dtype=float) for a in ALGOS}
        for a in ALGOS:
            r = arr[a]
            cols = [ci95(r[:, j]) for j in range(4)]
            paper = PAPER.get(s, {}).get(a)
            ptxt = " ".join(f"{v:g}" for v in paper) if paper else "—"
            print(
                f"{a.upper():9s} {cols[0][0]:9.1f} ± {cols[0][1]:5.1f} {cols[1][0]:9.4f} ± {cols[1][1]:5.4f} "
                f"{cols[2][0]:6.1f} ± {cols[2][1]:3.1f} {cols[3][0]:7.3f} ± {cols[3][1]:5.3f} {r[:, 5].mean():6.0f} "
                f"{100 * r[:, 4].mean():7.0f}% | {ptxt}"
            )
        fit = {a: arr[a][:, 1] for a in ALGOS}
        tim = {a: arr[a][:, 3] for a in ALGOS}
        claims = (
            {"paper": (23, 38), "real_dem": (40, 48)}[s]
            if s in ("paper", "real_dem")
            else (None, None)
        )
        for other, claim in zip(("deba", "ba"), claims, strict=True):
            d_fit = 100 * (1 - fit["psoba"].mean() / fit[other].mean())
            d_t = 100 * (1 - tim["psoba"].mean() / tim[other].mean())
            ctext = f" (paper: {claim} % lower)" if claim is not None else ""
            fit_txt = f"{abs(d_fit):.1f} % {'lower' if d_fit >= 0 else 'higher'}"
            t_txt = f"{abs(d_t):.1f} % {'less' if d_t >= 0 else 'more'}"
            print(
                f"PSOBA vs {other.upper():4s}: final fitness {fit_txt}{ctext}; run time {t_txt} "
                f"(paper: 13.9–24.5 % less)"
            )
        print("paired Wilcoxon signed-rank tests on final fitness (two-sided):")
        for a, b in itertools.combinations(ALGOS, 2):
            diff = fit[a] - fit[b]
            if np.allclose(diff, 0):
                print(f"  {a.upper():5s} vs {b.upper():5s}: identical")
                continue
            w = stats.wilcoxon(fit[a], fit[b])
            better = a if np.median(diff) < 0 else b
            print(
                f"  {a.upper():5s} vs {b.upper():5s}: p = {w.pvalue:.2g}, median difference {np.median(diff):+.4f} "
                f"(lower: {better.upper()}, {100 * np.mean(fit[a] < fit[b]):.0f} % of runs {a.upper()} < {b.upper()})"
            )


if __name__ == "__main__":
    main()
