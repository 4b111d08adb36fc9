"""Planner speed: PSOBA with the paper's parameters against NiaPy's bat algorithms.

Runs, in one process on this machine, on the ``paper`` scene with the paper's budget (population
100, 50 iterations, 50 nodes):
- our PSOBA (and our BA, for reference), the whole population's cost in one vectorised call;
- NiaPy's ``BatAlgorithm`` and ``HybridBatAlgorithm`` (Fister's DE-hybrid bat) with the same
  population and iterations, calling our cost one path at a time, the way such libraries are used;
and prints the median wall time of each over ``--runs`` seeds, each one's median final cost and
evaluated paths, the ratios (of wall times, and of CPU times beside them), and the machine and
its load. PSOBA is timed twice: with the same population and iterations as the others, and with
the budget NiaPy's BatAlgorithm spent in evaluated paths (``PlanParams.max_evaluations``), which
is the same work: its local-search bats make it evaluate about 1.7 times as many paths per
iteration. Ours runs as every plan does (``plan``: the optimiser calls
the objective with one BLAS thread); NiaPy calls the same ``CostModel`` as it is, path by path.
PSOBA evaluates more paths than BA for the same population and iterations (a local-search bat
asks for two). NiaPy is in the ``bench`` extra: ``pip install '.[bench]'``.

    python benchmarks/planner_speed.py --runs 5
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import time


def compared(t: float, base: float) -> str:
    """How PSOBA's time ``base`` compares with another's ``t``: "PSOBA is 1.60× slower"."""
    if t == base:
        return "PSOBA is as fast"
    if t > base:
        return f"PSOBA is {t / base:5.2f}× faster"
    return f"PSOBA is {base / t:5.2f}× slower"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=5)
    ap.add_argument("--scene", default="paper")
    args = ap.parse_args()

    from psoba.cost import CostModel
    from psoba.encoding import Encoding
    from psoba.planner import PlanParams, plan
    from psoba.scene import load_scene

    scene = load_scene(args.scene)
    rows = {}
    plan(scene, "psoba", rng=0)  # warm caches and imports

    def ours(label: str, alg: str, params=None) -> None:
        ts, cpus, costs, nfevs = [], [], [], []
        for seed in range(args.runs):
            c = time.process_time()
            p = plan(scene, alg, params, rng=seed)
            cpus.append(time.process_time() - c)
            ts.append(p.plan_time_s)
            costs.append(p.cost)
            nfevs.append(p.nfev)
        rows[label] = (
            statistics.median(ts),
            statistics.median(cpus),
            statistics.median(costs),
            statistics.median(nfevs),
        )

    ours("ours PSOBA", "psoba")
    ours("ours BA", "ba")
    niapy_nfev = None
    try:
        from niapy.algorithms.basic import BatAlgorithm
        from niapy.algorithms.modified import HybridBatAlgorithm
        from niapy.problems import Problem
        from niapy.task import Task
    except ImportError:
        print("NiaPy is not installed: pip install '.[bench]' for the comparison")
    else:
        enc = Encoding(scene, 50)
        model = CostModel(scene, 50)
        calls = [0]

        class PathCost(Problem):
            def __init__(self):
                super().__init__(dimension=enc.dim, lower=0.0, upper=1.0)

            def _evaluate(self, x):
                calls[0] += 1
                return float(model(enc.decode(x[None]))[0])

        for label, cls in (
            ("NiaPy BatAlgorithm", BatAlgorithm),
            ("NiaPy HybridBatAlgorithm", HybridBatAlgorithm),
        ):
            ts, cpus, costs, nfevs = [], [], [], []
            for seed in range(args.runs):
                algo = cls(population_size=100, loudness=0.97, pulse_rate=0.3, seed=seed)
                task = Task(problem=PathCost(), max_iters=50)
                calls[0] = 0
                t, c = time.perf_counter(), time.process_time()
                _, best = algo.run(task)
                ts.append(time.perf_counter() - t)
                cpus.append(time.process_time() - c)
                costs.append(best)
                nfevs.append(calls[0])
            rows[label] = (
                statistics.median(ts),
                statistics.median(cpus),
                statistics.median(costs),
                statistics.median(nfevs),
            )
        niapy_nfev = int(rows["NiaPy BatAlgorithm"][3])
        ours(
            f"ours PSOBA, {niapy_nfev} paths",
            "psoba",
            PlanParams(max_evaluations=niapy_nfev),
        )

    base, base_cpu = rows["ours PSOBA"][:2]
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    print(
        f"scene {args.scene}, population 100, 50 iterations, 50 nodes, median of {args.runs} runs; "
        f"{platform.processor() or platform.machine()}, {os.cpu_count()} cores, "
        f"Python {platform.python_version()}, load {load:.2f}"
    )
    print("  (wall time; CPU time of the process beside it, which others' load disturbs less)")
    for label, (t, cpu, c, nfev) in rows.items():
        ratio = (
            ""
            if label.startswith("ours PSOBA")
            else f"   {compared(t, base)} (CPU time {cpu / base_cpu:.2f}× PSOBA's)"
        )
        print(
            f"  {label:26s} {t:7.3f} s (CPU {cpu:6.3f} s)   final cost {c:8.3f}   "
            f"{nfev:6.0f} paths{ratio}"
        )
    if niapy_nfev is not None:  # the same work: NiaPy's evaluated paths
        eq_t, eq_cpu = rows[f"ours PSOBA, {niapy_nfev} paths"][:2]
        t, cpu = rows["NiaPy BatAlgorithm"][:2]
        print(
            f"  at NiaPy BatAlgorithm's {niapy_nfev} evaluated paths: {compared(t, eq_t)} "
            f"(CPU time {cpu / eq_cpu:.2f}× PSOBA's; target ≥ 10×)"
        )


if __name__ == "__main__":
    main()
